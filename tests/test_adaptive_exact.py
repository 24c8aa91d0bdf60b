"""AdaptiveController estimator_integrator = exact_linear against an independent
integration of the estimator's equations (README.md "Law" and deviation 1) with
scipy: the FMU is fed fixed measurements for a few steps (no plant), the law,
the regressor and the filters F[W], F[theta.W] are computed here from the
thesis's equations and the estimator ODE solved by solve_ivp (Radau, tight);
the coefficients must agree to the splitting's accuracy, which must shrink as
the second order it is."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from support.fmu_harness import OK, fmu_path

H = 0.012
M, B, m, g, L = 5.0575, 0.5, 7.0, 9.81, 0.85
MEAS = ["q", "qd", "theta", "thetad", "tau_e"]
YD = ["yd", "yd_d1", "yd_d2", "yd_d3", "yd_d4"]


def samples(t0=1.5, count=5):
    """Measurements and trajectory of the thesis loop (continuous law) at consecutive steps."""
    from orchestration.studies.reproduce.thesis_loop_fmpy import run_loop
    names = MEAS[1:] + YD[1:]
    r = run_loop(1.2, 4.0, dict(estimator="scalar", law="normalized", sampling="continuous",
                                estimator_input="held"), extra_record=tuple(names))
    k0 = int(round(t0 / H))
    cols = [r["q"]] + [r[n] for n in MEAS[1:]] + [r["yd"]] + [r[n] for n in YD[1:]]
    return [[float(c[k]) for c in cols] for k in range(k0, k0 + count)]


SAMPLES = samples()
CASES = {"scalar-normalized": dict(estimator="scalar", law="normalized", gamma=15000.0),
         "polynomial-least-squares": dict(estimator="polynomial", law="least_squares", n_coef=3,
                                          ls_P0=1e6)}


def reference(case, poles=40.0, K_hat0=30.0, phi_scale=0.35):
    """The estimator as the README writes it, with the thesis's continuous law held."""
    poly = case["estimator"] == "polynomial"
    n = case.get("n_coef", 3) if poly else 1
    a = np.poly(-np.full(4, poles))[1:]                       # a1..a4
    ag = m * g * L / M
    z = dict(xi=np.zeros((n, 4)), eta=np.zeros(4), zeta=np.zeros(4),
             th=np.r_[K_hat0, np.zeros(n - 1)], P=case.get("ls_P0", 0.0) * np.eye(n))
    out = []

    def filt(s, u):
        return np.array([s[1], s[2], s[3], a[3] * (u - s[0]) - a[2] * s[1] - a[1] * s[2] - a[0] * s[3]])

    for q, qd, th_m, thd, tau_e, *yd in SAMPLES:
        phi, phid = q - th_m, qd - thd
        r_ = phi / phi_scale
        k = np.array([r_ ** i for i in range(n)])
        dk = np.array([i * r_ ** (i - 1) / phi_scale if i else 0.0 for i in range(n)])
        qdd = -ag * math.sin(q) - tau_e / M
        f0 = ag * math.sin(q) * qd ** 2 - ag * math.cos(q) * qdd
        w3 = -k * phid / M
        w1 = -(dk * phid ** 2 + k * (qdd - tau_e / B)) / M
        th = z["th"]
        E = [q - yd[0], qd - yd[1], qdd - yd[2], -ag * math.cos(q) * qd + th @ w3 - yd[3]]
        K_hat = max(th @ k, 1.0)
        v = yd[4] - a[3] * E[0] - a[2] * E[1] - a[1] * E[2] - a[0] * E[3]
        u = (v - (f0 + th @ w1)) * M * B / K_hat
        W = -(w1 + k * u / (M * B) + a[0] * w3)
        r = f0 + th @ w1 + (th @ k) * u / (M * B) - yd[4] + a[0] * E[3] + a[1] * E[2] + a[2] * E[1] + a[3] * E[0]

        def rhs(t, y):
            xi, eta, zeta = y[:4 * n].reshape(n, 4), y[4 * n:4 * n + 4], y[4 * n + 4:4 * n + 8]
            th, P = y[4 * n + 8:5 * n + 8], y[5 * n + 8:].reshape(n, n)
            reg = xi[:, 0]
            err = a[3] * E[0] - eta[0] - zeta[0] + th @ reg
            m2 = 1.0 + reg @ reg
            if poly:
                Pr = P @ reg
                dth, dP = -Pr * err / m2, -np.outer(Pr, Pr) / m2
            else:
                dth, dP = -case["gamma"] * err * reg / m2, np.zeros((n, n))
            return np.concatenate([np.concatenate([filt(xi[i], W[i]) for i in range(n)]),
                                   filt(eta, th @ W), filt(zeta, r), dth, dP.ravel()])

        y0 = np.concatenate([z["xi"].ravel(), z["eta"], z["zeta"], z["th"], z["P"].ravel()])
        sol = solve_ivp(rhs, (0.0, H), y0, method="Radau", rtol=1e-12, atol=1e-12)
        y = sol.y[:, -1]
        z = dict(xi=y[:4 * n].reshape(n, 4), eta=y[4 * n:4 * n + 4], zeta=y[4 * n + 4:4 * n + 8],
                 th=y[4 * n + 8:5 * n + 8], P=y[5 * n + 8:].reshape(n, n))
        out.append(z["th"] / phi_scale ** np.arange(n))            # c_i in SI
    return np.array(out)


def run_fmu(open_fmu, case, **params):
    f = open_fmu(fmu_path("AdaptiveController", 2))
    f.initialize(**dict(case, sampling="continuous", estimator_input="held", K_hat0=30.0, **params))
    n = case.get("n_coef", 3) if case["estimator"] == "polynomial" else 1
    out = []
    for k, s in enumerate(SAMPLES):
        for name, val in zip(MEAS + YD, s):
            assert f.set(name, val) == OK
        assert f.do_step(k * H, H) == OK, f.messages()
        out.append([f.value(f"c{i}_hat") for i in range(n)])
    return np.array(out)


@pytest.mark.parametrize("name", list(CASES))
def test_exact_linear_integrator_agrees_with_scipy_and_converges_at_second_order(open_fmu, name):
    case = CASES[name]
    ref = reference(case)
    scale = np.maximum(np.max(np.abs(ref), axis=0), 1.0)
    assert np.max(np.abs(ref[:, 0] - 30.0)) > 0.5       # the estimate moved: the check can fail
    rk45 = run_fmu(open_fmu, case)
    assert np.max(np.abs(rk45 - ref) / scale) < 1e-6    # the reference is the model's estimator
    errs = []
    for N in (4, 8, 16):
        x = run_fmu(open_fmu, case, estimator_integrator="exact_linear", estimator_substeps=N)
        errs.append(np.max(np.abs(x - ref) / scale))
    # a cold start (filters at rest, the state mid-run): the hardest transient; measured
    # 7.0 % (scalar) at 4 substeps, 2.1 % at 8, 0.58 % at 16
    assert errs[0] < 0.1, errs
    assert errs[2] < errs[0] / 8, errs                  # second order: /4 per halving (two here)


def test_exact_linear_refuses_the_raw_tracking_error(open_fmu):
    f = open_fmu(fmu_path("AdaptiveController", 3))
    assert f.set("estimator_integrator", "exact_linear") == OK
    assert f.set("error_signal", "tracking") == OK
    assert f.enter_init() == OK
    assert f.exit_init() != OK
    assert any("estimator_integrator" in msg and "augmented" in msg for msg in f.messages())
