# tests/fuzz/fuzz.mk - libFuzzer harnesses of the firmware receive path and the
# scenario parser (tests/fuzz/README.md). Include from the top Makefile:
#     include tests/fuzz/fuzz.mk
#   make fuzz          build, run each target FUZZ_SECONDS (60) s, per-target figures;
#                      fails on a crash. FUZZ_UPDATE_CORPUS=1 merges new coverage
#                      into tests/fuzz/corpus/<target>/ (else only $(BUILD)/fuzz/corpus)
#   make fuzz-smoke    the same, FUZZ_SMOKE_SECONDS (10) s per target (CI)
#   make fuzz-long     each target until FUZZ_LONG_RUNS (10^7) executions (libFuzzer
#                      -runs), FUZZ_LONG_JOBS (nproc) targets at once, one process and
#                      core each; fails on a crash/leak/timeout or fewer executions than
#                      required (FUZZ_LONG_MAX_SECONDS, 0 = no cap, stops it early).
#                      Not part of make test or test-fuzz
#   make fuzz-regress  replay tests/fuzz/regressions/<target>/ and the seeds with a
#                      plain (non-fuzzing) build: $(CC), ASan+UBSan, no libFuzzer
#   make fuzz-seeds    regenerate tests/fuzz/corpus/frames/ (gen_seeds.c)
# Needs clang with libFuzzer (Debian: clang, libclang-rt-14-dev) for fuzz and
# fuzz-smoke; fuzz-regress and fuzz-seeds need only a C99 compiler.

# keep whatever default goal the including Makefile has
FUZZ_SAVED_DEFAULT_GOAL := $(.DEFAULT_GOAL)

BUILD              ?= build
FUZZ_CC            ?= clang
FUZZ_REPLAY_CC     ?= $(CC)
FUZZ_SECONDS       ?= 60
FUZZ_SMOKE_SECONDS ?= 10
FUZZ_UPDATE_CORPUS ?= 0
FUZZ_LONG_RUNS     ?= 10000000
FUZZ_LONG_JOBS     ?= $(shell nproc 2>/dev/null || echo 1)
FUZZ_LONG_MAX_SECONDS ?= 0
# ids of reported but unfixed findings the harnesses tolerate (README.md); empty = strict
# (F1, control characters in scenario error messages, is fixed: host_sim/scenario.c)
FUZZ_KNOWN_OPEN    ?=
FUZZ_DIR           := $(BUILD)/fuzz
FUZZ_TARGETS       := frames scenario

FUZZ_CFLAGS  := -std=c99 -D_DEFAULT_SOURCE -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes \
                -Wmissing-prototypes -g -O1 -Ifirmware/core -Ifirmware/config
FUZZ_SAN     := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FUZZ_REPLAY_SAN ?= $(FUZZ_SAN)
FUZZ_COMMON  := tests/fuzz/fuzz_known.c
# objects: fuzz (clang, libFuzzer's coverage), fuzz-replay (the plain replay
# build) and fuzz-plain (gen_seeds); the layers as archives
FUZZ_LIB_CFLAGS    = $(FUZZ_CFLAGS) -fsanitize=fuzzer $(FUZZ_SAN)
FUZZ_REPLAY_CFLAGS = $(FUZZ_CFLAGS) $(FUZZ_REPLAY_SAN)
$(eval $(call iwip-variant,fuzz,FUZZ_CC,FUZZ_LIB_CFLAGS))
$(eval $(call iwip-variant,fuzz-replay,FUZZ_REPLAY_CC,FUZZ_REPLAY_CFLAGS))
$(eval $(call iwip-variant,fuzz-plain,FUZZ_REPLAY_CC,FUZZ_CFLAGS))
# the scenario target's host_sim part (the parser and what it checks against)
FUZZ_HOST_SIM := host_sim/scenario.c $(wildcard host_sim/plant*.c) host_sim/motor.c host_sim/feasible.c \
                 host_sim/rng.c
define fuzz-layers
$(eval $(call iwip-lib,$(1),core,$(FW_CORE_SRC)))
$(eval $(call iwip-lib,$(1),protocol,$(FW_PROTO_SRC)))
$(eval $(call iwip-lib,$(1),app,$(FW_APP_SRC)))
$(eval $(call iwip-lib,$(1),config,$(CONFIG_SRC)))
$(eval $(call iwip-lib,$(1),loopback,$(LOOPBACK_SRC)))
$(eval $(call iwip-lib,$(1),host_sim,$(FUZZ_HOST_SIM)))
endef
$(call fuzz-layers,fuzz)
$(call fuzz-layers,fuzz-replay)

