"""Tuning on identified models (`cosim tune --models`): the margins at the holding and the
moving slope, the gain margin at the Nyquist rate, and that the report's margins are those
of the identified models (not of Table 1). Checked against closed forms and the loop built with
python-control from the transfer functions (support/margins_reference.py)."""
import json

import control as ct
import numpy as np
import pytest

from orchestration.studies.tuning import margins, moving_margins, robust
from support import margins_reference as mr

TS = 0.012
# a set shaped like the virtual rig's models: integrators (1 + a1 + a2 + a3 ~ 0), a flat
# cubic static part around 0 V
IDENT = np.array([[-1.44, 0.355, 0.0855, -5e-4, 2.8e-4, -2.15e-3],
                  [-1.29, 0.222, 0.068, 0.0177, 5.7e-4, -2.2e-3],
                  [-1.22, 0.138, 0.082, 0.0331, 7.5e-4, -1.87e-3],
                  [-1.28, 0.250, 0.030, 0.0432, 7.9e-4, -1.49e-3],
                  [-1.26, 0.244, 0.016, 0.0523, 7.6e-4, -1.24e-3]])
COEFFS = list(IDENT.ravel())


def loop_at(model, k, gains):
    """L(z) written out from eqs. (10) and (23) (not margins._polys): k z^2 / (z^3 + a1 z^2
    + a2 z + a3) times P + I Ts/2 (z + 1)/(z - 1) + D N (z - 1) / ((1 + b) z - (1 - b))."""
    a1, a2, a3 = IDENT[model, :3]
    P, I, D, N = gains
    b = N * TS / 2
    z = ct.tf([1.0, 0.0], [1.0], TS)
    G = k * z**2 / (z**3 + a1 * z**2 + a2 * z + a3)
    C = P + I * TS / 2 * (z + 1) / (z - 1) + D * N * (z - 1) / ((1 + b) * z - (1 - b))
    return G * C


@pytest.mark.parametrize("model", range(5))
def test_moving_slope_is_the_steepest_within_the_identified_span(model):
    _, _, _, r1, r2, r3 = IDENT[model]
    top = min(model + 1 + moving_margins.MOVE_SPAN, 12.0)
    # r3 < 0: the slope r1 + 2 r2 u + 3 r3 u^2 is a downward parabola, steepest at an end
    ends = {u: r1 + 2 * r2 * u + 3 * r3 * u * u for u in (-top, top)}
    u_end = min(ends, key=ends.get)
    u, k = moving_margins.moving_slope(model, COEFFS)
    assert u == pytest.approx(u_end) and k == pytest.approx(ends[u_end])
    hold = margins.operating_point(model, 30.0, coeffs=COEFFS)
    assert abs(k) > 3 * abs(hold[1]), "the link moves on a much steeper slope than it rests on"


def test_nyquist_gain_margin_agrees_with_python_control():
    model, k = 3, -0.3
    gains = np.array([-1.56, -19.8, -0.0347, 127.0])
    L = loop_at(model, k, gains)
    L_nyq = complex(L(-1.0))
    assert abs(L_nyq.imag) < 1e-9 and L_nyq.real < 0
    gm = moving_margins.nyquist_margin_db(model, k, gains[None], COEFFS)[0]
    assert gm == pytest.approx(-20 * np.log10(-L_nyq.real), abs=1e-9)
    # at that gain factor the closed loop has a pole on z = -1
    g = 10 ** (gm / 20)
    poles = ct.poles(ct.feedback(g * L, 1))
    assert np.min(np.abs(poles + 1.0)) < 1e-6
    # and the frequency-grid margins of margins.py do not see it (why the check exists)
    m = margins.margins(model, 60.0, gains[None], coeffs=COEFFS, op=(-10.0, k))
    assert 0 < gm < 6 and m["stable"][0] and margins.margin_db(m)[0] > gm + 6


