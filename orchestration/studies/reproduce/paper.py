"""Paper section of the reproduction report: scenarios 5.1-5.5 with GAHAM and
LS through the co-simulation master, and the stability of the Table 3 gains on
the eq. 5 linear models (python-control) and on the Hammerstein models."""

import math
from pathlib import Path

import numpy as np

import orchestration as co

from . import claims

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
DEG = 180.0 / math.pi
TS = 0.012
CLAIMS = {"5.1": "LS oscillates at low stiffness; GAHAM error decays to zero",
          "5.2": "both similar", "5.3": "GAHAM clearly better; LS oscillates at switching points",
          "5.4": "GAHAM perfect tracking", "5.5": "both reject the disturbance; lower stiffness oscillates more"}
TABLE3 = [(-0.476, -0.544, 0.0115, 10.42), (-0.421, -0.421, 0.013, 7.5), (-0.907, -0.961, -0.025, 21.75),
          (-0.905, -0.772, 0.0, 0.0), (-0.96, -0.673, -0.04, 8.77)]
EQ5 = [([-1.123, 286.2, -6.791e4], [1, 30.46, 5278, 69.71]), ([3.614, -789.1, -2.896e4], [1, 131.7, 3298, -197.7]),
       ([-6.343, -1.501, -0.9888], [1, 0.3916, 0.024, 9.344e-3]), ([-6.5, -3.805], [1, 0.1177, 7.663e-4]),
       ([-5.696, -2.66], [1, 0.1241, 3.707e-8])]
TABLE1 = [(-2.51, 2.17, -0.655, 0.0122, 4.58e-5, -0.00147), (-2.22, 1.65, -0.432, 0.0101, 5.29e-4, -8.67e-4),
          (-2.25, 1.67, -0.423, 0.00934, 5.06e-4, -4.89e-4), (-2.03, 1.3, -0.268, 0.00471, 4.99e-4, -2.65e-4),
          (-1.94, 1.17, -0.234, 0.00497, 6.37e-4, -1.95e-4)]


def metrics(res):
    t = res.time
    e = (res["signals.theta_ref"] - res["plant.theta"]) * DEG
    S_err = res["signals.stiffness_ref"] - res["plant.stiffness"]
    V = np.maximum(np.abs(res["pid.V1"]), np.abs(res["pid.V2"]))
    du = np.diff(res["pid.u"])
    return {"rmse_deg": float(np.sqrt(np.mean(e**2))), "stiff_rmse": float(np.sqrt(np.mean(S_err**2))),
            "max_V": float(V.max()), "dU_rms": float(np.sqrt(np.mean(du**2))),
            "sign_changes_per_s": float(np.sum(np.diff(np.sign(du[np.abs(du) > 0.05])) != 0) / t[-1])}


