"""`cosim identify` (also `python -m orchestration.studies.identify`): the data-driven pipeline of
the paper on the physical virtual rig, or on a rig's own logs (--logs)."""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from ...errors import CosimError
from . import estimate, loops, models, motors, stiffness
from .experiments import prbs_set

DVS = (1, 2, 3, 4, 5)


def _parser():
    p = argparse.ArgumentParser(prog="cosim identify", description=__doc__)
    p.add_argument("--out", default="results/identify", help="folder for logs, models, figures, REPORT.md")
    p.add_argument("--logs", help="identify from the PRBS logs in this folder (prbs_dV<dV>_ident<k>.csv, "
                                  "prbs_dV<dV>_valid<k>.csv, recorder CSV format) instead of running the "
                                  "virtual rig; the stiffness experiment is then skipped")
    p.add_argument("--dv", type=float, nargs="+", default=list(DVS), help="voltage differences (V)")
    p.add_argument("--no-stiffness", action="store_true",
                   help="skip the stiffness experiments (the dV map and the estimate's map)")
    p.add_argument("--estimator", choices=("ls", "iv"), default="ls",
                   help="ls: the paper's least squares, eq. (19) (default); iv: LS refined by "
                        "instrumental variables, unbiased under measurement noise")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="plant.VAR=VALUE",
                   help="a parameter of the virtual rig for every experiment (repeatable)")
    return p


def _plant_sets(items):
    out = {}
    for item in items:
        target, eq, value = item.partition("=")
        if not eq or not target.startswith("plant."):
            raise CosimError(f"--set {item}", "expected plant.VAR=VALUE", "e.g. --set plant.mu1=0.3")
        out[target.strip()] = value.strip()
    return out


def _stiffness_section(points, fits, errors):
    lines = ["## Stiffness map (section 3.1 experiment)", "",
             "| direction | dV (V) | push (N) | deflection (deg) | S measured | S rig's true | S fitted | error |",
             "|---|---|---|---|---|---|---|---|"]
    fitted = {(e[0], e[1]): e[3] for e in errors}
    for p in points:
        sf = fitted.get((p.direction, p.dV))
        err = f"{100 * (sf - p.S_true) / p.S_true:+.1f} %" if sf is not None else "(outside 5..50)"
        lines.append(f"| {p.direction} | {p.dV:g} | {p.force:.2f} | {p.deflection:.2f} | {p.S:.2f} | "
                     f"{p.S_true:.2f} | {sf if sf is None else round(sf, 2)} | {err} |")
    lines += ["", "Fitted dV(S) = c3 S^3 + c2 S^2 + c1 S + c0 (eq. 4's form; the paper's in brackets):", ""]
    for d, c in fits.items():
        lines.append(f"- {d}: " + ", ".join(f"{x:.4g}" for x in c) +
                     "  [" + ", ".join(f"{x:.4g}" for x in stiffness.EQ4[d]) + "]")
    worst = max(abs(e[4]) for e in errors) if errors else float("nan")
    lines += ["", f"Largest error of the fitted map against the rig's true stiffness over 5..50 N.m/rad: "
                  f"**{100 * worst:.1f} %** ({len(errors)} points). Figure: `stiffness.png`.", ""]
    return lines, worst


def _estimate_section(out, plant_sets):
    """The stiffness estimate's map (motor and link encoders -> stiffness), its file and its
    errors against the rig's true stiffness at rest and while moving."""
    pushes = estimate.experiment(out / "estimate", plant_sets)
    k = estimate.fit(pushes)
    lo, hi = estimate.identified_range(k, pushes)
    rest = estimate.errors_at_rest(k, pushes)
    moving = estimate.errors_moving(k, estimate.moving_runs(out / "estimate", plant_sets=plant_sets))
    worst_rest = max(abs(e[2]) for e in rest) if rest else float("nan")
    worst_moving = float(np.abs(moving).max()) if moving.size else float("nan")
    estimate.write_map(out / "stiffness_estimate.txt", k, (lo, hi))
    lines = ["## Stiffness estimate (motor encoders and link encoder)", "",
             f"S = k0 + k1 (s1 + s2) + k2 (s1^2 + s2^2), s1 = m1 + theta, s2 = -m2 - theta (encoder readings,"
             f" rad, centred in their counts), fitted to {len(pushes)} pushes at rest:"
             f" k0 = {k[0]:.4g} N.m/rad, k1 = {k[1]:.4g} N.m/rad/rad, k2 = {k[2]:.4g} N.m/rad/rad^2;"
             f" identified range {lo:.1f}..{hi:.1f} N.m/rad (`stiffness_estimate.txt`).", "",
             f"Largest error against the rig's true stiffness over 5..50 N.m/rad: at rest **{100 * worst_rest:.1f} %**"
             f" ({len(rest)} points), while moving **{100 * worst_moving:.1f} %** ({moving.size} samples of three"
             f" random-drive records, link faster than 0.2 rad/s; RMS {100 * np.sqrt(np.mean(moving ** 2)):.2f} %).", ""]
    summary = {"k": list(k), "range": [lo, hi], "max_rel_error_rest": worst_rest,
               "max_rel_error_moving": worst_moving, "points": len(pushes), "moving_samples": int(moving.size)}
    return lines, summary


