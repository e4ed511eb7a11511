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

CROSS_AR      = $(CROSS_PREFIX)gcc-ar
# the stand-in's in-memory bus: 16 frames a direction hold a period's worth
# (the app sends at most 12, the stand-in 3); a CAN controller has fewer.
# (Only can_loopback.h reads it: the PIL objects are the same with it.)
FW_BUS_DEPTH := -DCAN_LOOPBACK_DEPTH=16u
# ... and no bus state on the M0 (its ring never leaves error-active): 144 B
# of its flash (firmware/hal/can_port.h, IWIP_BUS_STATE)
FW_M0_BUS    := -DIWIP_BUS_STATE=0

# --- objects: one variant per core (and the powf maths), LTO objects in archives
# (gcc-ar: the archive index of GIMPLE objects); the images link with the
# variant's flags, so the link-time optimiser sees the options it always saw
CM_M4F_CFLAGS  = $(M4F_CFLAGS) $(FW_BUS_DEPTH)
CM_POWF_CFLAGS = $(M4F_CFLAGS) -include firmware/core/variants/fmath_f32_powf.h
CM_M0_CFLAGS   = $(M0_CFLAGS) $(FW_BUS_DEPTH) $(FW_M0_BUS)
$(eval $(call iwip-variant,m4f,CROSS_CC,CM_M4F_CFLAGS,CROSS_AR))
$(eval $(call iwip-variant,m4f-powf,CROSS_CC,CM_POWF_CFLAGS,CROSS_AR))
$(eval $(call iwip-variant,m0,CROSS_CC,CM_M0_CFLAGS,CROSS_AR))
$(eval $(call iwip-variant,m3,CROSS_CC,M3_CFLAGS,CROSS_AR))

# the port's library: what every image of a core may use. Start-up (vectors),
# main, the board, the law binding and the memcpy of the M0 image are linked as
# objects, named per image: they are alternatives with the same symbols, or
# they replace newlib's (mem_small.c), which an archive member must not
CM_LIB_SRC   := $(CM_PORT)/crt0.c $(CM_PORT)/semihost.c $(CM_PORT)/pil_run.c $(CM_PORT)/fw_stub.c
# $(call cm-layers,VARIANT,ARITHMETIC)
define cm-layers
$(eval $(call iwip-lib,$(1),cortex-m,$(CM_LIB_SRC)))
$(eval $(call iwip-lib,$(1),core,$(FW_CORE_$(2))))
$(eval $(call iwip-lib,$(1),app,$(FW_APP_COMMON) firmware/app/law_$(call lc,$(2)).c))
$(eval $(call iwip-lib,$(1),protocol,$(FW_PROTO_SRC)))
$(eval $(call iwip-lib,$(1),loopback,$(LOOPBACK_SRC)))
endef
lc = $(subst F,f,$(subst Q,q,$(1)))
$(call cm-layers,m4f,F32)
$(call cm-layers,m4f-powf,F32)
$(call cm-layers,m0,Q31)
$(call cm-layers,m3,Q31)

# --- the images: one template ------------------------------------------------------
# $(call cross-image,IMAGE,VARIANT,PORT-SOURCES,LAYERS,LINK-FLAGS,LINKER-SCRIPT)
#   $(CROSS_DIR)/IMAGE.elf (+ .map, and the LTO link's .su beside it)
cross-image = $(call iwip-program,$(CROSS_DIR)/$(1).elf,$(2),$(call iwip-obj,$(2),$(3)),\
  $(call iwip-libs,$(2),$(4)),$(5) -Wl$(comma)-Map=$$@.map,$(CM_PORT)/$(6) $(CM_PORT)/cross.mk)
