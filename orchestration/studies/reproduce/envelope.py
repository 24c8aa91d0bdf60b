"""Envelope section of the reproduction report: the thesis loop swept over
trajectory period x amplitude, for the scalar and the polynomial estimator, at
12 ms and 3 ms, for each way of sampling the law (AdaptiveController
`sampling`), in three master orders (thesis_loop_fmpy.ORDERS). Writes a heat
map of the fit error and of the tracking error per order, divergent cells
marked, and a Markdown table per configuration with the goals' verdicts.

`python -m orchestration.studies.reproduce.envelope --out DIR` runs this section alone."""

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orchestration.studies.reproduce.thesis_loop_fmpy import ORDERS, run_loop
from orchestration.studies.stiffness_fit import THESIS_TRUE, fit_stiffness

PERIODS = (2.0, 3.0, 4.0, 6.0)        # s; 2 s is beyond the envelope (bounded, warned)
AMPLITUDES = (0.3, 0.5, 0.8, 1.2)     # rad
RAMP = 1.0                            # s: the Signals default a new user gets (the harder start)
STOP = 5.0                            # s, the thesis's run length
T_LATE = 1.0                          # s: tracking and fit judged after the start-up
E_TRACK = 0.01                        # rad: "tracks" when |e| stays below this after T_LATE
HELD = dict(estimator_input="held")   # stated: the FMU's default is interpolated
POLY = dict(estimator="polynomial", n_coef=3, law="least_squares", ls_P0=1e6, **HELD)
SCALAR = dict(estimator="scalar", law="normalized", **HELD)


def poles(p):
    return {f"pole{i}": float(p) for i in range(1, 5)}


@dataclass(frozen=True)
class Config:
    label: str
    estimator: str    # "polynomial" | "scalar"
    step: float
    ctrl: dict
    orders: tuple = ORDERS


INTERP = dict(estimator_input="interpolated")
CONFIGS = [
    Config("polynomial, continuous law (thesis), 12 ms", "polynomial", 0.012,
           dict(POLY, sampling="continuous", **poles(40))),
    Config("polynomial, discrete, 12 ms", "polynomial", 0.012,
           dict(POLY, sampling="discrete", **poles(40))),
    Config("polynomial, discrete, interpolated estimator, 12 ms", "polynomial", 0.012,
           dict(POLY, sampling="discrete", **INTERP, **poles(40))),
    Config("polynomial, one-step-ahead, 12 ms", "polynomial", 0.012,
           dict(POLY, sampling="one_step_ahead", **poles(40))),
    Config("polynomial, one-step-ahead, interpolated estimator, 12 ms", "polynomial", 0.012,
           dict(POLY, sampling="one_step_ahead", **INTERP, **poles(40))),
    Config("polynomial, one-step-ahead, interpolated, exact_linear 2 substeps, predict 2 (the Due option), 12 ms",
           "polynomial", 0.012, dict(POLY, sampling="one_step_ahead", **INTERP, **poles(40),
                                     estimator_integrator="exact_linear", estimator_substeps=2,
                                     predict_substeps=2)),
    Config("polynomial, one-step-ahead, interpolated, delay_steps 1, 12 ms", "polynomial", 0.012,
           dict(POLY, sampling="one_step_ahead", delay_steps=1, **INTERP, **poles(40)), ("latency",)),
    Config("polynomial, continuous law, 3 ms", "polynomial", 0.003,
           dict(POLY, sampling="continuous", **poles(80))),
    Config("polynomial, one-step-ahead, interpolated estimator, 3 ms", "polynomial", 0.003,
           dict(POLY, sampling="one_step_ahead", sample_time=0.003, **INTERP, **poles(80))),
    Config("scalar, continuous law (thesis), 12 ms", "scalar", 0.012,
           dict(SCALAR, sampling="continuous", **poles(40))),
    Config("scalar, continuous law, interpolated estimator, 12 ms", "scalar", 0.012,
           dict(SCALAR, sampling="continuous", **INTERP, **poles(40))),
    Config("scalar, discrete, interpolated estimator, 12 ms", "scalar", 0.012,
           dict(SCALAR, sampling="discrete", **INTERP, **poles(40))),
    Config("scalar, discrete, interpolated, poles 30, filter_pole 80, 12 ms", "scalar", 0.012,
           dict(SCALAR, sampling="discrete", filter_pole=80.0, **INTERP, **poles(30))),
    Config("scalar, one-step-ahead, interpolated estimator, 12 ms", "scalar", 0.012,
           dict(SCALAR, sampling="one_step_ahead", **INTERP, **poles(40))),
    Config("scalar, continuous law, 3 ms", "scalar", 0.003,
           dict(SCALAR, sampling="continuous", **poles(120))),
    Config("scalar, one-step-ahead, interpolated estimator, 3 ms", "scalar", 0.003,
           dict(SCALAR, sampling="one_step_ahead", sample_time=0.003, **INTERP, **poles(120))),
]


