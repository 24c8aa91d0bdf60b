"""The static inverse's slope-zero bisection (c_src/common/pid_sched.c) decides
the midpoints far from the slope's zero by their side and stops once the
bracket is two neighbouring doubles, and with a round limit (12 V) skips the
halvings that only approach the slope's zero, so that a dV change costs the
firmware less; its result must stay the plain 64-step bisection's bit for bit. The C
driver tests/c/pid_sched_bisection.c includes pid_sched.c and compares the two
over 100,000 random statics (both branch directions, flat and steep slopes,
r2 = 0, r3 = 0, zeros near the ends, random and round limits)."""
import shutil
import subprocess

import pytest

from test_hil_support import ROOT

COMMON = ROOT / "c_src" / "common"


def test_the_fast_bisection_gives_the_plain_bisections_bits(tmp_path):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler (Debian package gcc)")
    binary = tmp_path / "pid_sched_bisection"
    sources = [ROOT / "tests" / "c" / "pid_sched_bisection.c"] + [
        COMMON / f"{n}.c" for n in ("avsa_map", "vsa_math", "avsa_schedule", "gain_table", "pid23")]
    subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", f"-I{COMMON}", *map(str, sources),
                    "-o", str(binary), "-lm"], check=True, capture_output=True)
    r = subprocess.run([str(binary), "100000", "7"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "all equal" in r.stdout, r.stdout
    windowed = int(r.stdout.split(" by the window")[0].split()[-1])
    assert windowed > 50000, r.stdout  # the fast path is taken, not only the fallback
    jumped = int(r.stdout.split(" by the jump")[0].split()[-1])
    assert jumped > 40000, r.stdout  # and so is the jump, at the round limits
