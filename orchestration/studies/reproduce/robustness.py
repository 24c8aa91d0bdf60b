"""Robustness section of the reproduction report: the paper's scenarios 5.1-5.5
for GAHAM and LS in the three loops a user meets (Gauss-Seidel: the paper's
loop; Jacobi: libcosim's and other importers' order; one sample of latency:
the pipelined HIL exchange / a rig, via delayed connections), constant-
stiffness sweeps with both reference filter orders (limit cycles), and the
margins of the shipped GAHAM table. One table per part, plots of the worst
cases, each goal with its measured value beside it."""

import dataclasses
import math
from pathlib import Path

import numpy as np

import orchestration as co
from orchestration.studies.tuning import robust as tuning_robust

DEG = 180.0 / math.pi
CONFIGS = Path(__file__).resolve().parents[2] / "configs"
# the GAHAM tables the PIDScheduler ships: on volts (inverse_statics = false, the paper's PID)
# and on eq. 10's static output (inverse_statics = true); TABLE is the default's
TABLE_VOLTAGE = Path(__file__).resolve().parents[3] / "c_src/models/PIDScheduler/resources/gaham_gains.txt"
TABLE_INVERSE = TABLE_VOLTAGE.with_name("gaham_gains_inverse.txt")
TABLE = TABLE_INVERSE if tuning_robust.INVERSE else TABLE_VOLTAGE
LOOPS = ("gauss-seidel", "jacobi", "latency")
SWEEP_STIFFNESS = (5, 10, 20, 30, 40, 50)
GOAL_GS, GOAL_JACOBI = 1.5, 2.0   # deg, GAHAM position RMSE in every scenario
SETTLE_AFTER, HOLD_BOUND = 3.0, 1.0  # s, deg: no limit cycle = |e| below this after SETTLE_AFTER
CLEARLY = 0.7  # "clearly better": RMSE below 70 % of the other's (as claims.py)


def loop_config(path, loop, overrides=None):
    """The config at path run in one of LOOPS: 'latency' is Gauss-Seidel with
    every connection out of the controller delayed by one step."""
    cfg = co.load_config(path)
    cfg.set("simulation.algorithm", "jacobi" if loop == "jacobi" else "gauss-seidel")
    if loop == "latency":
        cfg.connections = [dataclasses.replace(c, delay=1) if c.src_comp == "pid" else c
                           for c in cfg.connections]
    for k, v in (overrides or {}).items():
        cfg.set(k, v)
    return cfg


def error_deg(res):
    return (np.asarray(res["signals.theta_ref"]) - np.asarray(res["plant.theta"])) * DEG


def rmse(res):
    return float(np.sqrt(np.mean(error_deg(res) ** 2)))


def late_error(res):
    """max |e| (deg) from SETTLE_AFTER s after each jump of the raw position
    reference to the next jump (the sweep's limit-cycle test)."""
    t, raw, e = res.time, np.asarray(res["signals.theta_ref_raw"]), np.abs(error_deg(res))
    jumps = [t[0]] + list(t[1:][np.diff(raw) != 0]) + [t[-1] + 1e-9]
    worst = 0.0
    for a, b in zip(jumps, jumps[1:]):
        w = (t >= a + SETTLE_AFTER) & (t < b)
        if w.any():
            worst = max(worst, float(e[w].max()))
    return worst


def scenarios():
    """{(n, ctrl, loop): Result} for 5.1..5.5, GAHAM and LS, every loop, and
    loop 'libcosim' ({name: array}) when libcosimpy is installed."""
    from . import libcosim_run

    out = {}
    for n in range(1, 6):
        for ctrl in ("gaham", "ls"):
            path = CONFIGS / f"paper_5_{n}_{ctrl}.toml"
            for loop in LOOPS:
                out[(n, ctrl, loop)] = co.run(loop_config(path, loop), out=False)
            if libcosim_run.available():
                try:
                    out[(n, ctrl, "libcosim")] = libcosim_run.run(path)
                except libcosim_run.Unsupported as e:
                    out[(n, ctrl, "libcosim")] = str(e)
    return out


def sweep():
    """{(S, order, loop): Result}: scenario 5.1's square positions at constant stiffness."""
    out = {}
    for S in SWEEP_STIFFNESS:
        for order in (1, 2):
            for loop in LOOPS:
                ov = {"signals.stiffness_waveform": "constant", "signals.stiffness_offset": float(S),
                      "signals.stiffness_amplitude": 0.0,
                      "signals.position_filter_order": order}
                out[(S, order, loop)] = co.run(loop_config(CONFIGS / "paper_5_1_gaham.toml", loop, ov), out=False)
    return out