def figure(path, runs, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    for label, res in runs.items():
        ax[0].plot(res.time, res["plant.theta"] * DEG, lw=0.8, label=label)
        ax[1].plot(res.time, res["plant.stiffness"], lw=0.8, label=label)
        ax[2 if label == "LS" else 3].plot(res.time, res["pid.V1"], lw=0.6, label=f"{label} V1")
        ax[2 if label == "LS" else 3].plot(res.time, res["pid.V2"], lw=0.6, label=f"{label} V2")
    res = next(iter(runs.values()))
    ax[0].plot(res.time, res["signals.theta_ref"] * DEG, "k--", lw=0.6, label="reference")
    ax[1].plot(res.time, res["signals.stiffness_ref"], "k--", lw=0.6, label="reference")
    for a, yl in zip(ax, ("theta [deg]", "stiffness [N.m/rad]", "LS voltages [V]", "GAHAM voltages [V]")):
        a.set_ylabel(yl)
        a.legend(fontsize=7, loc="upper right")
        a.grid(alpha=0.3)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def linear_stability():
    import control as ct

    rows = []
    for i, ((num, den), (P, I, D, N)) in enumerate(zip(EQ5, TABLE3), 1):
        G = ct.tf(num, den)
        C = ct.tf([P], [1]) + ct.tf([I], [1, 0]) + (ct.tf([D * N, 0], [1, N]) if N > 0 else 0)
        cl = ct.feedback(C * G, 1)
        pc = np.max(np.real(ct.poles(cl)))
        pd = np.max(np.abs(ct.poles(ct.sample_system(cl, TS, "zoh"))))
        rows.append(f"| {i} | {pc:.4g} | {'stable' if pc < 0 else 'UNSTABLE'} | {pd:.6f} | "
                    f"{'stable' if pd < 1 else 'UNSTABLE'} |")
    return rows


def hammerstein_with_table3():
    """Table 3 gains (eq. 23 discretisation) on each Hammerstein model, a 30 deg step
    through the reference filter, via the batch evaluator (the FMU's C code)."""
    from orchestration.studies.tuning import batch

    rows = []
    for i, g in enumerate(TABLE3):
        m = batch.evaluate(batch.make_spec(i, 30.0, duration=20.0), np.array(g))[0]
        ok = m[batch.PB_SS_ERR] < 1.0 and m[batch.PB_OVERSHOOT] < 60.0 - 1e-9
        rows.append(f"| {i + 1} | {m[batch.PB_RMSE]:.3g} | {m[batch.PB_SS_ERR]:.3g} | {m[batch.PB_DU_RMS]:.3g} | "
                    f"{'settles' if ok else 'does not settle'} |")
    return rows


def run(out):
    out = Path(out)
    lines = ["## Paper (Javadi et al. 2024): scenarios 5.1-5.5, GAHAM vs LS\n",
             "Closed loop Signals -> PIDScheduler -> AVSAPlant (Hammerstein, Table 1 published) in the "
             "co-simulation master, configs orchestration/configs/paper_5_*_{gaham,ls}.toml. "
             "At each 12 ms sample the controller reads the plant's angle and its voltages drive the "
             "plant's next step, as on the rig's HIL board. "
             "Oscillation measure: sign changes per second of the voltage increment (|du| > 0.05 V).\n",
             "| scenario | controller | position RMSE [deg] | stiffness RMSE [N.m/rad] | max abs V [V] | "
             "RMS du [V] | du sign changes [1/s] | paper says |", "|---|---|---|---|---|---|---|---|"]
    summary = []
    for n in range(1, 6):
        runs = {}
        for ctrl in ("gaham", "ls"):
            res = co.run(CONFIGS / f"paper_5_{n}_{ctrl}.toml", out=False)
            runs["GAHAM" if ctrl == "gaham" else "LS"] = res
            m = metrics(res)
            lines.append(f"| 5.{n} | {ctrl.upper()} | {m['rmse_deg']:.3g} | {m['stiff_rmse']:.3g} | {m['max_V']:.3g} | "
                         f"{m['dU_rms']:.3g} | {m['sign_changes_per_s']:.3g} | {CLAIMS[f'5.{n}'] if ctrl == 'gaham' else ''} |")
            runs[ctrl] = m
        figure(out / f"fig_5_{n}.png", {k: v for k, v in runs.items() if k in ("GAHAM", "LS")}, f"Scenario 5.{n}")
        better = "GAHAM" if runs["gaham"]["rmse_deg"] < runs["ls"]["rmse_deg"] else "LS"
        summary.append(f"- 5.{n}: lower position RMSE with {better}.")
        for statement, verdict in claims.judge(f"5.{n}", runs["GAHAM"], runs["LS"]):
            summary.append(f"  - paper: \"{statement}\": {verdict}")
    lines += ["", "### The paper's statements, measured\n", *summary, "", "## Table 3 gains on the eq. 5 linear models (python-control)\n",
              "| i | max Re(closed-loop pole), continuous | | max abs(pole), ZOH 12 ms | |", "|---|---|---|---|---|",
              *linear_stability(), "", "## Table 3 gains on the Hammerstein models (30 deg step, 20 s)\n",
              "| dV | RMSE [deg] | final RMS error [deg] | RMS du [V] | |", "|---|---|---|---|---|",
              *hammerstein_with_table3(), ""]
    return "\n".join(lines)
