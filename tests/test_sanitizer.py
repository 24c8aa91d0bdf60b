"""The FMI tests again, against the FMUs built with AddressSanitizer and
UndefinedBehaviorSanitizer (`make asan-fmus`): no report may appear."""
from support.fmu_harness import REPO, run_sanitized

ASAN_DIR = REPO / "build" / "asan-fmus"
SUITES = ["test_fmi_fuzz.py", "test_fmi_misuse.py", "test_fmu_state.py", "test_signals.py",
          "test_avsa_plant.py", "test_avsa_map.py", "test_flexible_joint.py",
          "test_adaptive_controller.py", "test_fuzz_regressions.py", "test_adaptive_exact.py"]


def test_fmi_suites_under_asan_and_ubsan():
    assert (ASAN_DIR / "Signals.fmu").is_file(), "run `make asan-fmus` (make test does)"
    run_sanitized(SUITES, VSA_FMU_DIR=str(ASAN_DIR), VSA_TEST_FMU_DIR=str(ASAN_DIR))