@dataclass
class Cell:
    period: float
    amplitude: float
    verdict: str          # "tracks" | "bounded" (with warning) | "diverged" (a step failed)
    e_late: float         # max |e| for t >= T_LATE, rad (inf when diverged)
    c0_err: float         # relative errors of the estimate (polynomial: final c_hat;
    c2_err: float         #   scalar: fit of (phi, K_hat) for t >= T_LATE to c0 + c2 phi^2)
    tau_max: float
    phi_range: tuple
    warning: str          # first flag the controller raised, with its time, or ""

    @property
    def fit_err(self):
        return max(abs(self.c0_err), abs(self.c2_err))


def evaluate(cfg, period, amplitude, order, stop=STOP, ramp=RAMP):
    r = run_loop(amplitude, period, dict(cfg.ctrl, K_hat0=30.0, gamma=15000.0), step=cfg.step,
                 stop=stop, ramp=ramp, order=order)
    late = r.t >= T_LATE
    e = (r["q"] - r["yd"])[late] if late.any() else np.array([np.inf])  # the true error, not the stale output
    finite = r.status == "ok" and np.all(np.isfinite(e))
    e_late = float(np.max(np.abs(e))) if finite else math.inf
    if cfg.estimator == "polynomial":
        c0, c2 = r["c0_hat"][-1], r["c2_hat"][-1]
    else:
        try:
            f = fit_stiffness(r["phi"], r["K_hat"], t=r.t, t_min=T_LATE, terms=(0, 2))
            c0, c2 = f.coeffs[0], f.coeffs[2]
        except (ValueError, np.linalg.LinAlgError):
            c0 = c2 = math.nan
    c0_err = (c0 - THESIS_TRUE[0]) / THESIS_TRUE[0] if finite else math.inf
    c2_err = (c2 - THESIS_TRUE[2]) / THESIS_TRUE[2] if finite else math.inf
    verdict = "diverged" if not finite else ("tracks" if e_late < E_TRACK else "bounded")
    warning = f"{r.warnings[0][1]} at {r.warnings[0][0]:.2f} s" if r.warnings else ""
    return Cell(period, amplitude, verdict, e_late, c0_err, c2_err,
                float(np.max(np.abs(r["tau"]))) if finite else math.inf,
                (float(np.min(r["phi"])), float(np.max(r["phi"]))), warning)


def sweep(configs=CONFIGS, orders=ORDERS, periods=PERIODS, amplitudes=AMPLITUDES, **kw):
    """{(config label, order): [[Cell per amplitude] per period]}"""
    return {(cfg.label, order): [[evaluate(cfg, p, a, order, **kw) for a in amplitudes] for p in periods]
            for cfg in configs for order in orders if order in cfg.orders}


def cell_text(c):
    if c.verdict == "diverged":
        return "**diverges**"
    fit = f"{100 * c.c0_err:+.1f} / {100 * c.c2_err:+.1f} %"
    if c.verdict == "tracks":
        return f"tracks {c.e_late:.0e}, {fit}"
    return f"bounded, e {c.e_late:.2g} rad, warned ({c.warning or 'no flag'})"