def _dual_loop_section(out, plant_sets, est):
    """The motors' breakaway inverse and the two loop models of the DualLoopController
    (written to dual_loop_rig.json for `cosim tune --dual-loop`)."""
    k = tuple(est["k"])
    fit = motors.fit(motors.experiment(k, out / "motors", plant_sets))
    lm = loops.experiment(fit, out / "loops", plant_sets)
    ident = {"estimate": {"k": list(k), "range": est["range"], "rho": estimate.RHO},
             "motors": {"kv": fit.kv, "B_pay": list(fit.B_pay), "B_wind0": list(fit.B_wind0),
                        "G_wind": list(fit.G_wind)},
             "loops": {kind: {"a": m.a, "b1": m.b1, "b2": m.b2, "validation_rel_rmse": e}
                       for kind, (m, e) in lm.items()}}
    (out / "dual_loop_rig.json").write_text(json.dumps(ident, indent=1), encoding="utf-8")
    lines = ["## DualLoopController: motors and loops (rig in input_mode = drivers)", "",
             f"Breakaway inverse: kv = {fit.kv:.4g} V.s/rad; paying out B = {fit.B_pay[0]:.3g} / {fit.B_pay[1]:.3g} V;"
             f" winding B = {fit.B_wind0[0]:.3g} + {fit.G_wind[0]:.3g} S / {fit.B_wind0[1]:.3g} + {fit.G_wind[1]:.3g} S V"
             " (motor 1 / motor 2, S the estimate).", "",
             "| loop | a | b1 | b2 | validation RMS error / range |", "|---|---|---|---|---|"]
    for kind, (m, e) in lm.items():
        lines.append(f"| {kind} | {m.a:.4g} | {m.b1:.4g} | {m.b2:.4g} | {e:.3f} |")
    lines += ["", "Models `y(k) - y(k-1) = a (y(k-1) - y(k-2)) + b1 u(k-1) + b2 u(k-2)`, u the wanted speed "
              "(rad/s), y the encoder signal (rad); written to `dual_loop_rig.json` for `cosim tune --dual-loop`.", ""]
    return lines, ident


def _models_section(results):
    lines = ["## PRBS identification (sections 3.2-3.3)", "",
             "Hammerstein models, paper form m_a = p = 3 (Table 1's layout; written to "
             "`hammerstein_models.txt`):", "",
             "| dV | a1 | a2 | a3 | r1 | r2 | r3 | 1+a1+a2+a3 |", "|---|---|---|---|---|---|---|---|"]
    for r in results:
        m = r.paper_form
        lines.append(f"| {r.dV:g} | " + " | ".join(f"{x:.4g}" for x in (*m.a, *m.r)) +
                     f" | {1 + m.a.sum():+.4f} |")
    lines += ["", "Order search (validation free-run RMSE over m_a = 1..6, p = 1..5):", "",
              "| dV | best (m_a, p) | RMSE best (deg) | RMSE m_a=p=3 (deg) |", "|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.dV:g} | {r.best_order} | {r.rmse_ham:.3f} | {r.rmse_ham33:.3f} |")
    lines += ["", "Table 2 on the virtual rig (validation records, free run from the measured start):", "",
              "| dV | linear RMSE (deg) | Hammerstein RMSE (deg) | improvement % | fit % linear | "
              "fit % Hammerstein |", "|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.dV:g} | {r.rmse_lin:.3f} | {r.rmse_ham:.3f} | {r.improvement:.2f} | "
                     f"{r.fit_lin:.2f} | {r.fit_ham:.2f} |")
    worst = min(r.improvement for r in results)
    lines += ["", f"Smallest improvement: **{worst:.1f} %** (paper: 87.6..96.0 %). Figure: `validation.png`.", ""]
    return lines, worst


