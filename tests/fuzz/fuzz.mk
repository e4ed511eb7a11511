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
FUZZ_CORE    := $(wildcard firmware/core/*.c)
FUZZ_PROTO   := firmware/protocol/e2e.c firmware/protocol/crc32.c firmware/protocol/gen/iwip.c \
                firmware/protocol/iwip_msg.c
# the calibration on the host (firmware/config/config.mk)
FUZZ_CONFIG  := $(CONFIG_SRC) firmware/app/law_f32.c firmware/app/law_lqg_f32.c firmware/app/law_sta_f32.c firmware/app/law_q31.c
FUZZ_HDRS    := $(wildcard firmware/*/*.h firmware/port/*/*.h firmware/protocol/gen/*.h \
                host_sim/*.h tests/fuzz/*.h)
FUZZ_COMMON  := tests/fuzz/fuzz_known.c

FUZZ_frames_SRC   := tests/fuzz/fuzz_frames.c $(FUZZ_CORE) $(FUZZ_PROTO) firmware/app/app.c firmware/app/app_rx.c firmware/app/app_sm.c firmware/app/app_emcy.c firmware/app/app_nmt.c \
                     $(FUZZ_CONFIG) firmware/port/loopback/can_loopback.c
FUZZ_frames_LIBS  := -linih -lm
FUZZ_scenario_SRC := tests/fuzz/fuzz_scenario.c host_sim/scenario.c host_sim/plant.c host_sim/motor.c host_sim/feasible.c host_sim/rng.c \
                     $(FUZZ_CORE) $(FUZZ_CONFIG) firmware/protocol/crc32.c
FUZZ_scenario_LIBS := -linih -lm

FUZZ_BINS   := $(addprefix $(FUZZ_DIR)/bin/fuzz_,$(FUZZ_TARGETS))
FUZZ_REPLAY := $(addprefix $(FUZZ_DIR)/replay/fuzz_,$(FUZZ_TARGETS))

define FUZZ_TARGET_RULES
$(FUZZ_DIR)/bin/fuzz_$(1): $$(FUZZ_$(1)_SRC) $$(FUZZ_COMMON) $$(FUZZ_HDRS)
	@mkdir -p $$(dir $$@)
	$$(FUZZ_CC) $$(FUZZ_CFLAGS) -fsanitize=fuzzer $$(FUZZ_SAN) $$(FUZZ_$(1)_SRC) $$(FUZZ_COMMON) \
	  $$(FUZZ_$(1)_LIBS) -o $$@

$(FUZZ_DIR)/replay/fuzz_$(1): $$(FUZZ_$(1)_SRC) $$(FUZZ_COMMON) tests/fuzz/replay_main.c $$(FUZZ_HDRS)
	@mkdir -p $$(dir $$@)
	$$(FUZZ_REPLAY_CC) $$(FUZZ_CFLAGS) $$(FUZZ_REPLAY_SAN) $$(FUZZ_$(1)_SRC) $$(FUZZ_COMMON) \
	  tests/fuzz/replay_main.c $$(FUZZ_$(1)_LIBS) -o $$@
endef
$(foreach t,$(FUZZ_TARGETS),$(eval $(call FUZZ_TARGET_RULES,$(t))))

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

$(FUZZ_DIR)/gen_seeds: tests/fuzz/gen_seeds.c firmware/protocol/gen/iwip.c firmware/protocol/e2e.c $(FUZZ_HDRS)
	@mkdir -p $(dir $@)
	$(FUZZ_REPLAY_CC) $(FUZZ_CFLAGS) tests/fuzz/gen_seeds.c firmware/protocol/gen/iwip.c \
	  firmware/protocol/e2e.c -o $@

fuzz-seeds: $(FUZZ_DIR)/gen_seeds
	$(FUZZ_DIR)/gen_seeds tests/fuzz/corpus/frames

fuzz-clean:
	rm -rf $(FUZZ_DIR)

.DEFAULT_GOAL := $(FUZZ_SAVED_DEFAULT_GOAL)
