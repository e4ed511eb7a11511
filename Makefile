# IWIP HOSM firmware - one entry point (make help).
#   make demo                     main job: SIL run of paper_sine (bus log, trace, figures)
#   make sil SCENARIO=name [SIL_MODE=realtime] [CALIB=name] [SET=sec.key=val ...]   SIL over SocketCAN
#   make mil SCENARIO=name TRACE=file.csv [CALIB=name] [SET="calib.arithmetic=fixed plant.mlg_scale=1.5"]
#   make figures SCENARIO=name    PNGs from that scenario's trace
#   make test                     Check (plain, ASan+UBSan), pytest, PIL on QEMU, SIL tests in the vcan guest
#   make test-build               every program the tests run (make test's first phase, with -j TEST_JOBS=2)
#   make cross [FW_CALIB=name]    Cortex-M images (M4F float, M0 fixed, STM32F4 HIL) with that calibration, sizes
#   make pil                      processor-in-the-loop under QEMU: target vs host, bit for bit
#   make bench                    instr/step on QEMU targets and host, footprint, MIL and SIL figures
#   make faults                   paper_sine through every fault class of the gateway: the table
#   make fuzz [FUZZ_SECONDS=60]   libFuzzer on the frame path and the scenario parser
#   make fuzz-long [FUZZ_LONG_RUNS=10000000]   each fuzz target until that many executions (not in make test)
#   make lint                     cppcheck (MISRA C:2012 addon) + clang-tidy; fails on new findings
#   make sil GATEWAY="id=0x110,kind=drop,rate=0.05,seed=1;..."   SIL through the fault gateway
#   make table [DURATION=60] [SEEDS=1000] [CALIB=name] [SET=calib.arithmetic=fixed]   closed-loop table (20 seeds),
#                                 and the model-error block (plant mlg/I x0.5 .. x2 of the calibration)
#   make compare                  every law (hosm, lqg, sta) on the same plant and seeds: build/compare/
#   make sweep SWEEP=sweeps/robustness.toml [SWEEP_ARGS="--resume"|"--scheduler tcp://H:P"]
#                                 parameter sweep / Monte Carlo on dask (build/sweep/NAME/)
#   make design-figures           why the observer form and the discretisation (PNGs)
#   make docs-tables              rewrite the key tables of docs/calibration.md, scenarios/README.md
#   make results                  rewrite docs/results.md's generated tables (MIL, PIL and host instruction counts, footprint)
#   make fmu                      FMI 2.0 co-simulation FMUs of the firmware and the plant (build/fmu/*.fmu, docs/fmu.md)
# Every target that needs packages first runs tools/install-deps.sh, which
# installs only what is missing (apt-get as root, pip for Python packages).

SHELL      := /bin/bash
CC         ?= cc
PYTHON     ?= python3
BUILD      ?= build
# compile_commands.json (its rule is at the end); defined before any rule names it
CDB        := $(BUILD)/compile_commands.json
SCENARIO   ?= paper_sine
SCN_NAME    = $(basename $(notdir $(SCENARIO)))
TRACE      ?= $(BUILD)/traces/$(SCN_NAME).csv
FIGDIR     ?= $(BUILD)/figures/$(SCN_NAME)
SIL_MODE   ?= lockstep
CANLOG     ?= $(TRACE:.csv=.log)
SET        ?=
SET_ARGS    = $(foreach s,$(SET),--set $(s)) $(if $(CALIB),--calib $(CALIB))
# CALIB=name|path: the firmware's calibration instead of the scenario's [firmware] one
CALIB      ?=
# GATEWAY="rule;rule": SIL through the fault-injection gateway (firmware on vcan0,
# plant on vcan1; rule syntax: python3 -m iwip_tools.gateway --help)
GATEWAY    ?=
GW_ARGS     = $(foreach r,$(subst ;, ,$(GATEWAY)),--gateway '$(r)')
# the interpreter itself, not a pyenv shim: the vcan guest has no pyenv state
PYEXE       = $(shell $(PYTHON) -c 'import sys; print(sys.executable)')

WARN       := -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes \
              -Wdouble-promotion
CSTD       := -std=c99 -D_DEFAULT_SOURCE
OPT        ?= -O2 -g
CFLAGS_ALL  = $(CSTD) $(WARN) $(OPT) -Ifirmware/core -Ifirmware/config
SAN        := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
LIBS       := -linih -lm
CHECK_LIBS  = $(shell pkg-config --libs check 2>/dev/null || echo -lcheck)