def worst_plot(path, res, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    ax[0].plot(res.time, np.asarray(res["signals.theta_ref"]) * DEG, "k--", lw=0.6, label="reference")
    ax[0].plot(res.time, np.asarray(res["plant.theta"]) * DEG, lw=0.8, label="theta")
    ax[1].plot(res.time, error_deg(res), lw=0.7)
    ax[2].plot(res.time, res["pid.u"], lw=0.6)
    for a, yl in zip(ax, ("theta [deg]", "error [deg]", "u [V]")):
        a.set_ylabel(yl)
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _ok(flag):
    return "met" if flag else "NOT met"


def scenario_lines(runs, out):
    loops = LOOPS + (("libcosim",) if (1, "gaham", "libcosim") in runs else ())
    names = {"gauss-seidel": "GS", "jacobi": "Jacobi", "latency": "1-sample latency", "libcosim": "libcosim"}
    lines = ["| scenario | " + " | ".join(f"{c} {names[lp]}" for c in ("GAHAM", "LS") for lp in loops) + " |",
             "|---|" + "---|" * (2 * len(loops))]
    r = {k: (rmse(v) if not isinstance(v, str) else float("nan")) for k, v in runs.items()}
    cell = lambda k: f"{r[k]:.2f}" if r[k] == r[k] else "n/a"  # noqa: E731
    for n in range(1, 6):
        lines.append(f"| 5.{n} | " + " | ".join(cell((n, c, lp)) for c in ("gaham", "ls") for lp in loops) + " |")
    skipped = sorted({v for v in runs.values() if isinstance(v, str)})
    if skipped:
        lines.append(f"\nlibcosim n/a: the config sets an enumeration away from its start value, which "
                     f"libcosimpy's integer initial value does not reach ({'; '.join(skipped)}).")
    gs = max(r[(n, "gaham", "gauss-seidel")] for n in range(1, 6))
    jac = max(r[(n, "gaham", "jacobi")] for n in range(1, 6))
    better = {(n, lp): r[(n, "gaham", lp)] < CLEARLY * r[(n, "ls", lp)] for n in (1, 3) for lp in LOOPS}
    worst = max(((n, lp) for n in range(1, 6) for lp in LOOPS), key=lambda k: r[(k[0], "gaham", k[1])])
    worst_plot(out / "worst_scenario.png", runs[(worst[0], "gaham", worst[1])],
               f"GAHAM worst scenario: 5.{worst[0]}, {worst[1]} (RMSE {r[(worst[0], 'gaham', worst[1])]:.2f} deg)")
    goals = [f"- GAHAM RMSE <= {GOAL_GS} deg under Gauss-Seidel in every scenario: worst {gs:.2f} deg, "
             f"{_ok(gs <= GOAL_GS)}",
             f"- GAHAM RMSE <= {GOAL_JACOBI} deg under Jacobi in every scenario: worst {jac:.2f} deg, "
             f"{_ok(jac <= GOAL_JACOBI)}",
             "- GAHAM clearly better than LS (RMSE < 70 % of LS's) in 5.1 and 5.3: " + ", ".join(
                 f"5.{n} {lp} {r[(n, 'gaham', lp)]:.2f} vs {r[(n, 'ls', lp)]:.2f} {_ok(better[(n, lp)])}"
                 for n in (1, 3) for lp in LOOPS),
             f"- worst GAHAM case (plot worst_scenario.png): 5.{worst[0]} {worst[1]}"]
    if "libcosim" in loops:
        ran = {n: r[(n, "gaham", "libcosim")] for n in range(1, 6) if r[(n, "gaham", "libcosim")] == r[(n, "gaham", "libcosim")]}
        goals.append("- GAHAM under libcosim (its fixed-step master, the same FMUs): " + ", ".join(
            f"5.{n} {v:.2f} deg (our Jacobi {r[(n, 'gaham', 'jacobi')]:.2f})" for n, v in ran.items())
            + f"; the other scenarios n/a (below)")
    return lines, goals, {"gs_worst": gs, "jacobi_worst": jac}


def sweep_lines(runs, out):
    lines = ["| stiffness [N.m/rad] | filter order | " + " | ".join(f"{lp} RMSE / late max abs(e)" for lp in LOOPS)
             + " |", "|---|---|" + "---|" * len(LOOPS)]
    late = {k: late_error(v) for k, v in runs.items()}
    for S in SWEEP_STIFFNESS:
        for order in (1, 2):
            lines.append(f"| {S} | {order} | " + " | ".join(f"{rmse(runs[(S, order, lp)]):.2f} / "
                                                           f"{late[(S, order, lp)]:.2f}" for lp in LOOPS) + " |")
    worst = max(late, key=late.get)
    worst_plot(out / "worst_sweep.png", runs[worst], f"GAHAM worst sweep case: S = {worst[0]} N.m/rad, "
               f"order {worst[1]}, {worst[2]} (late max abs(e) {late[worst]:.2f} deg)")
    cycles = [k for k, v in late.items() if v >= HOLD_BOUND]
    goals = [f"- no limit cycle in the sweep (max abs(e) < {HOLD_BOUND} deg from {SETTLE_AFTER:g} s after each "
             f"step): worst {late[worst]:.2f} deg at S = {worst[0]}, order {worst[1]}, {worst[2]}; "
             f"{len(cycles)} of {len(late)} cases miss it: {_ok(not cycles)}"
             + ("" if not cycles else " (" + ", ".join(f"S={s} o{o} {lp}" for s, o, lp in cycles) + ")")]
    return lines, goals


def margin_lines():
    from orchestration.studies.tuning import report, table

    g = table.read(TABLE)
    results = [{"dV": dv, "A_r": float(ar), "gains": list(g[dv - 1, table.AR.index(ar)]), "on_bounds": []}
               for dv, ar in table.grid()]
    from orchestration.studies.tuning import robust
    for r in results:
        r["on_bounds"] = robust.on_bounds(r["gains"], inverse=robust.INVERSE)
    lines, summary = report.margin_table(results, report.margin_rows(results, inverse=robust.INVERSE))
    goals = [f"- delay margin >= {1e3 * robust.DM_GOAL:.0f} ms and gain margin >= {robust.GM_GOAL_DB:g} dB at every "
             f"feasible grid point: smallest {1e3 * summary['worst_dm_s']:.1f} ms, {summary['worst_gm_db']:.1f} dB, "
             f"{_ok(not summary['misses'])}" + (f" (misses: {', '.join(summary['misses'])})" if summary['misses'] else "")]
    return lines, goals


ORACLE_RUNS = ((1, "both"), (4, "both"), (4, "jacobi"), (5, "both"), (5, "jacobi"), (5, "gauss-seidel"))


def oracle_lines():
    """The best per-dV table the oracle finds on each scenario itself, margins kept
    (orchestration/studies/tuning/oracle.py): a bound for tables tuned beforehand."""
    from orchestration.studies.tuning import oracle

    lines = ["| scenario | objective | best RMSE GS | best RMSE Jacobi | goals (1.5 / 2.0 deg) |", "|---|---|---|---|---|"]
    specs = {}
    for n, target in ORACLE_RUNS:
        specs.setdefault(n, oracle.scenario_specs(n))
        b = oracle.best(n, "per_dv", target, True, specs=specs[n])
        r = b["rmse"]
        met = r["gauss-seidel"] <= GOAL_GS and r["jacobi"] <= GOAL_JACOBI
        lines.append(f"| 5.{n} | {target} | {r['gauss-seidel']:.2f} | {r['jacobi']:.2f} | "
                     f"{'reachable' if met else 'not reached'} |")
    return lines


def run(out):
    from . import error_budget

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = scenarios()
    sc_lines, sc_goals, _ = scenario_lines(runs, out)
    eb_lines = error_budget.lines(runs, error_deg, [(n, "gaham", lp) for n in (1, 4, 5)
                                                     for lp in ("gauss-seidel", "jacobi")])
    sw_lines, sw_goals = sweep_lines(sweep(), out)
    m_lines, m_goals = margin_lines()
    or_lines = oracle_lines()
    text = ["## Robustness: step order, latency, reference filter, margins\n",
            "Position RMSE [deg] of the shipped configs in three loops: Gauss-Seidel (the paper's), Jacobi "
            "(libcosim's and other importers' order: the controller answers the previous sample's "
            "measurement) and one sample of I/O latency (Gauss-Seidel with delay = 1 on the controller's "
            "connections: the loop of the HIL proxy's pipelined exchange), and, when the bench extras are "
            "installed (requirements-bench.txt), libcosim's own fixed-step master on the same FMUs "
            "and parameters (its RMSE is over the steps after t0).\n",
            "### Goals, measured\n", *sc_goals, *sw_goals, *m_goals, "",
            "### Scenarios 5.1-5.5\n", *sc_lines, "",
            "### Where GAHAM's error comes from (RMSE share [deg] per class of samples, "
            "orchestration/studies/reproduce/error_budget.py)\n", *eb_lines, "",
            "### The best a table reaches (oracle: one gain set per dV tuned on the scenario itself "
            "under the margin goal, the best the search finds; orchestration/studies/tuning/oracle.py, "
            "the PIDScheduler README reads it)\n", *or_lines, "",
            "### Constant-stiffness sweep (scenario 5.1's square positions, GAHAM)\n", *sw_lines, "",
            "### Margins of the shipped GAHAM table (python-control)\n", *m_lines, ""]
    return "\n".join(text)