def table(grid, amplitudes=AMPLITUDES):
    head = "| period | " + " | ".join(f"{a:g} rad" for a in amplitudes) + " |"
    rows = [head, "|---" * (len(amplitudes) + 1) + "|"]
    for row in grid:
        rows.append(f"| {row[0].period:g} s | " + " | ".join(cell_text(c) for c in row) + " |")
    return "\n".join(rows)


def goals(results, configs=CONFIGS):
    """Verdicts on the issue's goals at 12 ms, [(met, text)]: inside the envelope
    (period >= 3 s) every cell tracks and fits (polynomial 5 %, scalar 10 %); at 2 s
    every cell bounded (no failed step)."""
    out = []
    by = {c.label: c for c in configs}
    for (label, order), grid in results.items():
        cfg = by[label]
        if cfg.step != 0.012:
            continue
        inside = [c for row in grid for c in row if c.period >= 3.0]
        beyond = [c for row in grid for c in row if c.period < 3.0]
        goal = 0.05 if cfg.estimator == "polynomial" else 0.10
        tracks = [c for c in inside if c.verdict == "tracks"]
        fits = [c for c in tracks if c.fit_err <= goal]
        diverged = [c for c in inside if c.verdict == "diverged"]
        worst = max((c.fit_err for c in tracks), default=math.nan)
        ok = len(fits) == len(inside)
        out.append((ok, f"{label}, {order}: {len(tracks)}/{len(inside)} cells track, {len(fits)}/{len(inside)} "
                        f"also fit within {100 * goal:g} % (worst fit of a tracking cell {100 * worst:.1f} %), "
                        f"{len(diverged)} diverged"))
        if beyond:
            b = all(c.verdict != "diverged" for c in beyond)
            n_tr = sum(c.verdict == "tracks" for c in beyond)
            out.append((b, f"{label}, {order}: period 2 s: {n_tr}/{len(beyond)} track, the others "
                           f"{'bounded with a warning' if b else 'include a failed step'}"))
    return out


def heat_maps(out, results, configs=CONFIGS, periods=PERIODS, amplitudes=AMPLITUDES):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for order in ORDERS:
        rows = [c for c in configs if (c.label, order) in results]
        if not rows:
            continue
        fig, axes = plt.subplots(len(rows), 2, figsize=(9, 2.3 * len(rows)), squeeze=False)
        for ax_row, cfg in zip(axes, rows):
            grid = results[(cfg.label, order)]
            for ax, what in zip(ax_row, ("fit", "track")):
                vals = np.array([[c.fit_err * 100 if what == "fit" else c.e_late for c in r] for r in grid])
                shown = np.where(np.isfinite(vals), vals, np.nan)
                if what == "fit":
                    im = ax.imshow(np.clip(shown, 0, 20), cmap="viridis", vmin=0, vmax=20, origin="lower")
                    ax.set_title(f"{cfg.label}\nfit error [%] (clipped at 20)", fontsize=7)
                else:
                    im = ax.imshow(np.log10(np.clip(shown, 1e-7, 10)), cmap="magma", vmin=-7, vmax=1,
                                   origin="lower")
                    ax.set_title(f"{cfg.label}\nlog10 max |e| after {T_LATE:g} s [rad]", fontsize=7)
                for i, r in enumerate(grid):
                    for j, c in enumerate(r):
                        mark = {"diverged": "X", "bounded": "W"}.get(c.verdict, "")
                        label = mark or (f"{vals[i, j]:.1f}" if what == "fit" else f"{vals[i, j]:.0e}")
                        ax.text(j, i, label, ha="center", va="center", fontsize=7,
                                color="red" if mark else "white")
                ax.set_xticks(range(len(amplitudes)), [f"{a:g}" for a in amplitudes], fontsize=7)
                ax.set_yticks(range(len(periods)), [f"{p:g}" for p in periods], fontsize=7)
                ax.set_xlabel("amplitude [rad]", fontsize=7)
                ax.set_ylabel("period [s]", fontsize=7)
                fig.colorbar(im, ax=ax, fraction=0.046)
        fig.suptitle(f"Thesis loop envelope, order: {order} (X diverged, W bounded with warning)", fontsize=9)
        fig.tight_layout()
        name = f"envelope_{order}.png"
        fig.savefig(Path(out) / name, dpi=90)
        plt.close(fig)
        files.append(name)
    return files


