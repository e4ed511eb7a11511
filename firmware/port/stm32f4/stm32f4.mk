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

STM32_LOCKSTEP_CFLAGS = $(STM32_CFLAGS) -DSTM32_LOCKSTEP
IWIP_LINK_stm32f4 = $(STM32_CC) $(STM32_LDFLAGS)
# objects: $(BUILD)/obj/stm32f4/ (hil_main.c once more for the lockstep image)
$(eval $(call iwip-variant,stm32f4,STM32_CC,STM32_CFLAGS))
$(eval $(call iwip-variant,stm32f4-lockstep,STM32_CC,STM32_LOCKSTEP_CFLAGS))
# the layers: the float core only (firmware/core/*_q31.c is the fixed-point
# build), the app with the float law binding, the codec, the bxCAN port; start-up
# (vectors), main and calibration are linked as objects
STM32_PORT_SRC  = $(STM32_PORT)/clock.c $(STM32_PORT)/can_bxcan.c $(STM32_PORT)/bxcan_timing.c
$(eval $(call iwip-lib,stm32f4,core,$(FW_CORE_F32)))
$(eval $(call iwip-lib,stm32f4,app,$(FW_APP_COMMON) firmware/app/law_f32.c))
$(eval $(call iwip-lib,stm32f4,protocol,$(FW_PROTO_SRC)))
$(eval $(call iwip-lib,stm32f4,stm32f4,$(STM32_PORT_SRC)))
STM32_ARCHIVES  = $(call iwip-libs,stm32f4,stm32f4 app protocol core)
STM32_ENTRY     = $(call iwip-obj,stm32f4,$(STM32_PORT)/startup_stm32f446.c $(STM32_DIR)/calib.c)
STM32_PREREQS   = $(STM32_PORT)/stm32f446re.ld $(STM32_PORT)/stm32f4.mk
STM32_MAP       = -Wl,-Map=$$@.map

.PHONY: hil-fw stm32-timing-test stm32-calib-refresh

hil-fw: $(STM32_DIR)/iwip-fw.elf $(STM32_DIR)/iwip-fw.bin \
        $(STM32_DIR)/iwip-fw-lockstep.elf $(STM32_DIR)/iwip-fw-lockstep.bin
	$(STM32_SIZE) $(STM32_DIR)/iwip-fw.elf $(STM32_DIR)/iwip-fw-lockstep.elf
	@echo "calibration: $$(sed -n 's/^const char fw_calib_source\[\] = "\(.*\)";/\1/p' $(STM32_DIR)/calib.c)"

# calibration: a calibration file, generated on the host (config.mk)
stm32-calib-refresh: $(GEN_CALIB)
	$(call calib-refresh,$(STM32_DIR)/calib.c,-C $(CALIB_DIR) $(STM32_CALIB) $(STM32_CALIB_SET))

$(STM32_DIR)/calib.c: stm32-calib-refresh ;

$(eval $(call iwip-program,$(STM32_DIR)/iwip-fw.elf,stm32f4,$(STM32_ENTRY) $(call iwip-obj,stm32f4,$(STM32_PORT)/hil_main.c),$(STM32_ARCHIVES),$(STM32_LIBS) $(STM32_MAP),$(STM32_PREREQS)))
$(eval $(call iwip-program,$(STM32_DIR)/iwip-fw-lockstep.elf,stm32f4,$(STM32_ENTRY) $(call iwip-obj,stm32f4-lockstep,$(STM32_PORT)/hil_main.c),$(STM32_ARCHIVES),$(STM32_LIBS) $(STM32_MAP),$(STM32_PREREQS)))

$(STM32_DIR)/%.bin: $(STM32_DIR)/%.elf
	$(STM32_OBJCOPY) -O binary $< $@

# host unit test of the bit timing (prints "N passed, N failed")
STM32_HOST_CFLAGS := -std=c99 -O2 -Wall -Wextra -Werror
$(eval $(call iwip-variant,stm32f4-host,STM32_HOST_CC,STM32_HOST_CFLAGS))
$(eval $(call iwip-program,$(STM32_DIR)/test_bxcan_timing,stm32f4-host,$(call iwip-obj,stm32f4-host,$(STM32_PORT)/test_bxcan_timing.c $(STM32_PORT)/bxcan_timing.c),,,))

stm32-timing-test: $(STM32_DIR)/test_bxcan_timing
	$(STM32_DIR)/test_bxcan_timing

# stand-alone (make -f this file): hil-fw is the default; included: whatever
# the including Makefile had
ifeq ($(notdir $(firstword $(MAKEFILE_LIST))),stm32f4.mk)
.DEFAULT_GOAL := hil-fw
-include $(IWIP_DEPFILES)
else
.DEFAULT_GOAL := $(STM32_PREV_GOAL)
endif