CHECK_CFLAGS := $(shell pkg-config --cflags check 2>/dev/null)
CFLAGS_ASAN  = $(CFLAGS_ALL) $(SAN)
CFLAGS_CHECK = $(CFLAGS_ALL) -Wno-missing-prototypes -Wno-double-promotion $(CHECK_CFLAGS)
CFLAGS_ASAN_CHECK = $(CFLAGS_ALL) $(SAN) -Wno-missing-prototypes -Wno-double-promotion $(CHECK_CFLAGS)

# the layers (source lists and templates: firmware/config/config.mk; docs/build.md)
include firmware/config/config.mk
SIL_SRC    := $(filter-out %/fw_main.c,$(wildcard firmware/port/linux-socketcan/*.c))
HOST_MAINS := host_sim/mil.c host_sim/sim_main.c
HOST_SRC   := $(filter-out $(HOST_MAINS),$(wildcard host_sim/*.c))
TEST_SRC   := $(wildcard tests/c/*.c)

.PHONY: all deps demo mil sil fmu figures design-figures docs-tables table sweep compare test test-c test-py test-sil test-pil \
        test-fuzz test-build bench clean help

all: $(BUILD)/mil $(BUILD)/iwip-fw $(BUILD)/iwip-sim $(BUILD)/compile_commands.json

help:
	@sed -n 's/^#   //p' Makefile

deps:
	@tools/install-deps.sh

# --- host programs ---------------------------------------------------------
# plain (host) and ASan+UBSan (asan) objects, one archive per layer; the Check
# suite's own files with its relaxed warnings (check, asan-check)
$(eval $(call iwip-variant,host,CC,CFLAGS_ALL))
$(eval $(call iwip-variant,asan,CC,CFLAGS_ASAN))
$(eval $(call iwip-variant,check,CC,CFLAGS_CHECK))
$(eval $(call iwip-variant,asan-check,CC,CFLAGS_ASAN_CHECK))
HOST_LAYERS := core protocol app config loopback linux-socketcan host_sim
define host-layers
$(eval $(call iwip-lib,$(1),core,$(FW_CORE_SRC)))
$(eval $(call iwip-lib,$(1),protocol,$(FW_PROTO_SRC)))
$(eval $(call iwip-lib,$(1),app,$(FW_APP_SRC)))
$(eval $(call iwip-lib,$(1),config,$(CONFIG_SRC)))
$(eval $(call iwip-lib,$(1),loopback,$(LOOPBACK_SRC)))
$(eval $(call iwip-lib,$(1),linux-socketcan,$(SIL_SRC)))
$(eval $(call iwip-lib,$(1),host_sim,$(HOST_SRC)))
endef
$(call host-layers,host)
$(call host-layers,asan)
# the firmware process links no plant, simulator node, trace or metrics
FW_LAYERS  := app config core protocol loopback
define host-programs
$(eval $(call iwip-program,$(2)/mil,$(1),$(call iwip-obj,$(1),host_sim/mil.c),$(call iwip-libs,$(1),host_sim $(FW_LAYERS)),$(LIBS),| $(BUILD)))
$(eval $(call iwip-program,$(2)/iwip-fw,$(1),$(call iwip-obj,$(1),firmware/port/linux-socketcan/fw_main.c),$(call iwip-libs,$(1),linux-socketcan $(FW_LAYERS)),$(LIBS),| $(BUILD)))
$(eval $(call iwip-program,$(2)/iwip-sim,$(1),$(call iwip-obj,$(1),host_sim/sim_main.c),$(call iwip-libs,$(1),host_sim linux-socketcan $(FW_LAYERS)),$(LIBS),| $(BUILD)))
$(eval $(call iwip-program,$(2)/check_all,$(3),$(call iwip-obj,$(3),$(TEST_SRC)),$(call iwip-libs,$(1),host_sim linux-socketcan $(FW_LAYERS)),$(CHECK_LIBS) $(LIBS),| $(BUILD)))
endef
$(call host-programs,host,$(BUILD),check)
$(call host-programs,asan,$(BUILD)/asan,asan-check)

$(BUILD):
	@mkdir -p $@ $@/traces $@/figures

# --- the main job and its parts ---------------------------------------------
mil: deps $(BUILD)/mil
	@mkdir -p $(dir $(TRACE))
	$(BUILD)/mil $(SCENARIO) $(SET_ARGS) --trace $(TRACE) --json $(TRACE:.csv=.json)

figures: deps
	@test -f $(TRACE) || $(MAKE) --no-print-directory mil SCENARIO=$(SCENARIO) TRACE=$(TRACE)
	PYTHONPATH=tools $(PYTHON) -m iwip_tools.figures $(TRACE) --out $(FIGDIR)

# SIL: firmware and simulator as two processes on a real SocketCAN bus, the
# bus logged with python-can; natively where the kernel has vcan, else in the
# throwaway QEMU guest of tools/vcan. Figures are drawn on the host afterwards.
sil: deps $(BUILD)/iwip-fw $(BUILD)/iwip-sim
	@mkdir -p $(dir $(TRACE))
	tools/vcan run $(if $(GATEWAY),-i vcan0 -i vcan1) -- env PYTHONPATH=tools IWIP_BUILD=$(BUILD) \
	  $(PYEXE) -m iwip_tools.sil $(SCENARIO) --mode $(SIL_MODE) $(SET_ARGS) $(GW_ARGS) --trace $(TRACE) --log $(CANLOG) --json $(TRACE:.csv=.json)
	$(MAKE) --no-print-directory figures SCENARIO=$(SCENARIO) TRACE=$(TRACE)

demo: deps
	$(MAKE) --no-print-directory sil SCENARIO=$(SCENARIO) TRACE=$(TRACE)

design-figures: deps $(BUILD)/mil
	PYTHONPATH=tools IWIP_BUILD=$(BUILD) $(PYTHON) -m iwip_tools.design --out $(BUILD)/figures/design

docs-tables: $(BUILD)/mil $(GEN_CALIB)
	$(PYTHON) tools/docs_tables.py --build $(BUILD) --write

# every law on the same plant and seeds (sweeps/compare.toml): build/compare/compare.{json,md,png}
compare: deps $(BUILD)/mil
	PYTHONPATH=tools IWIP_BUILD=$(BUILD) $(PYTHON) -m iwip_tools.compare $(if $(SWEEP_ARGS),-- $(SWEEP_ARGS))

SWEEP ?= sweeps/smoke.toml
sweep: deps $(BUILD)/mil
	PYTHONPATH=tools IWIP_BUILD=$(BUILD) $(PYTHON) -m iwip_tools.sweep $(SWEEP) $(SWEEP_ARGS)

table: deps $(BUILD)/mil
	PYTHONPATH=tools IWIP_BUILD=$(BUILD) $(PYTHON) -m iwip_tools.seeds $(if $(DURATION),--duration $(DURATION)) $(if $(SEEDS),--seeds $(SEEDS)) $(SET_ARGS)

# --- Cortex-M images, processor-in-the-loop, HIL port (cross.mk, pil.mk, stm32f4.mk) --
include firmware/config/config.mk
include firmware/port/cortex-m/cross.mk
include tests/pil/pil.mk
include firmware/port/stm32f4/stm32f4.mk
cross: hil-fw

# --- reliability: fault-injection table, fuzzing, static analysis -------------
include tools/faults.mk
include tests/fuzz/fuzz.mk
include tools/lint/lint.mk
include tools/results.mk
include fmu/fmu.mk

# --- tests ------------------------------------------------------------------
# the build phase first, in parallel (TEST_JOBS; unless make already runs with
# -j), its output grouped per target; then every test phase in turn, as before
TEST_JOBS  ?= 2
TEST_BUILD  = $(BUILD)/check_all $(BUILD)/asan/check_all $(BUILD)/mil $(BUILD)/asan/mil \
              $(BUILD)/iwip-fw $(BUILD)/iwip-sim $(BUILD)/asan/iwip-fw $(BUILD)/asan/iwip-sim \
              $(GEN_CALIB) $(CROSS_ELFS) $(PIL_HOST) $(STM32_DIR)/test_bxcan_timing \
              $(FUZZ_REPLAY) $(FUZZ_BINS) $(CDB) $(FMUS)
test-build: $(TEST_BUILD) hil-fw

test: deps
	$(MAKE) --no-print-directory $(if $(findstring jobserver,$(MAKEFLAGS)),,-j$(TEST_JOBS)) -Otarget test-build
	$(MAKE) --no-print-directory test-c
	$(MAKE) --no-print-directory test-py
	$(MAKE) --no-print-directory test-pil
	$(MAKE) --no-print-directory test-fuzz
	$(MAKE) --no-print-directory lint
	$(MAKE) --no-print-directory test-sil

# the fuzz regressions and seeds replayed (ASan+UBSan), then a short libFuzzer run
test-fuzz: fuzz-regress fuzz-smoke

# PIL on QEMU (M4F float, M0 fixed), the firmware images, the HIL port build
test-pil: cross $(PIL_HOST) $(BUILD)/mil stm32-timing-test
	BUILD=$(BUILD) tests/pil/run_pil.sh --quiet
	BUILD=$(BUILD) tests/pil/run_fw.sh

test-c: $(BUILD)/check_all $(BUILD)/asan/check_all
	$(BUILD)/check_all
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 $(BUILD)/asan/check_all

test-py: $(BUILD)/mil $(BUILD)/asan/mil $(BUILD)/iwip-fw $(BUILD)/iwip-sim $(GEN_CALIB) $(CROSS_DIR)/m4f/pil_f32.elf $(PIL_HOST) \
         $(CDB)
	PYTHONPATH=tools IWIP_BUILD=$(BUILD) $(PYTHON) -m pytest -q tests/py

# SIL tests need a real vcan0: one vcan guest boot for the whole suite
test-sil: $(BUILD)/mil $(BUILD)/iwip-fw $(BUILD)/iwip-sim $(BUILD)/asan/iwip-fw $(BUILD)/asan/iwip-sim
	tools/vcan run -i vcan0 -i vcan1 -- env PYTHONPATH=tools IWIP_BUILD=$(BUILD) IWIP_REQUIRE_VCAN=1 \
	  $(PYEXE) -m pytest -q tests/sil

# --- benchmarks (figures, not pass/fail) --------------------------------------
$(BUILD)/vcan_pingpong: tests/bench/vcan_pingpong.c | $(BUILD)
	$(CC) -std=c99 -O2 -Wall -Wextra -Werror $< -o $@

bench: deps $(BUILD)/mil cross $(PIL_HOST) $(BUILD)/iwip-fw $(BUILD)/iwip-sim $(BUILD)/vcan_pingpong
	@tools/bench-cross.sh $(BUILD)
	@echo
	@tools/bench.sh $(BUILD)
	@echo
	@PYTHONPATH=tools IWIP_BUILD=$(BUILD) $(PYTHON) -m iwip_tools.sweep_bench
	@echo "SIL, measured inside one vcan guest run (emulated timings):"
	@tools/vcan run -- tools/bench-sil.sh $(BUILD)

clean:
	rm -rf $(BUILD)

# --- compile_commands.json: every object's command, from the variables above --
# (the plain host variant first: a tool that takes a file's first entry gets
# the host view; tools/lint/lint.py picks a Cortex-M entry for target code)
# (CDB itself is defined at the top: rules above name it as a prerequisite)
comma        := ,
cdb-json      = $(subst \,\\,$(subst ",\",$(1)))
cdb-variant   = $(firstword $(subst /, ,$(patsubst $(IWIP_OBJ)/%,%,$(1))))
cdb-source    = $(patsubst gen/%,$(BUILD)/%,$(patsubst $(IWIP_OBJ)/$(call cdb-variant,$(1))/%.o,%.c,$(1)))
cdb-entry     = {"directory": "$(call cdb-json,$(CURDIR))", "file": "$(call cdb-source,$(1))", "output": "$(1)", "command": "$(call cdb-json,$(IWIP_CMD_$(call cdb-variant,$(1))) -MMD -MP -c $(call cdb-source,$(1)) -o $(1))"}
CDB_VARIANTS  = host $(filter-out host,$(IWIP_VARIANTS))
CDB_OBJS      = $(foreach v,$(CDB_VARIANTS),$(sort $(filter $(IWIP_OBJ)/$(v)/%,$(IWIP_ALL_OBJS))))
CDB_SRC_DIRS  = $(sort $(dir $(filter-out $(BUILD)/%,$(foreach o,$(IWIP_ALL_OBJS),$(call cdb-source,$(o))))))
define nl


endef
$(CDB): $(MAKEFILE_LIST) $(foreach v,$(IWIP_VARIANTS),$(IWIP_OBJ)/$(v)/flags) $(CDB_SRC_DIRS)
	@mkdir -p $(@D)
	$(file >$@,[$(nl)$(call cdb-entry,$(firstword $(CDB_OBJS)))$(foreach o,$(wordlist 2,$(words $(CDB_OBJS)),$(CDB_OBJS)),$(comma)$(nl)$(call cdb-entry,$(o)))$(nl)])
	@echo "compile_commands: $@ ($(words $(CDB_OBJS)) objects)"

# every object's header dependencies (-MMD -MP), the last thing read
-include $(IWIP_DEPFILES)