FUZZ_frames_LAYERS   := app config core protocol loopback
FUZZ_frames_LIBS     := -linih -lm
FUZZ_scenario_LAYERS := host_sim config app core protocol
FUZZ_scenario_LIBS   := -linih -lm

FUZZ_BINS   := $(addprefix $(FUZZ_DIR)/bin/fuzz_,$(FUZZ_TARGETS))
FUZZ_REPLAY := $(addprefix $(FUZZ_DIR)/replay/fuzz_,$(FUZZ_TARGETS))

# $(call fuzz-target,TARGET): the libFuzzer binary and its replay twin
define fuzz-target
$(eval $(call iwip-program,$(FUZZ_DIR)/bin/fuzz_$(1),fuzz,$(call iwip-obj,fuzz,tests/fuzz/fuzz_$(1).c $(FUZZ_COMMON)),$(call iwip-libs,fuzz,$(FUZZ_$(1)_LAYERS)),$(FUZZ_$(1)_LIBS)))
$(eval $(call iwip-program,$(FUZZ_DIR)/replay/fuzz_$(1),fuzz-replay,$(call iwip-obj,fuzz-replay,tests/fuzz/fuzz_$(1).c $(FUZZ_COMMON) tests/fuzz/replay_main.c),$(call iwip-libs,fuzz-replay,$(FUZZ_$(1)_LAYERS)),$(FUZZ_$(1)_LIBS)))
endef
$(foreach t,$(FUZZ_TARGETS),$(call fuzz-target,$(t)))

.PHONY: fuzz fuzz-smoke fuzz-long fuzz-build fuzz-regress fuzz-seeds fuzz-clean

fuzz-build: $(FUZZ_BINS)

# the scenario target's dictionary, from the key tables (never stale)
$(FUZZ_DIR)/scenario.dict: tests/fuzz/gen_dict.py $(BUILD)/mil $(GEN_CALIB)
	@mkdir -p $(dir $@)
	$(BUILD)/mil --keys > $@.scn.md
	$(GEN_CALIB) --doc > $@.cal.md
	$(PYTHON) tests/fuzz/gen_dict.py $@.scn.md $@.cal.md > $@.tmp && mv $@.tmp $@

fuzz: $(FUZZ_BINS) $(FUZZ_DIR)/scenario.dict
	FUZZ_KNOWN_OPEN="$(FUZZ_KNOWN_OPEN)" FUZZ_UPDATE_CORPUS=$(FUZZ_UPDATE_CORPUS) \
	  tests/fuzz/run.sh $(FUZZ_SECONDS) $(FUZZ_DIR) $(FUZZ_TARGETS)

fuzz-smoke: $(FUZZ_BINS) $(FUZZ_DIR)/scenario.dict
	FUZZ_KNOWN_OPEN="$(FUZZ_KNOWN_OPEN)" FUZZ_UPDATE_CORPUS=0 \
	  tests/fuzz/run.sh $(FUZZ_SMOKE_SECONDS) $(FUZZ_DIR) $(FUZZ_TARGETS)

fuzz-long: $(FUZZ_BINS) $(FUZZ_DIR)/scenario.dict
	FUZZ_KNOWN_OPEN="$(FUZZ_KNOWN_OPEN)" FUZZ_UPDATE_CORPUS=$(FUZZ_UPDATE_CORPUS) \
	  tests/fuzz/run.sh -n $(FUZZ_LONG_RUNS) -j $(FUZZ_LONG_JOBS) $(FUZZ_LONG_MAX_SECONDS) \
	  $(FUZZ_DIR) $(FUZZ_TARGETS)

fuzz-regress: $(FUZZ_REPLAY)
	@set -e; for t in $(FUZZ_TARGETS); do \
	  FUZZ_KNOWN_OPEN="$(FUZZ_KNOWN_OPEN)" ASAN_OPTIONS=detect_leaks=1 \
	    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	    $(FUZZ_DIR)/replay/fuzz_$$t tests/fuzz/regressions/$$t tests/fuzz/corpus/$$t; \
	done

$(eval $(call iwip-program,$(FUZZ_DIR)/gen_seeds,fuzz-plain,$(call iwip-obj,fuzz-plain,tests/fuzz/gen_seeds.c firmware/protocol/gen/iwip.c firmware/protocol/e2e.c),,,))

fuzz-seeds: $(FUZZ_DIR)/gen_seeds
	$(FUZZ_DIR)/gen_seeds tests/fuzz/corpus/frames

fuzz-clean:
	rm -rf $(FUZZ_DIR)

.DEFAULT_GOAL := $(FUZZ_SAVED_DEFAULT_GOAL)
