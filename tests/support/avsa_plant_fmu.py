"""The built AVSAPlant FMUs (FMI 2 and 3), driven by variable name on top of the shared
harness (conftest.py's open_fmu, fmu_harness.fmu_path: <repo>/fmus/AVSAPlant.fmu and
fmus/fmi3/AVSAPlant.fmu, built by `make fmus`)."""
import itertools

import pytest

from support.fmu_harness import OK, WARNING, fmu_path

_NAMES = itertools.count()


class Plant:
    """One AVSAPlant instance, initialized unless initialize=False. Calls that should
    succeed assert so with the FMU's log; .fmu is the harness object for the others."""

    def __init__(self, open_fmu, fmi, params=None, inputs=None, initialize=True):
        self.fmu = open_fmu(fmu_path("AVSAPlant", fmi), instance_name=f"plant{next(_NAMES)}")
        self.time = 0.0
        self.set(**(params or {}), **(inputs or {}))
        assert self.fmu.enter_init(0.0) == OK, self.fmu.messages()
        if initialize:
            assert self.fmu.exit_init() == OK, self.fmu.messages()

    @property
    def logs(self):
        """(status, message) of every message this instance logged."""
        return [(int(s), m) for s, _, m in self.fmu.log]

    def set(self, **values):
        for name, value in values.items():
            status = self.fmu.set(name, value)
            assert status == OK, f"set {name} = {value!r}: status {status}: {self.fmu.messages()}"

    def get(self, name):
        return self.fmu.value(name)

    def step(self, h):
        status = self.fmu.do_step(self.time, h)
        assert status <= WARNING, \
            f"doStep({self.time}, {h}): status {status}: {self.fmu.messages()}"
        self.time += h


@pytest.fixture
def make_plant(open_fmu):
    """make_plant(fmi, params={...}, inputs={...}, initialize=True) -> Plant"""
    return lambda fmi, **kw: Plant(open_fmu, fmi, **kw)
