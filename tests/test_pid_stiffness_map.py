"""PIDScheduler stiffness_map: an identified dV(S) map (as `cosim identify` writes
stiffness_map.txt) replaces eq. (4), with the same branch rule (CW cubic when the desired
position is CW, > 0); a bad file is refused with the line."""
import math

import numpy as np
import pytest

from support.fmu_harness import ERROR, OK, fmu_path

MAP = {"CW": (-6e-6, 1.2e-3, 0.038, 0.46), "CCW": (-1.4e-5, 2.1e-3, 0.026, 0.61)}


@pytest.mark.parametrize("version", [2, 3])
def test_map_replaces_eq4(open_fmu, tmp_path, version):
    path = tmp_path / "stiffness_map.txt"
    path.write_text("# dV(S)\n" + "".join(f"{d} " + " ".join(map(repr, c)) + "  # fitted\n" for d, c in MAP.items()))
    f = open_fmu(fmu_path("PIDScheduler", version))
    f.initialize(stiffness_map=str(path))
    for S in (5.0, 17.0, 33.0, 50.0):
        for ref_deg, branch in ((30.0, "CW"), (-30.0, "CCW"), (0.0, "CCW")):
            assert f.set("stiffness_ref", S) == OK
            assert f.set("theta_ref", math.radians(ref_deg)) == OK
            assert f.value("dV") == pytest.approx(np.polyval(MAP[branch], S), rel=1e-14)


@pytest.mark.parametrize("text, words", [("CW 1 2 3 4\n", "no CCW row"),
                                         ("CW 1 2 3 4\nCCW 1 2 x 4\n", "line 2"),
                                         ("CW 1 2 3 4\nUP 1 2 3 4\n", "line 2")])
def test_bad_map_refused(open_fmu, tmp_path, text, words):
    path = tmp_path / "m.txt"
    path.write_text(text)
    f = open_fmu(fmu_path("PIDScheduler"))
    assert f.set("stiffness_map", str(path)) == OK
    assert f.enter_init() == OK
    assert f.exit_init() == ERROR
    assert any(words in m and "stiffness_map" in m for m in f.messages()), f.messages()
