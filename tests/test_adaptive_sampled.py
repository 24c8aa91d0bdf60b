"""AdaptiveController's sampled-data laws and graceful limits in the thesis loop
(Signals -> controller -> FlexibleJoint in a plain fmpy loop, three master
orders): the discrete gains against scipy's pole placement on the zero-order-hold
quadruple integrator, representative cells of the envelope (the full sweep is
`make reproduce`), the torque limit, the held estimate and the envelope warning."""
import math

import numpy as np
import pytest
from scipy.signal import cont2discrete, place_poles

from orchestration.studies.reproduce.thesis_loop_fmpy import run_loop

H = 0.012
M, MGL = 5.0575, 7.0 * 9.81 * 0.85
POLY = dict(estimator="polynomial", n_coef=3, law="least_squares", ls_P0=1e6,
            **{f"pole{i}": 40.0 for i in range(1, 5)})
SAMPLED = dict(POLY, sampling="one_step_ahead", estimator_input="interpolated")
SCALAR = dict(estimator="scalar", law="normalized")  # the thesis's estimator (not the FMU default)


def late_error(r, t_min=1.0):
    return np.max(np.abs((r["q"] - r["yd"])[r.t >= t_min]))


def coef_errors(r):
    return r["c0_hat"][-1] / 30.0 - 1.0, r["c2_hat"][-1] / 2200.0 - 1.0


def test_discrete_gains_give_the_sampled_loop_the_chosen_poles():
    """Known constant stiffness, no adaptation, yd = 0 and an initial error: the
    sampled error follows E(k+1) = (Ad - Bd Kd) E(k) of the quadruple integrator,
    Kd placed by scipy at exp(-pole h); the held continuous gains give another sequence."""
    poles, q0, K = (8.0, 10.0, 12.0, 15.0), 0.05, 30.0
    A, B = np.diag(np.ones(3), 1), np.array([[0.0], [0.0], [0.0], [1.0]])
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(4), np.zeros((4, 1))), H, method="zoh")
    Kd = place_poles(Ad, Bd, np.exp(-np.array(poles) * H)).gain_matrix
    Kc = np.poly(-np.array(poles))[1:][::-1][None, :]  # continuous a4..a1 on e..e'''

    def sequence(gains, n):
        E, out = np.array([q0, 0.0, -MGL * math.sin(q0) / M, 0.0]), [q0]
        for _ in range(n):
            E = (Ad - Bd @ gains) @ E
            out.append(E[0])
        return np.array(out)

    errs = {}
    for sampling in ("discrete", "continuous"):
        r = run_loop(0.0, 4.0, dict(SCALAR, gamma=0.0, K_hat0=K, sampling=sampling,
                                    **{f"pole{i + 1}": p for i, p in enumerate(poles)}),
                     step=H, stop=1.2, plant=dict(K_c2=0.0, K_c0=K, q0=q0))
        assert r.status == "ok"
        e = r["q"] - r["yd"]
        errs[sampling] = (np.max(np.abs(e - sequence(Kd, len(e) - 1))) / q0,
                          np.max(np.abs(e - sequence(Kc, len(e) - 1))) / q0)
    assert errs["discrete"][0] < 0.003, errs        # follows the discrete design
    assert errs["discrete"][1] > 3 * errs["discrete"][0], errs  # ... and not the held continuous law
    assert errs["continuous"][1] < 0.003, errs      # the thesis law held: the other sequence


@pytest.mark.parametrize("sampling", ["discrete", "one_step_ahead"])
def test_the_law_residual_keeps_the_estimate_consistent_for_other_laws(sampling):
    """A constant true K = 60 learnt from K_hat(0) = 30 while the torque is not the
    continuous law's (the augmented error subtracts the filtered residual)."""
    r = run_loop(1.2, 4.0, dict(SCALAR, K_hat0=30.0, sampling=sampling, estimator_input="interpolated"),
                 ramp=2.0, plant=dict(K_c0=60.0, K_c2=0.0))
    late = r.t > 3.0
    assert r.status == "ok"
    assert np.max(np.abs(r["K_hat"][late] - 60.0)) < 0.6, r["K_hat"][late]


@pytest.mark.parametrize("period, amplitude", [(3.0, 1.2), (3.0, 0.8), (4.0, 1.2), (6.0, 0.3)])
def test_representative_cells_track_and_fit_within_5_percent_in_every_master_order(period, amplitude):
    """one_step_ahead: the torque never depends on the inputs of the same instant,
    so the same-instant and the Jacobi loops are the same loop."""
    runs = {o: run_loop(amplitude, period, SAMPLED, ramp=1.0, order=o) for o in ("same_instant", "jacobi")}
    a, b = runs["same_instant"], runs["jacobi"]
    assert a.status == b.status == "ok"
    np.testing.assert_allclose(a["q"], b["q"], rtol=0, atol=1e-12)
    assert late_error(a) < 0.01, late_error(a)
    c0, c2 = coef_errors(a)
    assert abs(c0) < 0.05 and abs(c2) < 0.05, (c0, c2)


def test_the_held_continuous_law_leaves_the_envelope_in_jacobi_order_and_says_so():
    r = run_loop(0.5, 6.0, dict(POLY, sampling="continuous", estimator_input="held"), ramp=1.0,
                 order="jacobi")
    assert r.status == "ok"                 # bounded: no Discard, no 1e12 N.m
    assert np.max(np.abs(r["tau"])) <= 500.0 + 1e-9
    assert late_error(r) > 0.01             # it does not track: the one-step latency
    assert r["envelope_warning"].any()
    assert any("left its envelope" in text for _, _, text in r.messages)


