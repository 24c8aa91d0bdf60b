"""Thesis section of the reproduction report (G. Park 2014): the
adaptive stiffness-estimating loop through the co-simulation master, the scalar
method (12 ms and 3 ms) beside the polynomial least-squares mode (12 ms), the
(phi, K_hat) fits against the true 2200 phi^2 + 30 and the thesis's
1810 phi^2 + 28.13, and whether both coefficients come within 5 %."""

from pathlib import Path

import numpy as np

import orchestration as co
from orchestration.studies.stiffness_fit import THESIS_FITTED, THESIS_TRUE, fit_stiffness

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
RUNS = [("scalar, 12 ms (thesis method)", "thesis_scalar_12ms"),
        ("polynomial LS, 12 ms", "thesis_polynomial_12ms"),
        ("scalar, 3 ms (finer-step option)", "thesis_scalar_3ms"),
        ("polynomial LS, 12 ms, one-step-ahead, Jacobi", "thesis_polynomial_12ms_one_step_ahead")]
T_FIT = 1.0     # s: the estimator's start-up transient is left out of the fit
TERMS = (0, 2)  # c0 + c2 phi^2, the thesis's form
GOAL = 0.05     # both coefficients within 5 % of the true ones


def errors(c0, c2):
    return (c0 - THESIS_TRUE[0]) / THESIS_TRUE[0], (c2 - THESIS_TRUE[2]) / THESIS_TRUE[2]


def estimates(res, polynomial):
    """(label, c0, c2, c1 or None) of one run: the fit of its (phi, K_hat) pairs,
    and in polynomial mode also the estimator's own final coefficients."""
    fit = fit_stiffness(res["plant.phi"], res["controller.K_hat"], t=res.time, t_min=T_FIT, terms=TERMS)
    rows = [("fit of (phi, K_hat)", fit.coeffs[0], fit.coeffs[2], None)]
    if polynomial:
        rows.append(("final c_hat", res["controller.c0_hat"][-1], res["controller.c2_hat"][-1],
                     res["controller.c1_hat"][-1]))
    return fit, rows


def figures(out, runs):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 4))
    for label, (res, _, _) in runs.items():
        ax.semilogy(res.time, np.abs(res["controller.e"]) + 1e-12, lw=0.8, label=label)
    ax.set(xlabel="t [s]", ylabel="|q - yd| [rad]", title="Tracking error")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "thesis_tracking_error.png", dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(len(runs), 1, figsize=(10, 3 * len(runs)), sharex=True)
    for a, (label, (res, _, _)) in zip(axes, runs.items()):
        a.plot(res.time, res["plant.K"], "k--", lw=0.8, label="true K(phi(t))")
        a.plot(res.time, res["controller.K_hat"], lw=0.8, label="K_hat(t)")
        a.set(ylabel="N.m/rad", title=label)
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out / "thesis_K_hat.png", dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 6))
    lo = min(res["plant.phi"].min() for res, _, _ in runs.values())
    hi = max(res["plant.phi"].max() for res, _, _ in runs.values())
    p = np.linspace(lo, hi, 200)
    for label, (res, fit, _) in runs.items():
        keep = res.time >= T_FIT
        line, = ax.plot(p, fit(p), lw=1.2, label=f"fit, {label}")
        ax.plot(res["plant.phi"][keep], res["controller.K_hat"][keep], ".", ms=2, alpha=0.4, color=line.get_color())
    ax.plot(p, np.polynomial.polynomial.polyval(p, THESIS_TRUE), "k--", lw=1.5, label="true 2200 phi^2 + 30")
    ax.plot(p, np.polynomial.polynomial.polyval(p, THESIS_FITTED), "k:", lw=1.5, label="thesis 1810 phi^2 + 28.13")
    ax.set(xlabel="phi [rad]", ylabel="K [N.m/rad]", title=f"(phi, K_hat) for t >= {T_FIT:g} s and the fits")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "thesis_fit.png", dpi=100)
    plt.close(fig)


