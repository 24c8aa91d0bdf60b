"""The (u, dV) <-> (V1, V2) rule and eq. 4, shared by the PID scheduler (forward) and the
AVSA plant (inverse): c_src/common/avsa_map.c compiled here, checked against the rule and
eq. 4 written in tests/support/avsa_reference.py, and round-tripped through the plant FMUs."""
import ctypes
import math

import numpy as np
import pytest

from support.avsa_plant_fmu import make_plant  # noqa: F401 (fixture)
from support.fmu_harness import REPO
from support.host_lib import build_shared
from support.avsa_reference import dv_from_stiffness, effective_input, voltages

SOURCE = REPO / "c_src" / "common" / "avsa_map.c"


@pytest.fixture(scope="module")
def avsa_map(tmp_path_factory):
    so = build_shared(SOURCE, tmp_path_factory.mktemp("avsa_map"), "avsa_map", libs=["-lm"])
    d = ctypes.c_double
    so.avsa_split.argtypes = [d, d, d, ctypes.POINTER(d), ctypes.POINTER(d)]
    so.avsa_split.restype = ctypes.c_int
    so.avsa_dv_from_stiffness.argtypes = [ctypes.c_int, d]
    so.avsa_dv_from_stiffness.restype = d

    def split(u, dV, v_max=12.0):
        V1, V2 = d(), d()
        clamped = so.avsa_split(u, dV, v_max, ctypes.byref(V1), ctypes.byref(V2))
        return V1.value, V2.value, clamped

    def dv(branch, S):
        return so.avsa_dv_from_stiffness({"CW": 0, "CCW": 1}[branch], S)

    return split, dv


def test_split_follows_the_documented_rule(avsa_map):
    split, _ = avsa_map
    rng = np.random.default_rng(3)
    for u, dV in zip(rng.uniform(-12, 12, 2000), rng.uniform(0, 12, 2000)):
        V1, V2, clamped = split(float(u), float(dV))
        assert (V1, V2) == voltages(float(u), float(dV)) and clamped == 0
        assert max(abs(V1), abs(V2)) <= 12.0


def test_split_keeps_voltages_within_the_limit(avsa_map):
    split, _ = avsa_map
    for u, dV in [(15.0, 3.0), (-20.0, 1.0), (5.0, 30.0), (-12.0, 12.5), (3.0, -1.0)]:
        V1, V2, clamped = split(u, dV)
        assert clamped == 1 and max(abs(V1), abs(V2)) <= 12.0
    assert split(15.0, 3.0)[:2] == (12.0, 9.0)
    assert split(3.0, -1.0)[:2] == (3.0, 3.0)


def test_eq4_forward_matches_the_paper(avsa_map):
    _, dv = avsa_map
    for branch in ("CW", "CCW"):
        for S in np.linspace(5.0, 50.0, 20):
            assert dv(branch, float(S)) == pytest.approx(dv_from_stiffness(branch, S), rel=1e-14)
    # the paper's range: CW 0.39..4.32 V, CCW 0.97..5.72 V
    assert dv("CW", 5.0) == pytest.approx(0.3897, abs=1e-4)
    assert dv("CCW", 50.0) == pytest.approx(5.7202, abs=1e-4)
    assert dv("CW", 50.0) == pytest.approx(4.3201, abs=1e-4)


@pytest.mark.parametrize("fmi", [2, 3])
def test_scheduler_voltages_come_back_as_the_same_u_and_dv(fmi, avsa_map, make_plant):
    """What the PID scheduler sends (avsa_split of its u and eq. 4 dV) the plant reads back:
    u exactly, dV to within the one rounding of V1 - V2 (half an ulp of |u|)."""
    split, dv = avsa_map
    rng = np.random.default_rng(11 + fmi)
    plant = make_plant(fmi)
    for _ in range(500):
        u = float(rng.uniform(-12, 12))
        branch = "CW" if rng.random() < 0.5 else "CCW"
        dV = dv(branch, float(rng.uniform(5, 50)))
        V1, V2, _ = split(u, dV)
        plant.set(V1=V1, V2=V2)
        assert plant.get("u") == u
        assert abs(plant.get("dV") - dV) <= 0.5 * math.ulp(abs(u)) + 0.5 * math.ulp(dV)
        assert (plant.get("u"), plant.get("dV")) == effective_input(V1, V2)
