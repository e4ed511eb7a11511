# tools/lint/lint.mk - static analysis of firmware/ (tools/lint/DEVIATIONS.md).
# Include from the top Makefile:
#     include tools/lint/lint.mk
#   make lint            cppcheck (+ MISRA C:2012 addon) and clang-tidy over firmware/,
#                        per-rule table; FAILS on any finding not in the baseline
#   make lint-baseline   accept the current findings (rewrites tools/lint/baseline.txt)
#   make lint-list       every remaining (non-deviated) finding with its line
#   make lint-py         ruff and mypy over tools/ (settings in tools/pyproject.toml);
#                        part of make lint, FAILS on any finding
# Needs: cppcheck (with addons/misra.py, as Debian ships it), clang-tidy, python3
# with ruff and mypy (tools/requirements.txt).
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

LINT_CACHE   := $(abspath $(BUILD))/lint

.PHONY: lint lint-baseline lint-list lint-py

# the flags of every file: compile_commands.json, written by the top Makefile
lint lint-baseline lint-list: $(BUILD)/compile_commands.json

lint: lint-py
	@$(LINT)

# the Python tools: no baseline, every finding fails (caches under $(BUILD)/lint)
lint-py:
	@cd tools && $(LINT_PYTHON) -m ruff check --quiet --cache-dir $(LINT_CACHE)/ruff . \
	  || { echo "lint-py: ruff found the findings above (tools/pyproject.toml)" >&2; exit 1; }
	@cd tools && $(LINT_PYTHON) -m mypy --cache-dir $(LINT_CACHE)/mypy --no-error-summary \
	  || { echo "lint-py: mypy found the errors above (tools/pyproject.toml)" >&2; exit 1; }
	@echo "lint-py: ruff and mypy clean over tools/"

lint-baseline:
	@$(LINT) --update-baseline

lint-list:
	@$(LINT) --list

.DEFAULT_GOAL := $(LINT_SAVED_DEFAULT_GOAL)
