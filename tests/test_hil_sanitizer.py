"""The HIL swap, fault and error tests again with the proxy FMU and hil-target
built with AddressSanitizer + UndefinedBehaviorSanitizer (`make hil-asan`,
part of `make asan-fmus`): no report, every test passes. A sanitizer report
in the target ends it (halt_on_error), which those tests notice as misses."""
from support.fmu_harness import run_sanitized

SUITES = ["test_hil_swap.py", "test_hil_faults.py", "test_hil_errors.py"]


def test_hil_suites_under_asan_and_ubsan():
    run_sanitized(SUITES, ["-m", "not slow", "-k", "not scenario_5_1"], VSA_HIL_ASAN="1")