def test_a_known_latency_is_predicted_across_with_delay_steps():
    ctrl = dict(SAMPLED, delay_steps=1)
    r = run_loop(0.5, 6.0, ctrl, ramp=1.0, order="latency")
    assert r.status == "ok" and late_error(r) < 0.01, late_error(r)
    plain = run_loop(0.5, 6.0, SAMPLED, ramp=1.0, order="latency")
    assert late_error(plain) > 0.01         # without it the same loop does not track


@pytest.mark.parametrize("sampling", ["continuous", "one_step_ahead"])
def test_period_2_s_stays_bounded_with_a_warning_and_no_discard(sampling):
    r = run_loop(1.2, 2.0, dict(POLY, sampling=sampling, estimator_input="interpolated"), ramp=1.0)
    assert r.status == "ok", r.status       # every plant step succeeded
    assert np.all(np.isfinite(r["q"])) and np.max(np.abs(r["tau"])) <= 500.0 + 1e-9
    assert r["tau_saturated"].any() and r["envelope_warning"].any()
    texts = [text for name, status, text in r.messages if name == "AdaptiveController"]
    assert any("left its envelope" in t and "torque saturated" in t for t in texts), texts[:3]
    assert not any(name == "FlexibleJoint" for name, _, _ in r.messages)
    # beyond e_max the fallback's motor damping takes over: the link is not spun at the limit
    assert r["fallback_active"].any()
    assert any("replaced by motor damping" in t for t in texts)
    assert np.max(np.abs(r["q"])) < 2 * math.pi, np.max(np.abs(r["q"]))


def test_torque_limit_and_the_estimate_held_while_saturated():
    r = run_loop(1.2, 4.0, dict(POLY, sampling="discrete", estimator_input="held", tau_max=20.0), ramp=2.0,
                 extra_record=("tau_demand",))
    assert r.status == "ok"
    assert np.max(np.abs(r["tau"])) <= 20.0 + 1e-12
    sat = r["tau_saturated"]
    assert sat.any() and np.max(np.abs(r["tau_demand"])) > 20.0
    np.testing.assert_array_equal(sat, np.abs(r["tau_demand"]) > 20.0)
    frozen = np.flatnonzero(r["adaptation_frozen"][:-1])
    assert frozen.size > 0
    for c in ("c0_hat", "c1_hat", "c2_hat"):  # held over the steps that start frozen
        np.testing.assert_array_equal(r[c][frozen + 1], r[c][frozen])


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("params, words", [
    (dict(sampling="discrete", delay_steps=1), ["'delay_steps' = 1", "one_step_ahead"]),
    (dict(K_max=0.5), ["'K_max' = 0.5", "K_min"]),
    (dict(tau_max=0.0), ["tau_max"]),
], ids=["delay-needs-prediction", "K_max-below-K_min", "tau_max-zero"])
def test_inconsistent_limits_are_refused_with_the_parameter_named(open_fmu, version, params, words):
    from support.fmu_harness import ERROR, OK, fmu_path

    f = open_fmu(fmu_path("AdaptiveController", version))
    for k, v in params.items():
        assert f.set(k, v) == OK
    assert f.enter_init() == OK
    assert f.exit_init() == ERROR
    assert any(all(w in m for w in words) for m in f.messages()), f.messages()


@pytest.mark.parametrize("period, amplitude", [(6.0, 0.8), (4.0, 1.2)])
def test_scalar_mode_with_a_faster_estimator_filter_fits_within_3_percent_where_the_thesis_law_does_not(
        period, amplitude):
    """Scalar mode, discrete law at poles 30 and the estimator's filter at 80/s (the law
    residual decouples them): its fitted c0 and c2 are within 3 % of the plant's (measured
    0.6 and 0.8 %, 1.8 and 0.5 %). The thesis law (continuous, poles 40) in the same cells
    misses c0 by more than 5 % (+7.7 % measured) or does not track at all. In the cells
    (4 s, 0.8 rad) and (6 s, 1.2 rad) the faster filter is off by 5.0 and 4.6 % on c0, too
    close to the thesis law's +8.0 % there to tell the designs apart."""
    from orchestration.studies.stiffness_fit import fit_stiffness

    def fit_errors(ctrl):
        r = run_loop(amplitude, period, ctrl, ramp=1.0)
        assert r.status == "ok"
        f = fit_stiffness(r["phi"], r["K_hat"], t=r.t, t_min=1.0, terms=(0, 2))
        return late_error(r), f.coeffs[0] / 30.0 - 1.0, f.coeffs[2] / 2200.0 - 1.0

    base = dict(estimator="scalar", law="normalized", estimator_input="interpolated")
    late, c0, c2 = fit_errors(dict(base, sampling="discrete", filter_pole=80.0,
                                   **{f"pole{i}": 30.0 for i in range(1, 5)}))
    assert late < 0.01 and abs(c0) < 0.03 and abs(c2) < 0.03, (late, c0, c2)
    late, c0, c2 = fit_errors(dict(base, sampling="continuous", **{f"pole{i}": 40.0 for i in range(1, 5)}))
    assert late > 0.01 or abs(c0) > 0.05, (late, c0, c2)
