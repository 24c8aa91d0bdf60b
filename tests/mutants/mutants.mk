# make mutants: deliberate faults (tests/mutants/faults.toml) applied to scratch copies,
# each caught by the tests that guard it (tests/mutants/README.md). Not part of make test.
.PHONY: mutants

mutants: fmus test-fmus
	$(PY) tests/mutants/run.py $(MUTANTS_ARGS)
