"""The paper's scenarios 5.1-5.5 on the physical virtual rig: GAHAM with gains retuned on
the identified models, and LS (Table 3), side by side, in Gauss-Seidel and Jacobi order;
GAHAM also on the identified Hammerstein models themselves (AVSAPlant hammerstein_file),
the plant it was tuned for, to compare the position RMSE on the rig with it."""

import math
from pathlib import Path

import numpy as np

import orchestration as co

from ..reproduce import claims, paper

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
DEG = 180.0 / math.pi
SETTLE = 3.0       # s after a jump of the raw position reference
HOLD_DEG = 0.5


def plateau_errors(res, settle=SETTLE):
    """max |e| (deg) on each plateau of the raw position reference, from `settle` s after
    its start to its end."""
    t, raw = res.time, res["signals.theta_ref_raw"]
    e = np.abs(res["signals.theta_ref"] - res["plant.theta"]) * DEG
    starts = [t[0]] + list(t[1:][np.diff(raw) != 0])
    ends = starts[1:] + [t[-1]]
    return [float(e[(t >= a + settle) & (t <= b)].max()) for a, b in zip(starts, ends) if b - a > settle]


def encoder_loop(n, controller):
    """The scenario's config with the controller reading the rig's encoder (plant.theta_measured,
    1024 pulses/rev) instead of the exact link angle."""
    cfg = co.load_config(CONFIGS / f"paper_5_{n}_{controller}.toml")
    for c in cfg.connections:
        if c.src_comp == "plant" and c.src_var == "theta" and c.dst_var == "theta":
            c.src_var = "theta_measured"
    return cfg


def run_all(out, gains, models, stiffness_map=None, algorithms=("gauss-seidel", "jacobi")):
    """Runs, metrics and the report section (markdown lines). stiffness_map: the identified
    dV(S) map for both controllers (PIDScheduler stiffness_map), None for eq. (4)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows, verdicts, summary = [], [], {}
    for algo in algorithms:
        for n in range(1, 6):
            # the retuned table is on volts (the static inverse knows Table 1's statics, not the rig's)
            base = {"simulation.algorithm": algo, "pid.inverse_statics": False}
            if stiffness_map is not None:
                base["pid.stiffness_map"] = str(stiffness_map)
            g = co.run(CONFIGS / f"paper_5_{n}_gaham.toml", out=False,
                       overrides={**base, "plant.model": "physical", "pid.gain_table": str(gains)})
            ls = co.run(CONFIGS / f"paper_5_{n}_ls.toml", out=False, overrides={**base, "plant.model": "physical"})
            gh = co.run(CONFIGS / f"paper_5_{n}_gaham.toml", out=False,
                        overrides={**base, "plant.model": "hammerstein", "plant.hammerstein_file": str(models),
                                   "pid.gain_table": str(gains)})
            ge = co.run(encoder_loop(n, "gaham"), out=False,
                        overrides={**base, "plant.model": "physical", "pid.gain_table": str(gains)})
            le = co.run(encoder_loop(n, "ls"), out=False, overrides={**base, "plant.model": "physical"})
            mg, ml, mh = paper.metrics(g), paper.metrics(ls), paper.metrics(gh)
            mge, mle = paper.metrics(ge), paper.metrics(le)
            key = f"5.{n} {algo}"
            entry = {"gaham_rig": mg, "ls_rig": ml, "gaham_models": mh, "gaham_rig_encoder": mge,
                     "ls_rig_encoder": mle, "rmse_ratio_rig_to_models": mg["rmse_deg"] / mh["rmse_deg"]}
            if n in (1, 4):
                entry["plateau_max_err_deg"] = plateau_errors(g)
                entry["plateau_max_err_deg_ls"] = plateau_errors(ls)
                entry["plateau_max_err_deg_encoder"] = plateau_errors(ge)
            summary[key] = entry
            rows.append(f"| 5.{n} | {algo} | {mg['rmse_deg']:.3g} | {ml['rmse_deg']:.3g} | {mh['rmse_deg']:.3g} | "
                        f"{entry['rmse_ratio_rig_to_models']:.2f} | {mg['stiff_rmse']:.3g} | {ml['stiff_rmse']:.3g} | "
                        f"{mg['sign_changes_per_s']:.3g} | {ml['sign_changes_per_s']:.3g} | "
                        f"{mge['rmse_deg']:.3g} | {mle['rmse_deg']:.3g} | {mge['sign_changes_per_s']:.3g} | "
                        f"{mle['sign_changes_per_s']:.3g} |")
            if algo == algorithms[0]:
                paper.figure(out / f"fig_rig_5_{n}.png", {"GAHAM": g, "LS": ls},
                             f"Scenario 5.{n} on the physical virtual rig (GAHAM retuned, LS Table 3)")
            verdicts.append(f"- 5.{n} ({algo}): paper says \"{paper.CLAIMS[f'5.{n}']}\"")
            for statement, verdict in claims.judge(f"5.{n}", g, ls):
                verdicts.append(f"  - \"{statement}\": {verdict}")
            if n in (1, 4):
                worst = max(entry["plateau_max_err_deg"])
                verdicts.append(f"  - GAHAM |e| < {HOLD_DEG} deg from {SETTLE:g} s after each jump: "
                                + ("met" if worst < HOLD_DEG else "NOT met") +
                                f" (worst plateau {worst:.3g} deg; per plateau "
                                + ", ".join(f"{x:.2f}" for x in entry["plateau_max_err_deg"]) + ")")
                verdicts.append(f"  - the same with the controller reading the encoder: worst plateau "
                                f"{max(entry['plateau_max_err_deg_encoder']):.3g} deg")
            verdicts.append(f"  - GAHAM position RMSE on the rig / on its tuning models: "
                            f"{entry['rmse_ratio_rig_to_models']:.2f} (goal <= 1.5)")
    lines = ["## Scenarios 5.1-5.5 on the physical virtual rig", "",
             "GAHAM with the 45 gain sets retuned on the identified models (`gaham_gains_rig.txt`), LS with "
             "Table 3, both on AVSAPlant model = physical and both with the identified stiffness map "
             "(PIDScheduler stiffness_map) when one was measured; GAHAM also on the identified Hammerstein "
             "models (the plant it was tuned on). Position RMSE in deg, stiffness RMSE in N.m/rad "
             "(the rig's true stiffness against the reference), oscillation as sign changes per second "
             "of the voltage increment. The controllers read the exact link angle (`plant.theta`, as the "
             "scenario configs connect it); the last four columns repeat the rig runs with the controllers "
             "reading the encoder (`plant.theta_measured`, 0.35 deg steps).", "",
             "| scenario | order | GAHAM rig | LS rig | GAHAM on models | rig / models | stiffness GAHAM | "
             "stiffness LS | osc. GAHAM | osc. LS | GAHAM encoder | LS encoder | osc. GAHAM encoder | "
             "osc. LS encoder |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|", *rows,
             "", "### The paper's statements, measured on the rig", "", *verdicts, ""]
    return lines, summary
