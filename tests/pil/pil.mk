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
PIL_HOST_FW_CFLAGS   = $(PIL_HOST_CFLAGS) $(FW_BUS_DEPTH)
PIL_HOST_POWF_CFLAGS = $(PIL_HOST_CFLAGS) -include firmware/core/variants/fmath_f32_powf.h
$(eval $(call iwip-variant,pil-host,CC,PIL_HOST_FW_CFLAGS))
$(eval $(call iwip-variant,pil-host-powf,CC,PIL_HOST_POWF_CFLAGS))
# the targets' layers, for the host: both arithmetics (archives: each program
# links what it references); no start-up, semihosting or crt0
PIL_HOST_CM := $(CM_PORT)/pil_run.c $(CM_PORT)/fw_stub.c
define pil-host-layers
$(eval $(call iwip-lib,$(1),cortex-m,$(PIL_HOST_CM)))
$(eval $(call iwip-lib,$(1),core,$(sort $(FW_CORE_F32) $(FW_CORE_Q31))))
$(eval $(call iwip-lib,$(1),app,$(FW_APP_COMMON) firmware/app/law_f32.c firmware/app/law_q31.c))
$(eval $(call iwip-lib,$(1),protocol,$(FW_PROTO_SRC)))
$(eval $(call iwip-lib,$(1),loopback,$(LOOPBACK_SRC)))
endef
$(call pil-host-layers,pil-host)
$(call pil-host-layers,pil-host-powf)

# $(call pil-host-program,NAME,VARIANT,SOURCES,LAYERS)
pil-host-program = $(call iwip-program,$(CROSS_DIR)/host/$(1),$(2),$(call iwip-obj,$(2),$(3)),\
  $(call iwip-libs,$(2),$(4)),-lm,tests/pil/pil.mk)
$(eval $(call pil-host-program,pil_f32,pil-host,tests/pil/pil_host.c $(CM_PORT)/pil_out_f32.c,cortex-m app core))
$(eval $(call pil-host-program,pil_f32_powf,pil-host-powf,tests/pil/pil_host.c $(CM_PORT)/pil_out_f32.c,cortex-m app core))
$(eval $(call pil-host-program,pil_q31,pil-host,tests/pil/pil_host.c $(CM_PORT)/pil_out_q31.c,cortex-m app core))
$(eval $(call pil-host-program,fw_f32,pil-host,tests/pil/fw_host.c $(CM_PORT)/fw_law_f32.c $(CROSS_DIR)/calib_f32.c,cortex-m app protocol loopback core))
$(eval $(call pil-host-program,fw_q31,pil-host,tests/pil/fw_host.c $(CM_PORT)/fw_law_q31.c $(CROSS_DIR)/calib_q31.c,cortex-m app protocol loopback core))

PIL_HOST = $(CROSS_DIR)/host/pil_f32 $(CROSS_DIR)/host/pil_f32_powf $(CROSS_DIR)/host/pil_q31 \
           $(CROSS_DIR)/host/fw_f32 $(CROSS_DIR)/host/fw_q31

.PHONY: pil
pil: cross $(PIL_HOST) $(BUILD)/mil
	BUILD=$(BUILD) tests/pil/run_pil.sh
	BUILD=$(BUILD) tests/pil/run_fw.sh
