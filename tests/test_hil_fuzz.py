"""HIL frames from a wire that lies: mutated and random frames fed to the
target's and the proxy's decoders (c_src/fuzz/hil_fuzz_*.c), plain and under
ASan+UBSan. Each driver checks on its own (c_src/fuzz/wire_model.c, the
protocol written again) that every bad frame is counted exactly once, that
each reply is the one the protocol asks for and that the session keeps
working. The test suite feeds a few ten thousand frames per side; `make fuzz`
feeds VSA_HIL_FUZZ_FRAMES (1,000,000)."""
import os
import subprocess

import pytest

from fmu_harness import REPO

FRAMES = int(os.environ.get("VSA_HIL_FUZZ_FRAMES", "20000"))
FUZZ = REPO / "build" / "fuzz"
SANITIZER_ENV = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:exitcode=86",
                 "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1:exitcode=87"}


def run_fuzzer(binary, *args):
    path = FUZZ / binary
    assert path.is_file(), f"{path} is missing: run `make test-fmus` (make test does)"
    r = subprocess.run([str(path), "--frames", str(FRAMES), *args], capture_output=True, text=True,
                       env=dict(os.environ, **SANITIZER_ENV), timeout=1800)
    print(r.stdout.strip())
    for marker in ("AddressSanitizer", "runtime error:", "LeakSanitizer"):
        assert marker not in r.stderr, r.stderr[-6000:]
    findings = [line for line in r.stderr.splitlines() if "FINDING" in line]
    assert r.returncode == 0 and not findings, (r.returncode, findings, r.stderr[-3000:])
    assert f"{FRAMES} frames injected" in r.stdout and "0 findings" in r.stdout, r.stdout
    return r.stdout


@pytest.mark.parametrize("build", ["", "-asan"])
@pytest.mark.parametrize("transport", ["datagram", "serial"])
def test_target_survives_lying_wire(build, transport):
    out = run_fuzzer(f"hil_fuzz_target{build}", *(["--serial"] if transport == "serial" else []))
    assert "(exact)" in out
