# cross.mk - Cortex-M4F (QEMU mps2-an386) build of the float control step.
# Include from the top-level Makefile (paths are relative to the repo root):
#     include firmware/port/cortex-m/cross.mk
# or use stand-alone:  make -f firmware/port/cortex-m/cross.mk cross
#   make cross       build $(BUILD)/cross/m4f/pil.elf and pil_systick.elf, print sizes
#   make pil         cross + host reference, run under QEMU, diff (tests/pil/run_pil.sh)

BUILD        ?= build
CROSS_PREFIX ?= arm-none-eabi-
CROSS_CC      = $(CROSS_PREFIX)gcc
CROSS_SIZE    = $(CROSS_PREFIX)size
M4F_DIR       = $(BUILD)/cross/m4f
M4F_PORT      = firmware/port/cortex-m

M4F_ARCH     := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
M4F_CFLAGS   := $(M4F_ARCH) -std=c99 -O2 -g -ffp-contract=off -Wall -Wextra -Werror \
                -ffunction-sections -fdata-sections -fstack-usage \
                -Ifirmware/core -I$(M4F_PORT)
M4F_LDFLAGS  := $(M4F_ARCH) --specs=nano.specs --specs=nosys.specs -nostartfiles \
                -T $(M4F_PORT)/mps2_an386.ld -Wl,--gc-sections
M4F_LIBS     := -lm

M4F_CORE_SRC := $(wildcard firmware/core/*.c)
M4F_PORT_SRC := $(M4F_PORT)/startup_m4.c $(M4F_PORT)/semihost.c
M4F_HDRS     := $(wildcard firmware/core/*.h) $(wildcard $(M4F_PORT)/*.h)
M4F_OBJ      := $(patsubst %.c,$(M4F_DIR)/obj/%.o,$(M4F_CORE_SRC) $(M4F_PORT_SRC))

.PHONY: cross pil pil-bins

cross: $(M4F_DIR)/pil.elf $(M4F_DIR)/pil_systick.elf
	$(CROSS_SIZE) $^

$(M4F_DIR)/obj/%.o: %.c $(M4F_HDRS) $(M4F_PORT)/cross.mk
	@mkdir -p $(dir $@)
	$(CROSS_CC) $(M4F_CFLAGS) -c $< -o $@

$(M4F_DIR)/obj/pil_systick.o: $(M4F_PORT)/pil_main.c $(M4F_HDRS) $(M4F_PORT)/cross.mk
	@mkdir -p $(dir $@)
	$(CROSS_CC) $(M4F_CFLAGS) -DPIL_SYSTICK -c $< -o $@

$(M4F_DIR)/pil.elf: $(M4F_OBJ) $(M4F_DIR)/obj/$(M4F_PORT)/pil_main.o $(M4F_PORT)/mps2_an386.ld
	$(CROSS_CC) $(M4F_LDFLAGS) $(filter %.o,$^) $(M4F_LIBS) -Wl,-Map=$@.map -o $@

$(M4F_DIR)/pil_systick.elf: $(M4F_OBJ) $(M4F_DIR)/obj/pil_systick.o $(M4F_PORT)/mps2_an386.ld
	$(CROSS_CC) $(M4F_LDFLAGS) $(filter %.o,$^) $(M4F_LIBS) -Wl,-Map=$@.map -o $@

# host reference: same case, same -ffp-contract=off, host libm
$(M4F_DIR)/host_ref: tests/pil/host_ref.c $(M4F_CORE_SRC) $(M4F_HDRS) $(M4F_PORT)/cross.mk
	@mkdir -p $(dir $@)
	$(CC) -std=c99 -O2 -ffp-contract=off -Wall -Wextra -Werror -Ifirmware/core -I$(M4F_PORT) \
	  tests/pil/host_ref.c $(M4F_CORE_SRC) -lm -o $@

# "same-math" variant: core + case linked with tests/pil/pil_libm.c on both
# sides (portable sinf/cosf/cbrtf in IEEE double), isolating libm differences
M4F_NOBUILTIN := -fno-builtin-sinf -fno-builtin-cosf -fno-builtin-cbrtf
M4F_SM_SRC    := $(M4F_CORE_SRC) $(M4F_PORT_SRC) $(M4F_PORT)/pil_main.c tests/pil/pil_libm.c

$(M4F_DIR)/pil_samemath.elf: $(M4F_SM_SRC) $(M4F_HDRS) $(M4F_PORT)/mps2_an386.ld $(M4F_PORT)/cross.mk
	@mkdir -p $(M4F_DIR)/sm
	cd $(M4F_DIR)/sm && $(CROSS_CC) $(subst -I,-I$(CURDIR)/,$(M4F_CFLAGS)) $(M4F_NOBUILTIN) -c $(addprefix $(CURDIR)/,$(M4F_SM_SRC))
	$(CROSS_CC) $(subst -T ,-T $(CURDIR)/,$(M4F_LDFLAGS)) $(M4F_DIR)/sm/*.o $(M4F_LIBS) -Wl,-Map=$@.map -o $@

$(M4F_DIR)/host_ref_samemath: tests/pil/host_ref.c tests/pil/pil_libm.c $(M4F_CORE_SRC) $(M4F_HDRS) $(M4F_PORT)/cross.mk
	@mkdir -p $(dir $@)
	$(CC) -std=c99 -O2 -ffp-contract=off $(M4F_NOBUILTIN) -Wall -Wextra -Werror -Ifirmware/core -I$(M4F_PORT) \
	  tests/pil/host_ref.c tests/pil/pil_libm.c $(M4F_CORE_SRC) -lm -o $@

pil-bins: cross $(M4F_DIR)/host_ref $(M4F_DIR)/pil_samemath.elf $(M4F_DIR)/host_ref_samemath

pil:
	BUILD=$(BUILD) tests/pil/run_pil.sh
