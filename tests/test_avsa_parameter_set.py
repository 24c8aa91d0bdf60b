"""AVSAPlant hammerstein_file: a parameter-set file (as `cosim identify` writes it) replaces
Table 1; the result equals the same coefficients given as parameters; bad files are refused
with the line and the reason."""
import numpy as np
import pytest

from support.avsa_plant_fmu import make_plant  # noqa: F401 (fixture)
from support.avsa_reference import voltages as split_voltages

ROWS = {1: (-1.4, 0.6, -0.2, 0.01, 2e-4, -3e-3), 2: (-0.9, -0.2, 0.1, 0.026, 7e-4, -3e-3),
        3: (-0.88, -0.35, 0.23, 0.044, 9e-4, -2.4e-3), 4: (-1.07, -0.03, 0.1, 0.052, 9e-4, -1.8e-3),
        5: (-1.08, -0.016, 0.092, 0.062, 9e-4, -1.5e-3)}
NAMES = ("a1", "a2", "a3", "r1", "r2", "r3")


def write(path, rows, extra=""):
    path.write_text("# dV a1 a2 a3 r1 r2 r3\n" + "".join(
        f"{dv} " + " ".join(repr(x) for x in c) + "\n" for dv, c in rows.items()) + extra)
    return str(path)


def trace(plant, n=120):
    out = []
    for k in range(n):
        u = 8.0 if (k // 15) % 2 else -7.0
        V1, V2 = split_voltages(u, 1.0 + 4.0 * k / n)
        plant.set(V1=V1, V2=V2)
        plant.step(0.012)
        out.append(plant.get("theta"))
    return np.array(out)


@pytest.mark.parametrize("fmi", [2, 3])
def test_file_equals_parameters(make_plant, fmi, tmp_path):
    f = write(tmp_path / "models.txt", dict(reversed(list(ROWS.items()))))  # any row order
    a = trace(make_plant(fmi, params={"hammerstein_file": f, "theta_limit": 1e6}))
    params = {f"{n}_dV{dv}": c[i] for dv, c in ROWS.items() for i, n in enumerate(NAMES)}
    b = trace(make_plant(fmi, params={**params, "theta_limit": 1e6}))
    assert np.ptp(a) > 0.1
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("fmi", [2])
@pytest.mark.parametrize("case, words", [
    ("missing", "no row for dV = 4"), ("dup", "a second row for dV = 2"),
    ("bad", "line 7: value 4"), ("dv", "dV = 6")])
def test_bad_file_refused(make_plant, fmi, tmp_path, case, words):
    rows = dict(ROWS)
    extra = ""
    if case == "missing":
        del rows[4]
    elif case == "dup":
        extra = "2 " + " ".join(map(repr, ROWS[2])) + "\n"
    elif case == "bad":
        extra = "3 1 2 x 4 5 6\n"
    elif case == "dv":
        extra = "6 " + " ".join(map(repr, ROWS[2])) + "\n"
    f = write(tmp_path / "m.txt", rows, extra)
    plant = make_plant(fmi, params={"hammerstein_file": f}, initialize=False)
    assert plant.fmu.exit_init() >= 3
    msg = " ".join(plant.fmu.messages())
    assert words in msg and "hammerstein_file" in msg, msg
