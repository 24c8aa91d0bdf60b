"""Shared fixtures. Helpers to drive FMUs live in support/fmu_harness.py."""
import pytest

from support.fmu_harness import Fmu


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
