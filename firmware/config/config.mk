# firmware/config/config.mk - the build's shared part, included by the top
# Makefile, cross.mk and stm32f4.mk (paths from the repo root; docs/build.md):
#   - the firmware's layers as source lists (directory wildcards, so a new .c
#     in firmware/app/ or firmware/core/ is built without editing a makefile);
#   - the object, library and program templates every .mk uses;
#   - the calibration's host side: gen_calib, which turns a calibration file
#     into the C a target image compiles in (fw_calib.h), and a recipe that
#     regenerates such a file on every make but replaces it only when its
#     content changed (so a different calibration or override relinks the
#     image, and the same one does not).

ifndef IWIP_CONFIG_MK
IWIP_CONFIG_MK := 1

BUILD        ?= build
CALIB_DIR    ?= firmware/config

# --- the firmware's layers ----------------------------------------------------
# core: every file on the host; a target image takes its arithmetic's files
# (an archive: only what the image references is linked)
FW_CORE_SRC   := $(wildcard firmware/core/*.c)
FW_CORE_F32   := $(wildcard firmware/core/*_f32.c)
# the fixed-point PIL also runs the float actuator model and ctrl_q31_cfg
FW_CORE_Q31   := $(wildcard firmware/core/*_q31.c) firmware/core/ctrl_q31_cfg.c firmware/core/act_f32.c
FW_PROTO_SRC  := $(wildcard firmware/protocol/*.c firmware/protocol/gen/*.c)
# app: the application proper (app*.c, any split of it) and the laws, one a
# file, chosen per arithmetic by a target image
FW_APP_SRC    := $(wildcard firmware/app/*.c)
FW_LAW_SRC    := $(filter firmware/app/law_%,$(FW_APP_SRC))
FW_APP_COMMON := $(filter-out $(FW_LAW_SRC),$(FW_APP_SRC))
CONFIG_SRC    := $(filter-out %/gen_calib.c,$(wildcard firmware/config/*.c))
LOOPBACK_SRC  := $(wildcard firmware/port/loopback/*.c)

# --- objects, libraries, programs ---------------------------------------------
# A variant is one compiler command: $(BUILD)/obj/VARIANT/<source>.o (a
# generated source $(BUILD)/x.c: $(BUILD)/obj/VARIANT/gen/x.o), with its -MMD
# -MP header dependencies beside it (.d, included by the top Makefile), and
# $(BUILD)/obj/VARIANT/flags, rewritten (so the variant is rebuilt) only when
# the command changes (CC=, OPT=, a flag edited in a .mk).
#   $(eval $(call iwip-variant,VARIANT,CC-VARIABLE,CFLAGS-VARIABLE[,AR-VARIABLE]))
#   $(call iwip-obj,VARIANT,SOURCES)                object paths
#   $(eval $(call iwip-lib,VARIANT,LAYER,SOURCES))  $(BUILD)/obj/VARIANT/libLAYER.a
#   $(call iwip-libs,VARIANT,LAYERS)                archive paths
#   $(eval $(call iwip-program,OUT,VARIANT,OBJECTS,ARCHIVES,LINK-FLAGS[,PREREQS]))
#       OUT linked by VARIANT's command (or IWIP_LINK_VARIANT if set) from
#       OBJECTS (always linked: start-up, vectors, main, overrides of libc) and
#       ARCHIVES (one group: members linked only when referenced)
# Generated headers that objects include: add them to GEN_HDRS (order-only
# prerequisites of every object, so a clean build makes them first).
IWIP_OBJ     = $(BUILD)/obj
GEN_HDRS    ?=
IWIP_GROUP   := -Wl,--start-group
IWIP_ENDGRP  := -Wl,--end-group
iwip-obj     = $(patsubst %.c,$(IWIP_OBJ)/$(1)/%.o,$(patsubst $(BUILD)/%,gen/%,$(2)))
iwip-libs    = $(foreach l,$(2),$(IWIP_OBJ)/$(1)/lib$(l).a)
# 1 when FILE holds exactly TEXT
iwip-same    = $(if $(subst x$(2)x,,x$(file <$(1))x),,1)

.PHONY: FORCE
FORCE:

define iwip-variant
IWIP_VARIANTS += $(1)
IWIP_CMD_$(1) = $$($(2)) $$($(3))
IWIP_AR_$(1)  = $$(or $$($(4)),$$(AR))
$(IWIP_OBJ)/$(1)/%.o: %.c $(IWIP_OBJ)/$(1)/flags | $$(GEN_HDRS)
	@mkdir -p $$(@D)
	$$(IWIP_CMD_$(1)) -MMD -MP -c $$< -o $$@
$(IWIP_OBJ)/$(1)/gen/%.o: $(BUILD)/%.c $(IWIP_OBJ)/$(1)/flags | $$(GEN_HDRS)
	@mkdir -p $$(@D)
	$$(IWIP_CMD_$(1)) -MMD -MP -c $$< -o $$@
$(IWIP_OBJ)/$(1)/flags: $$(if $$(call iwip-same,$(IWIP_OBJ)/$(1)/flags,$$(IWIP_CMD_$(1))),,FORCE)
	@mkdir -p $$(@D)
	@printf '%s\n' '$$(IWIP_CMD_$(1))' > $$@
endef

define iwip-lib
IWIP_ALL_OBJS += $$(call iwip-obj,$(1),$(3))
$(IWIP_OBJ)/$(1)/lib$(2).a: $$(call iwip-obj,$(1),$(3))
	@rm -f $$@
	$$(IWIP_AR_$(1)) rcs $$@ $$^
endef

define iwip-program
IWIP_ALL_OBJS += $(3)
$(1): $(3) $(4) $(6)
	@mkdir -p $$(@D)
	$$(or $$(IWIP_LINK_$(2)),$$(IWIP_CMD_$(2))) $(3) $(if $(4),$$(IWIP_GROUP) $(4) $$(IWIP_ENDGRP)) $(5) -o $$@
endef

# every header dependency file written so far (the top Makefile and a
# stand-alone stm32f4.mk include them, once, at their end)
IWIP_DEPFILES = $(wildcard $(addprefix $(IWIP_OBJ)/*/,*.d */*.d */*/*.d */*/*/*.d */*/*/*/*.d))