def test_penalty_counts_the_moving_slope_only_when_asked():
    gains = np.array([[-2.5, -28.0, -0.02, 100.0]])  # fine at rest, fast where the link moves
    both = robust.margin_penalty(0, 30.0, gains, COEFFS)
    hold = robust.margin_penalty(0, 30.0, gains, COEFFS, kinds=("holding",))
    d = moving_margins.describe(0, 30.0, gains[0], COEFFS)
    assert d["holding"]["dm_s"] >= robust.DM_GOAL and hold[0] == 0.0
    assert d["moving"]["dm_s"] < robust.DM_GOAL and both[0] > 0.0
    # the margins at the moving slope are those of the python-control loop built there
    up, lo, dm = mr.margins(mr.loop(IDENT[0, :3], moving_margins.moving_slope(0, COEFFS)[1], gains[0]))
    assert d["moving"]["dm_s"] == pytest.approx(dm, rel=2e-2)
    assert 10 ** (d["moving"]["gm_dB"] / 20) == pytest.approx(10 ** (mr.gain_margin_db(up, lo) / 20), rel=5e-3)


def test_identified_members_add_two_sample_delays():
    names = [n for n, _ in robust.members(0, identified=True)]
    assert [n for n in names if n.startswith("delay2/")] == ["delay2/pub/own/ref2", "delay2/pub/own/ref1",
                                                              "delay2/pub/nbr/ref1"]
    assert not any("/corr/" in n for n in names)
    assert "delay2" not in " ".join(n for n, _ in robust.members(0))  # Table 1's set unchanged


def test_identified_set_has_the_whole_neighbour_and_no_force_pulses():
    """An identified set is tuned on the whole neighbouring model and without the pulse loops
    (robust.py says why); Table 1's set keeps the half-way neighbour and the pulses."""
    ident = dict(robust.members(2, identified=True))
    nbr = [kw for n, kw in ident.items() if "/nbr/" in n]
    assert nbr and all(kw["plant_model"] == robust.neighbour(2) and "plant_w" not in kw for kw in nbr)
    assert not any("/dist/" in n for n in ident)
    pub = dict(robust.members(2))
    assert any("/dist/" in n for n in pub)
    assert all(kw.get("plant_w") == robust.NEIGHBOUR_W or kw.get("plant_w") == 1.0 - robust.NEIGHBOUR_W
               for n, kw in pub.items() if "/nbr/" in n)
    assert any("/dist/" in n for n, _ in robust.members(2, full=True, identified=True))  # verified on them


def test_tuning_with_models_reports_margins_of_those_models(tmp_path):
    from orchestration.studies.tuning import main as tune_main, table

    models = tmp_path / "models.txt"
    models.write_text("".join(f"{d + 1} " + " ".join(repr(float(x)) for x in IDENT[d]) + "\n" for d in range(5)))
    out, tab = tmp_path / "out", tmp_path / "t.txt"
    assert tune_main(["--out", str(out), "--table", str(tab), "--models", str(models), "--maxiter", "1",
                      "--popsize", "5", "--workers", "1", "--no-figures"]) == 0
    md = (out / "margins.md").read_text()
    assert "GM hold [dB]" in md and "GM move [dB]" in md and "GM pub" not in md
    rep = json.loads((out / "tuning.json").read_text())
    assert rep["settings"]["margin_slopes"] == "both"
    assert "delay2/pub/own/ref2" in rep["settings"]["robust"]["members"]
    g = table.read(tab)
    for p in rep["runs"]["robust"]["points"][::11]:
        gains = g[p["dV"] - 1, [10, 20, 30, 40, 50, 60, 70, 80, 90].index(int(p["A_r"]))]
        ours = p["robust"]["margins"]["moving"]
        op = moving_margins.moving_slope(p["dV"] - 1, COEFFS)
        L = mr.loop(IDENT[p["dV"] - 1, :3], op[1], gains)  # python-control, from the identified model
        assert ours["slope_deg_per_V"] == pytest.approx(op[1])
        assert mr.stable(L) == ours["stable"]
        if ours["stable"]:
            up, lo, dm = mr.margins(L)
            assert ours["dm_s"] == pytest.approx(dm, rel=2e-2) if np.isfinite(dm) else ours["dm_s"] == np.inf
            assert 10 ** (ours["gm_dB"] / 20) == pytest.approx(10 ** (mr.gain_margin_db(up, lo) / 20), rel=5e-3)
