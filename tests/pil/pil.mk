# tests/pil/pil.mk - processor-in-the-loop on the host side: the reference
# builds of the PIL replay and of the SysTick firmware images (the same
# sources as the Cortex-M images, for the host, -ffp-contract=off as on the
# target), and `make pil`. Included by the top Makefile after cross.mk.
#
#   make pil   cross + host references, then run_pil.sh (the paper scenarios'
#              MIL vectors replayed on the targets, compared bit for bit) and
#              run_fw.sh (the firmware images against their host builds)

PIL_HOST_CFLAGS := -std=c99 -O2 -ffp-contract=off -Wall -Wextra -Werror -Ifirmware/core \
                   -Ifirmware/config -I$(CM_PORT)

$(CROSS_DIR)/host/pil_f32: tests/pil/pil_host.c $(CM_PORT)/pil_run.c $(PIL_F32_SRC) $(CROSS_HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(PIL_HOST_CFLAGS) $(filter %.c,$^) -lm -o $@

$(CROSS_DIR)/host/pil_f32_powf: tests/pil/pil_host.c $(CM_PORT)/pil_run.c $(PIL_F32_SRC) $(CROSS_HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(PIL_HOST_CFLAGS) -include firmware/core/variants/fmath_f32_powf.h $(filter %.c,$^) -lm -o $@

$(CROSS_DIR)/host/pil_q31: tests/pil/pil_host.c $(CM_PORT)/pil_run.c $(PIL_Q31_SRC) $(CROSS_HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(PIL_HOST_CFLAGS) $(filter %.c,$^) -lm -o $@

FW_HOST_SRC = $(filter-out %/fw_main.c %/semihost.c %/crt0.c,$(FW_COMMON))
$(CROSS_DIR)/host/fw_f32: tests/pil/fw_host.c $(FW_F32_SRC) $(FW_HOST_SRC) $(CROSS_DIR)/calib_f32.c $(CROSS_HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(PIL_HOST_CFLAGS) $(FW_BUS_DEPTH) $(filter %.c,$^) -lm -o $@

$(CROSS_DIR)/host/fw_q31: tests/pil/fw_host.c $(FW_Q31_SRC) $(FW_HOST_SRC) $(CROSS_DIR)/calib_q31.c $(CROSS_HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(PIL_HOST_CFLAGS) $(FW_BUS_DEPTH) $(filter %.c,$^) -lm -o $@

PIL_HOST = $(CROSS_DIR)/host/pil_f32 $(CROSS_DIR)/host/pil_f32_powf $(CROSS_DIR)/host/pil_q31 \
           $(CROSS_DIR)/host/fw_f32 $(CROSS_DIR)/host/fw_q31

.PHONY: pil
pil: cross $(PIL_HOST) $(BUILD)/mil
	BUILD=$(BUILD) tests/pil/run_pil.sh
	BUILD=$(BUILD) tests/pil/run_fw.sh
