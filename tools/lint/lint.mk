# tools/lint/lint.mk - static analysis of firmware/ (tools/lint/DEVIATIONS.md).
# Include from the top Makefile:
#     include tools/lint/lint.mk
#   make lint            cppcheck (+ MISRA C:2012 addon) and clang-tidy over firmware/,
#                        per-rule table; FAILS on any finding not in the baseline
#   make lint-baseline   accept the current findings (rewrites tools/lint/baseline.txt)
#   make lint-list       every remaining (non-deviated) finding with its line
# Needs: cppcheck (with addons/misra.py, as Debian ships it), clang-tidy, python3.
# The cppcheck cache lives in $(BUILD)/lint/cppcheck (incremental re-runs). The
# flags come from $(BUILD)/compile_commands.json (the build's own; docs/build.md).

LINT_SAVED_DEFAULT_GOAL := $(.DEFAULT_GOAL)

BUILD        ?= build
LINT_PYTHON  ?= python3
LINT_JOBS    ?= $(shell nproc 2>/dev/null || echo 2)
LINT_TOOLS   ?= cppcheck,clang-tidy
LINT_ARGS    ?=
LINT         := $(LINT_PYTHON) tools/lint/lint.py --build $(BUILD) --jobs $(LINT_JOBS) \
                --tools $(LINT_TOOLS) $(LINT_ARGS)

.PHONY: lint lint-baseline lint-list

# the flags of every file: compile_commands.json, written by the top Makefile
lint lint-baseline lint-list: $(BUILD)/compile_commands.json

lint:
	@$(LINT)

lint-baseline:
	@$(LINT) --update-baseline

lint-list:
	@$(LINT) --list

.DEFAULT_GOAL := $(LINT_SAVED_DEFAULT_GOAL)
