"""The thesis loop through the co-simulation master: the shipped
configs orchestration/configs/thesis_*.toml, their fits against the true
stiffness 30 + 2200 phi^2, and the report section built from them.

Bounds (the goal: 5 % of the true stiffness; measured numbers in the report section and the
AdaptiveController README): the polynomial least-squares mode at 12 ms tracks
within 1e-4 rad and its final coefficients and its (phi, K_hat) fit are within
5 % of the true ones; the scalar method meets 5 % at 3 ms and not at 12 ms."""
import re
from pathlib import Path

import numpy as np
import pytest

import orchestration as co
from orchestration.studies.stiffness_fit import fit_stiffness

CONFIGS = Path(__file__).resolve().parent.parent / "orchestration" / "configs"
TRUE_C0, TRUE_C2 = 30.0, 2200.0


def run(name, **kw):
    return co.run(CONFIGS / f"{name}.toml", out=False, **kw)


def fitted(res):
    f = fit_stiffness(res["plant.phi"], res["controller.K_hat"], t=res.time, t_min=1.0, terms=(0, 2))
    return f.coeffs[0], f.coeffs[2]


@pytest.fixture(scope="module")
def polynomial():
    return run("thesis_polynomial_12ms")


def test_configs_set_the_thesis_experiment(polynomial):
    r = polynomial
    assert r.time[0] == 0.0 and r.time[-1] == pytest.approx(5.004)
    assert np.allclose(np.diff(r.time), 0.012)
    # x(0) = [0, 0, 0.1, 0, 0] and K_hat(0) = 30
    assert r["plant.q"][0] == 0.0 and r["plant.theta"][0] == pytest.approx(0.1)
    assert r["plant.tau_e"][0] == 0.0 and r["controller.K_hat"][0] == pytest.approx(30.0)
    # the plant's stiffness is the thesis's 30 + 2200 phi^2 along the whole run
    np.testing.assert_allclose(r["plant.K"], TRUE_C0 + TRUE_C2 * r["plant.phi"] ** 2, rtol=1e-12)
    # the trajectory covers about the thesis's deformation range (-0.39..0.35 rad)
    assert r["plant.phi"].min() < -0.34 and r["plant.phi"].max() > 0.32
    assert co.load_config(CONFIGS / "thesis_scalar_3ms.toml").simulation.step == pytest.approx(0.003)


def test_polynomial_mode_at_12_ms_tracks_and_meets_the_5_percent_goal(polynomial):
    r = polynomial
    e = r["controller.e"]
    assert np.max(np.abs(e)) < 1e-4, np.max(np.abs(e))
    assert np.max(np.abs(e - (r["plant.q"] - r["signals.yd"]))) < 1e-12  # e is q - yd of the same sample
    c0, c1, c2 = (r[f"controller.c{i}_hat"][-1] for i in range(3))
    assert abs(c0 / TRUE_C0 - 1) < 0.05 and abs(c2 / TRUE_C2 - 1) < 0.05, (c0, c2)
    assert abs(c1) < 0.05 * TRUE_C2 * 0.35, c1  # the odd term stays small against c2 phi^2 over the range
    f0, f2 = fitted(r)
    assert abs(f0 / TRUE_C0 - 1) < 0.05 and abs(f2 / TRUE_C2 - 1) < 0.05, (f0, f2)


def test_scalar_method_is_biased_at_12_ms_and_within_5_percent_at_3_ms():
    c0, c2 = fitted(run("thesis_scalar_12ms"))
    assert c0 / TRUE_C0 - 1 > 0.15 and c2 / TRUE_C2 - 1 < -0.05, (c0, c2)
    r = run("thesis_scalar_3ms")
    c0, c2 = fitted(r)
    assert abs(c0 / TRUE_C0 - 1) < 0.05 and abs(c2 / TRUE_C2 - 1) < 0.05, (c0, c2)
    assert np.max(np.abs(r["controller.e"])) < 1e-4


def test_report_section_states_the_goal_as_its_table_shows(tmp_path):
    from orchestration.studies.reproduce import thesis

    text = thesis.run(tmp_path)
    for png in ("thesis_tracking_error.png", "thesis_K_hat.png", "thesis_fit.png"):
        assert (tmp_path / png).stat().st_size > 10_000, png
        assert f"]({png})" in text
    rows = [r for r in text.splitlines() if r.startswith("| ") and r.endswith(("| met |", "| not met |"))]
    configs = set()
    met = []
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        if cells[2] == "reported":
            assert cells[3:6] == ["28.13", "", "1810"]
            continue
        c0, c2 = float(cells[3]), float(cells[5])
        ok = abs(c0 / TRUE_C0 - 1) <= 0.05 and abs(c2 / TRUE_C2 - 1) <= 0.05
        assert cells[-1] == ("met" if ok else "not met"), row
        configs.add(cells[0])
        if ok:
            met.append(f"{cells[0]}, {cells[2]}")
    assert len(configs) == 4
    goal = re.search(r"\*\*Goal .*\*\*", text).group(0)
    assert all(m in goal for m in met) and (("not met by any" in goal) == (not met))


def test_scalar_method_needs_a_step_of_about_3_ms():
    """The documented choice of thesis_scalar_3ms.toml: at 6 ms the fastest stable
    poles leave c0 more than 5 % off; at 3 ms poles 120 meet 5 % and 160 still run."""
    poles = lambda p: {f"controller.pole{i}": float(p) for i in range(1, 5)}
    c0, _ = fitted(run("thesis_scalar_12ms", overrides={"simulation.step": 0.006, **poles(80)}))
    assert c0 / TRUE_C0 - 1 > 0.05, c0
    # poles 90 at 6 ms are beyond the stable limit: with the torque limit and the fallback
    # the loop stays bounded (and does not track); with them lifted the plant gives up
    r = run("thesis_scalar_12ms", overrides={"simulation.step": 0.006, **poles(90)})
    assert np.max(np.abs((r["plant.q"] - r["signals.yd"])[r.time >= 1.0])) > 0.01
    assert np.max(np.abs(r["controller.tau"])) <= 500.0 + 1e-9
    with pytest.raises(co.StepError):
        run("thesis_scalar_12ms", overrides={"simulation.step": 0.006, **poles(90),
                                             "controller.tau_max": 1e15, "controller.fallback_damping": 0.0})
    c0, c2 = fitted(run("thesis_scalar_3ms", overrides=poles(160)))
    assert abs(c0 / TRUE_C0 - 1) < 0.05 and abs(c2 / TRUE_C2 - 1) < 0.05, (c0, c2)