def run(out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs, table, verdicts = {}, [], []
    th0, th2 = errors(THESIS_FITTED[0], THESIS_FITTED[2])
    for label, name in RUNS:
        cfg = co.load_config(CONFIGS / f"{name}.toml")
        res = co.run(cfg, out=False)
        polynomial = name.startswith("thesis_polynomial")
        fit, rows = estimates(res, polynomial)
        runs[label] = (res, fit, rows)
        late = res.time >= T_FIT
        e = res["controller.e"]
        for what, c0, c2, c1 in rows:
            r0, r2 = errors(c0, c2)
            ok = abs(r0) <= GOAL and abs(r2) <= GOAL
            verdicts.append((ok, f"{label}, {what}"))
            table.append(f"| {label} | {cfg.simulation.step * 1e3:g} ms | {what} | {c0:.2f} | "
                         f"{'' if c1 is None else f'{c1:.2f}'} | {c2:.0f} | {100 * r0:+.1f} % | {100 * r2:+.1f} % | "
                         f"{np.max(np.abs(e)):.2e} | {np.max(np.abs(e[late])):.2e} | {np.sqrt(np.mean(e ** 2)):.2e} | "
                         f"{'met' if ok else 'not met'} |")
    figures(out, runs)
    res0 = next(iter(runs.values()))[0]
    met = [what for ok, what in verdicts if ok]
    lines = ["## Thesis (Park 2014): adaptive stiffness estimation in the flexible-joint loop\n",
             "Closed loop Signals -> AdaptiveController -> tau -> FlexibleJoint, full state fed back, in the "
             "co-simulation master; configs orchestration/configs/thesis_*.toml (base thesis_loop.toml): "
             f"{res0.time[-1]:g} s, ramped sine 1.2 rad / 4 s / 2 s ramp, x(0) = [0, 0, 0.1, 0, 0], "
             "true K = 2200 phi^2 + 30, K_hat(0) = 30, gamma = 15000, augmented-error update "
             "(the law as printed does not converge: AdaptiveController README). "
             f"phi covered {res0['plant.phi'].min():.3f}..{res0['plant.phi'].max():.3f} rad "
             "(thesis: -0.39..0.35). "
             f"Fit: least squares of (phi, K_hat) for t >= {T_FIT:g} s to c0 + c2 phi^2 "
             "(orchestration/studies/stiffness_fit.py); the polynomial mode also gives its own final coefficients.\n",
             "Sampling: at each 12 ms (or 3 ms) point the controller gets the plant's state of that instant, "
             "its torque is held over the step and its estimator is integrated over the step inside the FMU "
             "(the master's Gauss-Seidel: every FMU steps from t_k on inputs consistent at t_k). The "
             "one-step-ahead configuration instead computes in the step from t_k the torque for the next "
             "interval, on the state its model predicts there, and runs in Jacobi order.\n",
             "| configuration | step | estimate | c0 [N.m/rad] | c1 | c2 [N.m/rad^3] | c0 error | c2 error | "
             f"max abs e [rad] | max abs e, t >= {T_FIT:g} s | RMS e [rad] | 5 % goal |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|",
             *table,
             f"| thesis (continuous time, scalar) | | reported | {THESIS_FITTED[0]:.2f} | | {THESIS_FITTED[2]:.0f} | "
             f"{100 * th0:+.1f} % | {100 * th2:+.1f} % | about 1e-5 | | | not met |",
             "",
             ("**Goal (both coefficients within 5 % of 30 and 2200) met by: " + "; ".join(met) + ".**") if met
             else "**Goal (both coefficients within 5 % of 30 and 2200) not met by any configuration.**",
             "",
             "![tracking error](thesis_tracking_error.png)", "", "![K_hat(t)](thesis_K_hat.png)", "",
             "![fits](thesis_fit.png)", ""]
    return "\n".join(lines)
