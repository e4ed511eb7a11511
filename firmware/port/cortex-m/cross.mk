# cross.mk - Cortex-M images built with Debian's arm-none-eabi GCC and newlib,
# run under QEMU (included by the top-level Makefile; paths from the repo root).
#
#   make cross   every image below, then arm-none-eabi-size
#   make pil     cross + host references, replay the paper scenarios' MIL vectors
#                on the targets and compare bit for bit (the top Makefile's rule)
#
# Images ($(CROSS_DIR)/<core>/<name>.elf):
#   m4f/pil_f32.elf       float core (fast maths), Cortex-M4F, QEMU mps2-an386
#   m4f/pil_f32_powf.elf  float core with the naive powf/sinf maths (comparison only)
#   m0/pil_q31.elf        fixed-point core, Cortex-M0, QEMU microbit (nRF51822)
#   m3/pil_q31.elf        the same for a Cortex-M3 (QEMU mps2-an385): the fixed core
#                         where the ISA has UMULL, SDIV and CLZ, for comparison
#   m4f/fw_f32.elf        firmware: app + float law + CAN codec, 5 ms SysTick ISR
#   m0/fw_q31.elf         firmware: app + fixed law + CAN codec, 5 ms SysTick ISR,
#                         linked against a 16 KiB flash / 4 KiB RAM budget
# The firmware images compile in the calibration FW_CALIB (a name in
# firmware/config or a path; default paper), plus FW_CALIB_SET (KEY=VALUE ...),
# through gen_calib (firmware/config/config.mk).
# The float images use -ffp-contract=off (no fused multiply-add), as the host
# reference does, so the same IEEE operations give the same bits.

include firmware/config/config.mk

CROSS_PREFIX ?= arm-none-eabi-
CROSS_CC      = $(CROSS_PREFIX)gcc
CROSS_SIZE    = $(CROSS_PREFIX)size
CROSS_DIR     = $(BUILD)/cross
CM_PORT      := firmware/port/cortex-m

CROSS_WARN   := -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wdouble-promotion
CROSS_COMMON := -std=c99 -g $(CROSS_WARN) -ffunction-sections -fdata-sections \
                -Ifirmware/core -Ifirmware/config -I$(CM_PORT)
# M4F: -O3 -flto -funroll-loops; M0: -Os -flto (smaller and, on Thumb-1, also fewer
# instructions per step than -O2: README "Benchmarks")
M4F_ARCH     := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
M4F_CFLAGS   := $(M4F_ARCH) $(CROSS_COMMON) -O3 -flto -funroll-loops -ffp-contract=off -fno-math-errno
M4F_LDFLAGS  := $(M4F_ARCH) -O3 -flto -funroll-loops --specs=nano.specs --specs=nosys.specs -nostartfiles \
                -T $(CM_PORT)/mps2_an386.ld -Wl,--gc-sections -fstack-usage
M3_ARCH      := -mcpu=cortex-m3 -mthumb
M3_CFLAGS    := $(M3_ARCH) $(CROSS_COMMON) -Os -flto
M3_LDFLAGS   := $(M3_ARCH) -Os -flto --specs=nano.specs --specs=nosys.specs -nostartfiles \
                -T $(CM_PORT)/microbit.ld -Wl,--gc-sections -fstack-usage
M0_ARCH      := -mcpu=cortex-m0 -mthumb
M0_CFLAGS    := $(M0_ARCH) $(CROSS_COMMON) -Os -flto
M0_LDFLAGS   := $(M0_ARCH) -Os -flto --specs=nano.specs --specs=nosys.specs -nostartfiles \
                -T $(CM_PORT)/microbit.ld -Wl,--gc-sections -fstack-usage

F32_CORE     := firmware/core/ctrl_f32.c firmware/core/red_f32.c firmware/core/qc3_f32.c \
                firmware/core/refgen_f32.c firmware/core/act_f32.c firmware/core/mom_f32.c
Q31_CORE     := firmware/core/ctrl_q31.c firmware/core/red_q31.c firmware/core/qc3_q31.c \
                firmware/core/refgen_q31.c firmware/core/qmath_q31.c firmware/core/act_q31.c \
                firmware/core/mom_q31.c
