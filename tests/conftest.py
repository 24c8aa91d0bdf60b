"""Shared fixtures. Helpers to drive FMUs live in support/fmu_harness.py."""
from pathlib import Path

import pytest

from support.fmu_harness import Fmu

# Files whose tests hold wall-clock bounds (12 ms pacing, reply deadlines, lateness
# percentiles). make test runs them in a pass of their own, one at a time, after
# the rest has run on every core: a neighbour test must not steal their time.
REALTIME_FILES = {
    "test_hil_realtime.py", "test_hil_faults.py", "test_hil_sanitizer.py", "test_hil_wire.py",
    "test_hil_security.py", "test_hil_errors.py", "test_hil_pipelined.py", "test_hil_swap.py",
    "test_hil_firmware.py", "test_dual_loop_hil.py", "test_live_view.py", "test_master_runtime.py",
    "test_hil_late_bases.py",
}


def pytest_collection_modifyitems(items):
    for item in items:
        if Path(str(item.fspath)).name in REALTIME_FILES:
            item.add_marker(pytest.mark.realtime)


@pytest.fixture
def open_fmu():
    """open_fmu(path, **kw) -> Fmu; every instance is freed after the test."""
    opened = []

    def _open(path, **kw):
        f = Fmu(path, **kw)
        opened.append(f)
        return f

    yield _open
    for f in opened:
        f.free()
