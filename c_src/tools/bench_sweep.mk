# `make bench-sweep`: only the sweep benchmark of `make bench` (tests/bench/bench_sweep.py),
# its 10,000-run sweep of scenario 5.1 included (minutes on 2 cores; BENCH_SWEEP_10K=0 leaves it out).
.PHONY: bench-sweep
bench-sweep: fmus
	$(VENV)/bin/pip install --disable-pip-version-check -q -r requirements-bench.txt
	$(PY) -m pytest tests/bench/bench_sweep.py -p no:cacheprovider -s $(PYTEST_ARGS) -o python_files='bench_*.py'
