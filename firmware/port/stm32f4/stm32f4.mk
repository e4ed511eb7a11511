# stm32f4.mk - the IWIP firmware for an STM32F446 (NUCLEO-F446RE) with bxCAN1:
# the image flashed for hardware in the loop (hil/README.md).
# From the repo root, stand-alone:
#     make -f firmware/port/stm32f4/stm32f4.mk hil-fw [STM32_CALIB=cubli] [STM32_CALIB_SET="alpha=700"]
# or from the top-level Makefile:
#     include firmware/port/stm32f4/stm32f4.mk
#
#   hil-fw              $(BUILD)/cross/stm32f4/iwip-fw.elf/.bin (real time: 5 ms SysTick,
#                       SYNC-disciplined) and iwip-fw-lockstep.elf/.bin (one step per
#                       SYNC), calibration STM32_CALIB (a name in firmware/config or a path)
#                       with the overrides STM32_CALIB_SET; prints arm-none-eabi-size
#   stm32-timing-test   host test of the bxCAN bit-timing computation
#
# Needs Debian's gcc-arm-none-eabi, libnewlib-arm-none-eabi (nano.specs) and,
# for the host calibration generator, gcc and libinih-dev.
# Every variable is STM32_-prefixed (BUILD, CC, CROSS_PREFIX and those of
# firmware/config/config.mk excepted) so that including this file changes
# nothing else.

STM32_PREV_GOAL    := $(.DEFAULT_GOAL)

include firmware/config/config.mk

BUILD              ?= build
CROSS_PREFIX       ?= arm-none-eabi-
STM32_CC           ?= $(CROSS_PREFIX)gcc
STM32_OBJCOPY      ?= $(CROSS_PREFIX)objcopy
STM32_SIZE         ?= $(CROSS_PREFIX)size
STM32_HOST_CC      ?= $(CC)
STM32_CALIB        ?= cubli
STM32_CALIB_SET    ?=
# BXCAN_PINS_PA11_PA12 (CN10 pins 14/12) or BXCAN_PINS_PB8_PB9 (Arduino D15/D14)
STM32_CAN_PINS     ?= BXCAN_PINS_PA11_PA12

STM32_PORT   := firmware/port/stm32f4
STM32_DIR     = $(BUILD)/cross/stm32f4
STM32_ARCH   := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
STM32_CFLAGS := $(STM32_ARCH) -std=c99 -O2 -g -ffp-contract=off -fno-math-errno -Wall -Wextra -Werror \
                -ffunction-sections -fdata-sections -fstack-usage \
                -Ifirmware/core -Ifirmware/config -I$(STM32_PORT) -DSTM32_CAN_PINS=$(STM32_CAN_PINS)
STM32_LDFLAGS = $(STM32_ARCH) --specs=nano.specs --specs=nosys.specs -nostartfiles \
                -T $(STM32_PORT)/stm32f446re.ld -Wl,--gc-sections
STM32_LIBS   := -lm