comma := ,
PIL_LAYERS := cortex-m app core
FW_LAYERS_CM := cortex-m app protocol loopback core
PIL_F32_PORT := $(CM_PORT)/pil_main.c $(CM_PORT)/startup_m4.c $(CM_PORT)/pil_out_f32.c
PIL_Q31_PORT := $(CM_PORT)/pil_main.c $(CM_PORT)/startup_m0.c $(CM_PORT)/pil_out_q31.c

# --- firmware images: app + law + codec, the period in the SysTick ISR ---------
FW_CALIB     ?= cubli
FW_CALIB_SET ?=
# the M0 firmware must fit 16 KiB flash and 4 KiB RAM with its stack: the
# linker enforces it (microbit.ld); 1 KiB is kept for the main stack
FW_M0_BUDGET := -Wl,--defsym=__flash_budget=16384 -Wl,--defsym=__ram_budget=4096 \
                -Wl,--defsym=__stack_reserve=1024
FW_F32_PORT  := $(CM_PORT)/fw_main.c $(CM_PORT)/startup_m4.c $(CM_PORT)/board_mps2.c \
                $(CM_PORT)/fw_law_f32.c $(CROSS_DIR)/calib_f32.c
# (mem_small.c: byte-loop memcpy/memset in place of newlib-nano's, for the budget)
FW_Q31_PORT  := $(CM_PORT)/fw_main.c $(CM_PORT)/startup_m0.c $(CM_PORT)/board_microbit.c \
                $(CM_PORT)/fw_law_q31.c $(CM_PORT)/mem_small.c $(CROSS_DIR)/calib_q31.c

$(eval $(call cross-image,m4f/pil_f32,m4f,$(PIL_F32_PORT),$(PIL_LAYERS),$(M4F_LDFLAGS) -lm,mps2_an386.ld))
$(eval $(call cross-image,m4f/pil_f32_powf,m4f-powf,$(PIL_F32_PORT),$(PIL_LAYERS),$(M4F_LDFLAGS) -lm,mps2_an386.ld))
$(eval $(call cross-image,m0/pil_q31,m0,$(PIL_Q31_PORT),$(PIL_LAYERS),$(M0_LDFLAGS) -lm,microbit.ld))
# the M3 image: the M0's sources, start-up and memory layout (the microbit's
# 256 KiB at 0 / 16 KiB at 0x20000000 exist on mps2-an385 too)
$(eval $(call cross-image,m3/pil_q31,m3,$(PIL_Q31_PORT),$(PIL_LAYERS),$(M3_LDFLAGS) -lm,microbit.ld))
$(eval $(call cross-image,m4f/fw_f32,m4f,$(FW_F32_PORT),$(FW_LAYERS_CM),$(M4F_LDFLAGS) -lm,mps2_an386.ld))
$(eval $(call cross-image,m0/fw_q31,m0,$(FW_Q31_PORT),$(FW_LAYERS_CM),$(M0_LDFLAGS) $(FW_M0_BUDGET),microbit.ld))

.PHONY: cross cross-calib-refresh

CROSS_ELFS = $(CROSS_DIR)/m4f/pil_f32.elf $(CROSS_DIR)/m4f/pil_f32_powf.elf \
             $(CROSS_DIR)/m0/pil_q31.elf $(CROSS_DIR)/m3/pil_q31.elf $(CROSS_DIR)/m4f/fw_f32.elf \
             $(CROSS_DIR)/m0/fw_q31.elf

cross: $(CROSS_ELFS)
	$(CROSS_SIZE) $(CROSS_ELFS)

cross-calib-refresh: $(GEN_CALIB)
	$(call calib-refresh,$(CROSS_DIR)/calib_f32.c,-C $(CALIB_DIR) $(FW_CALIB) $(FW_CALIB_SET))
	$(call calib-refresh,$(CROSS_DIR)/calib_q31.c,--fixed -C $(CALIB_DIR) $(FW_CALIB) $(FW_CALIB_SET))

$(CROSS_DIR)/calib_f32.c $(CROSS_DIR)/calib_q31.c: cross-calib-refresh ;