# --- the calibration generator ---------------------------------------------------
# its own variant: the flags it always had (it is a host tool, also built by
# a stand-alone stm32f4.mk); the checks calib.c makes need the cores and laws
CALIB_CFLAGS := -std=c99 -D_DEFAULT_SOURCE -O2 -Wall -Wextra -Werror -Ifirmware/core
GEN_CALIB    := $(BUILD)/gen_calib
$(eval $(call iwip-variant,calib,CC,CALIB_CFLAGS))
$(eval $(call iwip-lib,calib,config,$(CONFIG_SRC)))
$(eval $(call iwip-lib,calib,app,$(FW_LAW_SRC)))
$(eval $(call iwip-lib,calib,core,$(FW_CORE_SRC)))
$(eval $(call iwip-lib,calib,protocol,firmware/protocol/crc32.c))
$(eval $(call iwip-program,$(GEN_CALIB),calib,$(call iwip-obj,calib,firmware/config/gen_calib.c),\
  $(call iwip-libs,calib,config app core protocol),-linih -lm))

# $(call calib-refresh,OUT.c,GEN_CALIB ARGS)
define calib-refresh
	@mkdir -p $(dir $(1))
	@$(GEN_CALIB) $(2) > $(1).tmp || { rm -f $(1).tmp; exit 2; }
	@if cmp -s $(1).tmp $(1); then rm -f $(1).tmp; else mv $(1).tmp $(1); echo "calibration: $(1) from $(2)"; fi
endef

endif
