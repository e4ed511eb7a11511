# IWIP HOSM firmware - one entry point (make help).
#   make demo                     main job: SIL run of paper_sine (bus log, trace, figures)
#   make sil SCENARIO=name [SIL_MODE=realtime] [CALIB=name] [SET=sec.key=val ...]   SIL over SocketCAN
#   make mil SCENARIO=name TRACE=file.csv [CALIB=name] [SET="calib.arithmetic=fixed plant.mlg_scale=1.5"]
#   make figures SCENARIO=name    PNGs from that scenario's trace
#   make test                     Check (plain, ASan+UBSan), pytest, PIL on QEMU, SIL tests in the vcan guest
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
# Every target that needs packages first runs tools/install-deps.sh, which
# installs only what is missing (apt-get as root, pip for Python packages).

SHELL      := /bin/bash
CC         ?= cc
PYTHON     ?= python3
BUILD      ?= build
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

CORE_SRC   := $(wildcard firmware/core/*.c)
PROTO_SRC  := firmware/protocol/e2e.c firmware/protocol/crc32.c firmware/protocol/gen/iwip.c \
              firmware/protocol/iwip_msg.c
APP_SRC    := firmware/app/app.c firmware/app/app_rx.c firmware/app/app_sm.c firmware/app/app_emcy.c firmware/app/app_nmt.c firmware/app/law_f32.c firmware/app/law_lqg_f32.c firmware/app/law_sta_f32.c firmware/app/law_q31.c firmware/port/loopback/can_loopback.c
# the firmware, and its calibration on the host (config.mk: CONFIG_SRC)
FW_SRC      = $(CORE_SRC) $(PROTO_SRC) $(APP_SRC) $(CONFIG_SRC)
HOST_SRC   := host_sim/plant.c host_sim/motor.c host_sim/feasible.c host_sim/rng.c host_sim/scenario.c host_sim/trace.c \
              host_sim/metrics.c host_sim/simnode.c host_sim/law_record.c host_sim/outfile.c \
              host_sim/run_args.c
TEST_SRC   := $(wildcard tests/c/*.c)
HDRS       := $(wildcard firmware/*/*.h firmware/port/*/*.h firmware/protocol/gen/*.h \
              host_sim/*.h tests/c/*.h)

.PHONY: all deps demo mil sil figures design-figures docs-tables table sweep compare test test-c test-py test-sil test-pil \
        test-fuzz bench clean help

SIL_SRC    := firmware/port/linux-socketcan/can_socketcan.c firmware/port/linux-socketcan/rt_stats.c

all: $(BUILD)/mil $(BUILD)/iwip-fw $(BUILD)/iwip-sim

help:
	@sed -n 's/^#   //p' Makefile

deps:
	@tools/install-deps.sh

# --- host programs ---------------------------------------------------------
$(BUILD)/mil: host_sim/mil.c $(FW_SRC) $(HOST_SRC) $(HDRS) | $(BUILD)
	$(CC) $(CFLAGS_ALL) host_sim/mil.c $(FW_SRC) $(HOST_SRC) $(LIBS) -o $@

# the firmware process links no plant, simulator node, trace or metrics
$(BUILD)/iwip-fw: firmware/port/linux-socketcan/fw_main.c $(FW_SRC) $(SIL_SRC) $(HDRS) | $(BUILD)
	$(CC) $(CFLAGS_ALL) firmware/port/linux-socketcan/fw_main.c $(FW_SRC) $(SIL_SRC) $(LIBS) -o $@

$(BUILD)/iwip-sim: host_sim/sim_main.c $(FW_SRC) $(SIL_SRC) $(HOST_SRC) $(HDRS) | $(BUILD)
	$(CC) $(CFLAGS_ALL) host_sim/sim_main.c $(FW_SRC) $(SIL_SRC) $(HOST_SRC) $(LIBS) -o $@

$(BUILD)/asan/mil: host_sim/mil.c $(FW_SRC) $(HOST_SRC) $(HDRS) | $(BUILD)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(SAN) host_sim/mil.c $(FW_SRC) $(HOST_SRC) $(LIBS) -o $@

$(BUILD)/asan/iwip-fw: firmware/port/linux-socketcan/fw_main.c $(FW_SRC) $(SIL_SRC) $(HDRS) | $(BUILD)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(SAN) firmware/port/linux-socketcan/fw_main.c $(FW_SRC) $(SIL_SRC) $(LIBS) -o $@

$(BUILD)/asan/iwip-sim: host_sim/sim_main.c $(FW_SRC) $(SIL_SRC) $(HOST_SRC) $(HDRS) | $(BUILD)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(SAN) host_sim/sim_main.c $(FW_SRC) $(SIL_SRC) $(HOST_SRC) $(LIBS) -o $@

$(BUILD)/check_all: $(TEST_SRC) $(FW_SRC) $(HOST_SRC) $(SIL_SRC) $(HDRS) | $(BUILD)
	$(CC) $(CFLAGS_ALL) -Wno-missing-prototypes -Wno-double-promotion $(shell pkg-config --cflags check 2>/dev/null) \
	  $(TEST_SRC) $(FW_SRC) $(HOST_SRC) $(SIL_SRC) $(CHECK_LIBS) $(LIBS) -o $@

$(BUILD)/asan/check_all: $(TEST_SRC) $(FW_SRC) $(HOST_SRC) $(SIL_SRC) $(HDRS) | $(BUILD)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(SAN) -Wno-missing-prototypes -Wno-double-promotion $(shell pkg-config --cflags check 2>/dev/null) \
	  $(TEST_SRC) $(FW_SRC) $(HOST_SRC) $(SIL_SRC) $(CHECK_LIBS) $(LIBS) -o $@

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

# --- tests ------------------------------------------------------------------
test: deps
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

test-py: $(BUILD)/mil $(BUILD)/asan/mil $(BUILD)/iwip-fw $(BUILD)/iwip-sim $(GEN_CALIB) $(CROSS_DIR)/m4f/pil_f32.elf $(PIL_HOST)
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