PIL_COMMON   := $(CM_PORT)/pil_run.c $(CM_PORT)/pil_main.c $(CM_PORT)/semihost.c $(CM_PORT)/crt0.c
PIL_F32_SRC  := $(F32_CORE) firmware/app/law_f32.c $(CM_PORT)/pil_out_f32.c
PIL_Q31_SRC  := $(Q31_CORE) firmware/core/ctrl_q31_cfg.c firmware/core/act_f32.c firmware/app/law_q31.c $(CM_PORT)/pil_out_q31.c
CROSS_HDRS    = $(wildcard firmware/*/*.h firmware/core/variants/*.h firmware/protocol/gen/*.h \
                $(CM_PORT)/*.h) $(CM_PORT)/cross.mk

.PHONY: cross

CROSS_ELFS = $(CROSS_DIR)/m4f/pil_f32.elf $(CROSS_DIR)/m4f/pil_f32_powf.elf \
             $(CROSS_DIR)/m0/pil_q31.elf $(CROSS_DIR)/m3/pil_q31.elf $(CROSS_DIR)/m4f/fw_f32.elf \
             $(CROSS_DIR)/m0/fw_q31.elf

cross: $(CROSS_ELFS)
	$(CROSS_SIZE) $(CROSS_ELFS)

# one command per image: LTO needs every source on one link line
$(CROSS_DIR)/m4f/pil_f32.elf: $(PIL_F32_SRC) $(PIL_COMMON) $(CM_PORT)/startup_m4.c $(CROSS_HDRS) $(CM_PORT)/mps2_an386.ld
	@mkdir -p $(dir $@)
	cd $(dir $@) && $(CROSS_CC) $(M4F_CFLAGS:-I%=-I$(CURDIR)/%) $(addprefix $(CURDIR)/,$(filter %.c,$^)) \
	  $(M4F_LDFLAGS:$(CM_PORT)/%=$(CURDIR)/$(CM_PORT)/%) -lm -Wl,-Map=$(notdir $@).map -o $(notdir $@)

$(CROSS_DIR)/m4f/pil_f32_powf.elf: $(PIL_F32_SRC) $(PIL_COMMON) $(CM_PORT)/startup_m4.c $(CROSS_HDRS) $(CM_PORT)/mps2_an386.ld
	@mkdir -p $(dir $@)powf
	cd $(dir $@)powf && $(CROSS_CC) $(M4F_CFLAGS:-I%=-I$(CURDIR)/%) \
	  -include $(CURDIR)/firmware/core/variants/fmath_f32_powf.h $(addprefix $(CURDIR)/,$(filter %.c,$^)) \
	  $(M4F_LDFLAGS:$(CM_PORT)/%=$(CURDIR)/$(CM_PORT)/%) -lm -Wl,-Map=../$(notdir $@).map -o ../$(notdir $@)

$(CROSS_DIR)/m0/pil_q31.elf: $(PIL_Q31_SRC) $(PIL_COMMON) $(CM_PORT)/startup_m0.c $(CROSS_HDRS) $(CM_PORT)/microbit.ld
	@mkdir -p $(dir $@)
	cd $(dir $@) && $(CROSS_CC) $(M0_CFLAGS:-I%=-I$(CURDIR)/%) $(addprefix $(CURDIR)/,$(filter %.c,$^)) \
	  $(M0_LDFLAGS:$(CM_PORT)/%=$(CURDIR)/$(CM_PORT)/%) -lm -Wl,-Map=$(notdir $@).map -o $(notdir $@)

# --- firmware images: app + law + codec, the period in the SysTick ISR ---------
FW_CALIB     ?= cubli
FW_CALIB_SET ?=
FW_COMMON   := $(CM_PORT)/fw_main.c $(CM_PORT)/fw_stub.c $(CM_PORT)/semihost.c $(CM_PORT)/crt0.c firmware/app/app.c firmware/app/app_rx.c firmware/app/app_sm.c firmware/app/app_emcy.c firmware/app/app_nmt.c \
               firmware/protocol/e2e.c firmware/protocol/crc32.c firmware/protocol/gen/iwip.c \
               firmware/protocol/iwip_msg.c firmware/port/loopback/can_loopback.c
FW_F32_SRC  := $(F32_CORE) firmware/app/law_f32.c $(CM_PORT)/fw_law_f32.c
FW_Q31_SRC  := $(Q31_CORE) firmware/app/law_q31.c $(CM_PORT)/fw_law_q31.c
# the M0 firmware must fit 16 KiB flash and 4 KiB RAM with its stack: the
# linker enforces it (microbit.ld); 1 KiB is kept for the main stack
FW_M0_BUDGET := -Wl,--defsym=__flash_budget=16384 -Wl,--defsym=__ram_budget=4096 \
                -Wl,--defsym=__stack_reserve=1024
# the stand-in's in-memory bus: 16 frames a direction hold a period's worth
# (the app sends at most 12, the stand-in 3); a CAN controller has fewer
FW_BUS_DEPTH := -DCAN_LOOPBACK_DEPTH=16u
# ... and no bus state on the M0 (its ring never leaves error-active): 144 B (can_port.h)
FW_M0_BUS    := -DIWIP_BUS_STATE=0

.PHONY: cross-calib-refresh
cross-calib-refresh: $(GEN_CALIB)
	$(call calib-refresh,$(CROSS_DIR)/calib_f32.c,-C $(CALIB_DIR) $(FW_CALIB) $(FW_CALIB_SET))
	$(call calib-refresh,$(CROSS_DIR)/calib_q31.c,--fixed -C $(CALIB_DIR) $(FW_CALIB) $(FW_CALIB_SET))

$(CROSS_DIR)/calib_f32.c $(CROSS_DIR)/calib_q31.c: cross-calib-refresh ;

$(CROSS_DIR)/m4f/fw_f32.elf: $(FW_F32_SRC) $(FW_COMMON) $(CROSS_DIR)/calib_f32.c $(CM_PORT)/startup_m4.c \
                             $(CM_PORT)/board_mps2.c $(CROSS_HDRS) $(CM_PORT)/mps2_an386.ld
	@mkdir -p $(dir $@)fw
	cd $(dir $@)fw && $(CROSS_CC) $(M4F_CFLAGS:-I%=-I$(CURDIR)/%) $(FW_BUS_DEPTH) $(addprefix $(CURDIR)/,$(filter %.c,$^)) \
	  $(M4F_LDFLAGS:$(CM_PORT)/%=$(CURDIR)/$(CM_PORT)/%) -lm -Wl,-Map=../$(notdir $@).map -o ../$(notdir $@)

# (mem_small.c: byte-loop memcpy/memset in place of newlib-nano's, for the budget)
$(CROSS_DIR)/m0/fw_q31.elf: $(FW_Q31_SRC) $(FW_COMMON) $(CROSS_DIR)/calib_q31.c $(CM_PORT)/startup_m0.c \
                            $(CM_PORT)/board_microbit.c $(CM_PORT)/mem_small.c $(CROSS_HDRS) \
                            $(CM_PORT)/microbit.ld
	@mkdir -p $(dir $@)fw
	cd $(dir $@)fw && $(CROSS_CC) $(M0_CFLAGS:-I%=-I$(CURDIR)/%) $(FW_BUS_DEPTH) $(FW_M0_BUS) $(addprefix $(CURDIR)/,$(filter %.c,$^)) \
	  $(M0_LDFLAGS:$(CM_PORT)/%=$(CURDIR)/$(CM_PORT)/%) $(FW_M0_BUDGET) -Wl,-Map=../$(notdir $@).map -o ../$(notdir $@)

# the M3 image: the M0's sources, start-up and memory layout (the microbit's
# 256 KiB at 0 / 16 KiB at 0x20000000 exist on mps2-an385 too)
$(CROSS_DIR)/m3/pil_q31.elf: $(PIL_Q31_SRC) $(PIL_COMMON) $(CM_PORT)/startup_m0.c $(CROSS_HDRS) $(CM_PORT)/microbit.ld
	@mkdir -p $(dir $@)
	cd $(dir $@) && $(CROSS_CC) $(M3_CFLAGS:-I%=-I$(CURDIR)/%) $(addprefix $(CURDIR)/,$(filter %.c,$^)) \
	  $(M3_LDFLAGS:$(CM_PORT)/%=$(CURDIR)/$(CM_PORT)/%) -lm -Wl,-Map=$(notdir $@).map -o $(notdir $@)

