# Two commands for a fresh machine: `make run` and `make test` (see README.md).

PYTHON3 ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
BUILD_FMU := $(PY) c_src/tools/build_fmu.py

MODELS := $(patsubst %/model.toml,%,$(wildcard c_src/models/*/model.toml))
TEST_MODELS := $(patsubst %/model.toml,%,$(wildcard tests/fixture_fmus/*/model.toml))
CONFIG ?= orchestration/configs/default.toml
PYTEST_ARGS ?=
TEST_JOBS ?= auto

.PHONY: all run test fmus test-fmus asan-fmus fuzz bench reproduce tune venv clean

all: fmus

# The environment: pinned packages, and this project installed into it (the `cosim` CLI).
# The live page's plotting library (uPlot) from npm, at the version its lock file pins.
LIVE_WEB := orchestration/live/web
$(STAMP): requirements.txt pyproject.toml $(LIVE_WEB)/package-lock.json
	$(PYTHON3) -m venv $(VENV)
	$(VENV)/bin/pip install --disable-pip-version-check -q -r requirements.txt
	$(VENV)/bin/pip install --disable-pip-version-check -q --no-deps --no-build-isolation -e .
	@if command -v npm >/dev/null; then npm ci --prefix $(LIVE_WEB) --no-audit --no-fund --loglevel=error; \
	else echo "note: no npm (Node.js): the live view (cosim run --live, cosim view) needs it; install npm, then make venv"; fi
	touch $@

venv: $(STAMP)

fmus: $(STAMP)
	$(BUILD_FMU) $(MODELS) --out fmus $(if $(WERROR),--werror)

test-fmus: $(STAMP)
	$(BUILD_FMU) $(TEST_MODELS) --out build/test-fmus --werror --build-dir build/test-fmu

asan-fmus: $(STAMP)
	$(BUILD_FMU) $(MODELS) $(TEST_MODELS) --out build/asan-fmus --sanitize --build-dir build/asan

run: fmus
	$(VENV)/bin/cosim run $(CONFIG)

# Two passes: everything on every core (pytest-xdist, a file's tests on one worker),
# then the tests that hold wall-clock bounds one at a time (marker realtime, tests/conftest.py).
# Both always run; exit 5 (nothing selected, e.g. PYTEST_ARGS names one file) is no failure.
test: $(STAMP)
	$(MAKE) --no-print-directory fmus WERROR=1
	$(MAKE) --no-print-directory test-fmus asan-fmus
	@status=0; \
	for pass in "-m 'not slow and not realtime' -n $(TEST_JOBS) --dist loadfile" "-m 'realtime and not slow'"; do \
	    echo "== pytest $$pass"; \
	    eval $(PY) -m pytest $$pass $(PYTEST_ARGS); s=$$?; \
	    [ $$s = 0 ] || [ $$s = 5 ] || status=$$s; \
	done; exit $$status

# Fuzzing at scale (c_src/fuzz/README.md); the test suite runs the same at small scale.
fuzz: $(STAMP)
	$(MAKE) --no-print-directory fmus test-fmus asan-fmus
	$(FUZZ_ENV) $(PY) -m pytest -s -p no:cacheprovider --durations=0 $(FUZZ_TESTS) $(PYTEST_ARGS)

bench: fmus test-fmus
	$(VENV)/bin/pip install --disable-pip-version-check -q -r requirements-bench.txt
	$(PY) -m pytest tests/bench -p no:cacheprovider -s $(PYTEST_ARGS) -o python_files='bench_*.py'

# The paper's scenarios and the thesis experiment, with a report in results/reproduce/.
reproduce: fmus
	$(PY) -m orchestration.studies.reproduce --out results/reproduce

# Regenerates the 45 GAHAM gain sets the PIDScheduler FMU ships.
tune: $(STAMP)
	$(PY) -m orchestration.studies.tuning

clean:
	rm -rf build fmus/*.fmu fmus/fmi3 results

# Parts of the build that live with their sources (e.g. c_src/hil/hil.mk) add
# their own targets and prerequisites here.
-include $(wildcard c_src/*/*.mk tests/*/*.mk)
