# firmware/config/config.mk - the calibration's host side: gen_calib, which
# turns a calibration file into the C a target image compiles in
# (fw_calib.h), and a recipe that regenerates such a file on every make but
# replaces it only when its content changed (so a different calibration or
# override relinks the image, and the same one does not).
# Included by the top Makefile, cross.mk and stm32f4.mk; paths from the repo root.

ifndef IWIP_CONFIG_MK
IWIP_CONFIG_MK := 1

BUILD        ?= build
CALIB_DIR    ?= firmware/config
CONFIG_SRC   := firmware/config/calib.c firmware/config/calib_ini.c firmware/config/ini_keys.c \
                firmware/config/json_out.c
# what calib.c needs to check a calibration against the cores it configures
CONFIG_NEEDS := $(wildcard firmware/core/*.c) firmware/app/law_f32.c firmware/app/law_lqg_f32.c \
                firmware/app/law_sta_f32.c \
                firmware/app/law_q31.c \
                firmware/protocol/crc32.c
GEN_CALIB    := $(BUILD)/gen_calib

$(GEN_CALIB): firmware/config/gen_calib.c $(CONFIG_SRC) $(CONFIG_NEEDS) \
              $(wildcard firmware/*/*.h firmware/protocol/gen/*.h) firmware/config/config.mk
	@mkdir -p $(dir $@)
	$(CC) -std=c99 -D_DEFAULT_SOURCE -O2 -Wall -Wextra -Werror -Ifirmware/core \
	  $(filter %.c,$^) -linih -lm -o $@

# $(call calib-refresh,OUT.c,GEN_CALIB ARGS)
define calib-refresh
	@mkdir -p $(dir $(1))
	@$(GEN_CALIB) $(2) > $(1).tmp || { rm -f $(1).tmp; exit 2; }
	@if cmp -s $(1).tmp $(1); then rm -f $(1).tmp; else mv $(1).tmp $(1); echo "calibration: $(1) from $(2)"; fi
endef

endif