def summary(results, configs=CONFIGS):
    """One row per configuration, one column per order: tracking and fitting cells inside
    the envelope (period >= 3 s) and tracking cells at 2 s."""
    head = "| configuration | " + " | ".join(ORDERS) + " |"
    rows = [head, "|---" * (len(ORDERS) + 1) + "|"]
    for cfg in configs:
        goal = 0.05 if cfg.estimator == "polynomial" else 0.10
        cells = []
        for order in ORDERS:
            grid = results.get((cfg.label, order))
            if grid is None:
                cells.append("")
                continue
            inside = [c for row in grid for c in row if c.period >= 3.0]
            beyond = [c for row in grid for c in row if c.period < 3.0]
            tr = sum(c.verdict == "tracks" for c in inside)
            fit = sum(c.verdict == "tracks" and c.fit_err <= goal for c in inside)
            div = sum(c.verdict == "diverged" for row in grid for c in row)
            cells.append(f"{tr}/{len(inside)} track, {fit} fit {100 * goal:g} %; 2 s: "
                         f"{sum(c.verdict == 'tracks' for c in beyond)}/{len(beyond)}"
                         + (f"; **{div} diverged**" if div else ""))
        rows.append(f"| {cfg.label} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def save(out, results):
    import json

    rows = [dict(config=label, order=order, period=c.period, amplitude=c.amplitude, verdict=c.verdict,
                 e_late=c.e_late, c0_err=c.c0_err, c2_err=c.c2_err, tau_max=c.tau_max,
                 phi_min=c.phi_range[0], phi_max=c.phi_range[1], warning=c.warning)
            for (label, order), grid in results.items() for row in grid for c in row]
    (Path(out) / "envelope.json").write_text(json.dumps(rows, indent=1).replace("Infinity", '"inf"'),
                                             encoding="utf-8")


def report(out, results, configs=CONFIGS):
    save(out, results)
    files = heat_maps(out, results, configs)
    lines = ["## Thesis loop: envelope over trajectory period x amplitude\n",
             "Signals (ramped sine, ramp %g s) -> AdaptiveController -> FlexibleJoint, true K = 30 + 2200 phi^2, "
             "x(0) = [0, 0, 0.1, 0, 0], K_hat(0) = 30, %g s, coupled in a plain fmpy loop "
             "(orchestration/studies/reproduce/thesis_loop_fmpy.py) in three orders: same_instant (controller "
             "inputs at t_k, its torque to the plant, all step), jacobi (every output read before any "
             "input is set), latency (the measurement one step late). A cell *tracks* when max |e| < %g rad "
             "for t >= %g s; *bounded* when it does not but every step succeeded (the controller's "
             "flags say why); *diverges* when a step failed. Fit: polynomial mode the final c0_hat, c2_hat; "
             "scalar mode the fit of (phi, K_hat) for t >= %g s to c0 + c2 phi^2; errors against 30 and 2200.\n"
             % (RAMP, STOP, E_TRACK, T_LATE, T_LATE)]
    lines += ["### Summary (cells inside the envelope: period >= 3 s)\n", summary(results, configs), ""]
    lines += ["### Goals\n"] + [f"- {'met' if ok else '**not met**'}: {text}" for ok, text in goals(results, configs)]
    lines.append("")
    for order in ORDERS:
        for cfg in configs:
            if (cfg.label, order) in results:
                lines += [f"### {cfg.label}, order {order}\n", table(results[(cfg.label, order)]), ""]
    lines += [f"![envelope, {f}]({f})" for f in files] + [""]
    return "\n".join(lines)


def run(out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return report(out, sweep())


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m orchestration.studies.reproduce.envelope")
    p.add_argument("--out", default="results/reproduce")
    args = p.parse_args(argv)
    text = run(args.out)
    (Path(args.out) / "ENVELOPE.md").write_text(text, encoding="utf-8")
    print(f"envelope section in {Path(args.out) / 'ENVELOPE.md'}")


if __name__ == "__main__":
    main()