def run(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    plant_sets = _plant_sets(args.sets)
    summary = {"dv": args.dv}
    report = ["# Identification report", "",
              f"Source: {'logs in ' + args.logs if args.logs else 'the physical virtual rig (AVSAPlant model = physical)'}.", ""]
    if not args.logs and not args.no_stiffness:
        points = stiffness.experiment(out, plant_sets)
        fits = stiffness.fit_polynomials(points)
        errors = stiffness.map_errors(points, fits)
        stiffness.plot(points, fits, out / "stiffness.png")
        lines, worst = _stiffness_section(points, fits, errors)
        report += lines
        summary["stiffness"] = {"fits": {d: list(c) for d, c in fits.items()}, "max_rel_error": worst,
                                "points": [p.__dict__ for p in points]}
        (out / "stiffness_map.txt").write_text(
            "# dV(S) = c3 S^3 + c2 S^2 + c1 S + c0 per direction (V, N.m/rad)\n" +
            "".join(f"{d} " + " ".join(repr(float(x)) for x in c) + "\n" for d, c in fits.items()),
            encoding="utf-8")
        lines, summary["estimate"] = _estimate_section(out, plant_sets)
        report += lines
        lines, summary["dual_loop"] = _dual_loop_section(out, plant_sets, summary["estimate"])
        report += lines
    results = []
    for dV in args.dv:
        if args.logs:
            ident, valid = models.find_logs(args.logs, dV)
        else:
            ident, valid = prbs_set(dV, out / "logs", plant_sets=plant_sets)
        results.append(models.identify_dv(dV, ident, valid, iv_passes=3 if args.estimator == "iv" else 0))
    lines, worst = _models_section(results)
    report += lines
    models.write_parameter_set(out / "hammerstein_models.txt", results,
                               ["Hammerstein models (m_a = p = 3) identified by `cosim identify`",
                                f"from {'the logs in ' + args.logs if args.logs else 'the physical virtual rig'}"])
    models.plot_validation(results, out / "validation.png")
    summary["models"] = [{"dV": r.dV, "best_order": list(r.best_order), "rmse_hammerstein": r.rmse_ham,
                          "rmse_hammerstein_33": r.rmse_ham33, "rmse_linear": r.rmse_lin,
                          "improvement_percent": r.improvement, "fit_linear": r.fit_lin,
                          "fit_hammerstein": r.fit_ham, "a": list(r.paper_form.a), "r": list(r.paper_form.r),
                          "linear_b": list(r.linear.b), "linear_a": list(r.linear.a),
                          "ident_logs": [str(p) for p in r.ident], "valid_logs": [str(p) for p in r.valid]}
                         for r in results]
    summary["min_improvement_percent"] = worst
    summary["wall_seconds"] = time.monotonic() - t0
    report.append(f"Wall time: {summary['wall_seconds']:.1f} s.")
    (out / "identify.json").write_text(json.dumps(summary, indent=1, default=float), encoding="utf-8")
    (out / "REPORT.md").write_text("\n".join(report) + "\n", encoding="utf-8")
    return summary


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        s = run(args)
    except CosimError as e:
        print(f"error: {e.text()}", file=sys.stderr)
        return 2
    msg = f"identify: models for dV = {', '.join(f'{d:g}' for d in args.dv)} V, smallest improvement " \
          f"over linear {s['min_improvement_percent']:.1f} %"
    if "stiffness" in s:
        msg += f", stiffness map within {100 * s['stiffness']['max_rel_error']:.1f} % of the rig's"
        msg += (f", estimate within {100 * s['estimate']['max_rel_error_rest']:.1f} % at rest and"
                f" {100 * s['estimate']['max_rel_error_moving']:.1f} % moving")
    print(msg + f"; {s['wall_seconds']:.0f} s; report in {Path(args.out) / 'REPORT.md'}")
    return 0
