# tools/results.mk - make results: docs/results.md's deterministic tables,
# written by the commands that produce them (tools/results.py). Included by the
# top Makefile after the cross and PIL makefiles (it needs PIL_HOST).
#
#   make results         regenerate every generated block of docs/results.md
#                        (MIL float and fixed, PIL and host instruction counts, footprint)
#   make results-check   exit 1 if a committed block is stale (tests/py/test_docs.py does the same)

.PHONY: results results-check
results: $(BUILD)/mil cross $(PIL_HOST)
	$(PYTHON) tools/results.py --build $(BUILD) --write

results-check: $(BUILD)/mil cross $(PIL_HOST)
	$(PYTHON) tools/results.py --build $(BUILD) --check

# make test-pil (part of make test) also fails when the generated tables are
# stale: the cross images exist only from here on in a clean-clone make test,
# so tests/py/test_docs.py skips the cross blocks when it runs before them.
test-pil: results-check
