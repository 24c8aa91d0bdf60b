# compat.mk - the compatibility table of docs/compatibility.md (and its summary line in README.md), from a run of the interoperability
# tests (each records what it measured in results/compat/, tests/support/compat/record.py).
COMPAT_TESTS := tests/test_validate.py tests/test_default_experiment.py tests/test_platforms.py \
                tests/test_ssp.py tests/test_fmi_sim.py

.PHONY: compat-table

compat-table: fmus-all test-fmus
	rm -rf results/compat
	$(PY) -m pytest $(COMPAT_TESTS) -q -p no:cacheprovider
	$(PY) tests/support/compat/table.py --write docs/compatibility.md --summary README.md