# the float core only (firmware/core/*_q31.c is the fixed-point build)
STM32_CORE_SRC  = $(wildcard firmware/core/*_f32.c)
STM32_PROTO_SRC = firmware/protocol/e2e.c firmware/protocol/gen/iwip.c firmware/protocol/iwip_msg.c
# app.c and the float law binding
STM32_APP_SRC   = firmware/app/app.c firmware/app/app_rx.c firmware/app/app_sm.c firmware/app/app_emcy.c firmware/app/app_nmt.c firmware/app/law_f32.c
STM32_PORT_SRC  = $(STM32_PORT)/startup_stm32f446.c $(STM32_PORT)/clock.c \
                  $(STM32_PORT)/can_bxcan.c $(STM32_PORT)/bxcan_timing.c
STM32_SRC       = $(STM32_CORE_SRC) $(STM32_PROTO_SRC) $(STM32_APP_SRC) $(STM32_PORT_SRC)
STM32_HDRS      = $(wildcard firmware/core/*.h firmware/hal/*.h firmware/app/*.h firmware/config/*.h \
                  firmware/protocol/*.h firmware/protocol/gen/*.h $(STM32_PORT)/*.h)
STM32_OBJ       = $(patsubst %.c,$(STM32_DIR)/obj/%.o,$(STM32_SRC))
STM32_DEPS      = $(STM32_HDRS) $(STM32_PORT)/stm32f4.mk

.PHONY: hil-fw stm32-timing-test stm32-calib-refresh

hil-fw: $(STM32_DIR)/iwip-fw.elf $(STM32_DIR)/iwip-fw.bin \
        $(STM32_DIR)/iwip-fw-lockstep.elf $(STM32_DIR)/iwip-fw-lockstep.bin
	$(STM32_SIZE) $(STM32_DIR)/iwip-fw.elf $(STM32_DIR)/iwip-fw-lockstep.elf
	@echo "calibration: $$(sed -n 's/^const char fw_calib_source\[\] = "\(.*\)";/\1/p' $(STM32_DIR)/calib.c)"

$(STM32_DIR)/obj/%.o: %.c $(STM32_DEPS)
	@mkdir -p $(dir $@)
	$(STM32_CC) $(STM32_CFLAGS) -c $< -o $@

$(STM32_DIR)/obj/hil_main.o: $(STM32_PORT)/hil_main.c $(STM32_DEPS)
	@mkdir -p $(dir $@)
	$(STM32_CC) $(STM32_CFLAGS) -c $< -o $@

$(STM32_DIR)/obj/hil_main_lockstep.o: $(STM32_PORT)/hil_main.c $(STM32_DEPS)
	@mkdir -p $(dir $@)
	$(STM32_CC) $(STM32_CFLAGS) -DSTM32_LOCKSTEP -c $< -o $@

# calibration: a calibration file, generated on the host (config.mk)
stm32-calib-refresh: $(GEN_CALIB)
	$(call calib-refresh,$(STM32_DIR)/calib.c,-C $(CALIB_DIR) $(STM32_CALIB) $(STM32_CALIB_SET))

$(STM32_DIR)/calib.c: stm32-calib-refresh ;

$(STM32_DIR)/obj/calib.o: $(STM32_DIR)/calib.c $(STM32_DEPS)
	@mkdir -p $(dir $@)
	$(STM32_CC) $(STM32_CFLAGS) -c $< -o $@

$(STM32_DIR)/iwip-fw.elf: $(STM32_OBJ) $(STM32_DIR)/obj/calib.o $(STM32_DIR)/obj/hil_main.o \
                          $(STM32_PORT)/stm32f446re.ld
	$(STM32_CC) $(STM32_LDFLAGS) $(filter %.o,$^) $(STM32_LIBS) -Wl,-Map=$@.map -o $@

$(STM32_DIR)/iwip-fw-lockstep.elf: $(STM32_OBJ) $(STM32_DIR)/obj/calib.o \
                                   $(STM32_DIR)/obj/hil_main_lockstep.o $(STM32_PORT)/stm32f446re.ld
	$(STM32_CC) $(STM32_LDFLAGS) $(filter %.o,$^) $(STM32_LIBS) -Wl,-Map=$@.map -o $@

$(STM32_DIR)/%.bin: $(STM32_DIR)/%.elf
	$(STM32_OBJCOPY) -O binary $< $@

# host unit test of the bit timing (prints "N passed, N failed")
$(STM32_DIR)/test_bxcan_timing: $(STM32_PORT)/test_bxcan_timing.c $(STM32_PORT)/bxcan_timing.c \
                                $(STM32_DEPS)
	@mkdir -p $(dir $@)
	$(STM32_HOST_CC) -std=c99 -O2 -Wall -Wextra -Werror $(STM32_PORT)/test_bxcan_timing.c \
	  $(STM32_PORT)/bxcan_timing.c -o $@

stm32-timing-test: $(STM32_DIR)/test_bxcan_timing
	$(STM32_DIR)/test_bxcan_timing

# stand-alone (make -f this file): hil-fw is the default; included: whatever
# the including Makefile had
ifeq ($(notdir $(firstword $(MAKEFILE_LIST))),stm32f4.mk)
.DEFAULT_GOAL := hil-fw
else
.DEFAULT_GOAL := $(STM32_PREV_GOAL)
endif
