"""What the robust tuning reports besides the table: per grid point the margins
of the linearized loop (python-control, margins.control_margins), the gains on
a bound, the worst member of the uncertainty set, the sensitivity of the cost
to each gain (does N matter least, as the paper found?), and a Fig. 12-style
figure with those trends."""

import numpy as np

from . import margins, robust
from .table import AR, DV

GAINS = ("P", "I", "D", "N")
SHORT = {"published": "pub", "corrected": "corr", "holding": "hold", "moving": "move"}


def margin_rows(results, inverse=False):
    """[(dV, A_r, {published|corrected: (gm_dB, dm_s, stable) or None})] from python-control;
    inverse: the static-inverse loop (robust.inverse_op, slope 1)."""
    rows = []
    for r in results:
        per = {}
        for corrected in (False, True):
            op = robust.inverse_op(r["dV"] - 1, r["A_r"], corrected) if inverse else None
            per["corrected" if corrected else "published"] = None if inverse and op is None else \
                margins.control_margins(r["dV"] - 1, r["A_r"], r["gains"], corrected, op=op)
        rows.append((r["dV"], r["A_r"], per))
    return rows


def _fmt(m):
    if m is None:
        return "infeasible | | "
    gm, dm, stable = m
    return f"{gm:.1f} | {1e3 * dm:.1f} | {'yes' if stable else 'NO'}"


def margin_table(results, rows=None):
    """Markdown lines: margins at each grid point and whether they meet the goals."""
    rows = rows or margin_rows(results)
    by = {(r["dV"], r["A_r"]): r for r in results}
    k1, k2 = rows[0][2]  # published/corrected (Table 1) or holding/moving (identified models)
    s1, s2 = (SHORT.get(k, k) for k in (k1, k2))
    lines = [f"Goals: delay margin >= {1e3 * robust.DM_GOAL:.0f} ms and gain margin >= "
             f"{robust.GM_GOAL_DB:g} dB at every feasible point (a point is infeasible for a coefficient "
             "set where no voltage within 12 V can hold the link there).\n",
             f"| dV [V] | A_r [deg] | P | I | D | N | GM {s1} [dB] | DM {s1} [ms] | stable | GM {s2} [dB] | "
             f"DM {s2} [ms] | stable | worst member (RMSE deg) | on a bound |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    worst_dm, worst_gm, misses = np.inf, np.inf, []
    for dv, ar, per in rows:
        r = by[(dv, ar)]
        for key, m in per.items():
            if m is not None:
                worst_gm, worst_dm = min(worst_gm, m[0]), min(worst_dm, m[1])
                if m[1] < robust.DM_GOAL - 5e-4 or m[0] < robust.GM_GOAL_DB or not m[2]:
                    misses.append(f"dV={dv} A_r={ar:g} ({key})")
        d = r.get("robust", {})
        P, I, D, N = r["gains"]
        lines.append(f"| {dv} | {ar:g} | {P:.3g} | {I:.3g} | {D:.3g} | {N:.3g} | {_fmt(per[k1])} | "
                     f"{_fmt(per[k2])} | "
                     + (f"{d['worst_member']} ({d['worst_rmse']:.2f})" if d else "-") + " | "
                     f"{'; '.join(r.get('on_bounds', [])) or '-'} |")
    lines += ["", f"Smallest over the feasible points: delay margin {1e3 * worst_dm:.1f} ms, gain margin "
              f"{worst_gm:.1f} dB. Points that miss a goal: {', '.join(misses) or 'none'}."]
    return lines, {"worst_dm_s": float(worst_dm), "worst_gm_db": float(worst_gm), "misses": misses}


def sensitivity(results, anti_windup="clamping", rel=0.2, coeffs=None, margin_slopes=None, inverse=False):
    """Mean relative change of the robust cost when one gain moves by +-rel,
    per gain, over the feasible points: (5, 9, 4). coeffs: the identified models
    the table was tuned on (None: Table 1)."""
    out = np.full((len(DV), len(AR), 4), np.nan)
    for r in results:
        if not r["feasible"]:
            continue
        job = {"model": r["dV"] - 1, "A_r": r["A_r"], "anti_windup": anti_windup, "coeffs": coeffs,
               "margin_slopes": margin_slopes, "inverse": inverse}
        f = robust.fitness(job)
        g0 = np.array(r["gains"])
        trials = [g0]
        for k in range(4):
            for s in (1 - rel, 1 + rel):
                g = g0.copy()
                g[k] *= s
                trials.append(g)
        c = f(np.array(trials).T)
        base = max(c[0], 1e-12)
        out[r["dV"] - 1, AR.index(int(r["A_r"]))] = [0.5 * (abs(c[1 + 2 * k] - base) + abs(c[2 + 2 * k] - base)) / base
                                                    for k in range(4)]
    return out


def trends(gains, sens):
    """The paper's Fig. 12 statements, measured on the table (gains (5, 9, 4))."""
    A, V = np.meshgrid(AR, DV)
    corr = lambda x, y: float(np.corrcoef(x.ravel(), y.ravel())[0, 1])  # noqa: E731
    mean_sens = np.nanmean(sens.reshape(-1, 4), axis=0)
    return {
        "|P| grows with dV (corr(|P|, dV))": corr(np.abs(gains[:, :, 0]), V),
        "I varies with A_r (corr(|I|, A_r))": corr(np.abs(gains[:, :, 1]), A),
        "I varies with dV (corr(|I|, dV))": corr(np.abs(gains[:, :, 1]), V),
        "|D| grows with dV (corr(|D|, dV))": corr(np.abs(gains[:, :, 2]), V),
        "P, I, D all negative (fraction)": float(np.mean(gains[:, :, :3] < 0)),
        "cost sensitivity to +-20 % (P, I, D, N)": [float(x) for x in mean_sens],
        "N matters least": bool(np.argmin(mean_sens) == 3),
    }


def figure(path, gains, sens, title, inverse=False):
    """Fig. 12-style: each gain over (dV, A_r) as curves over A_r, one per dV, and
    the cost sensitivity per gain below."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(15, 8), gridspec_kw={"hspace": 0.35})
    unit = "deg" if inverse else "V"  # with the static inverse the PID's output is eq. 10's static output
    for k, name in enumerate((f"P [{unit}/deg]", f"I [{unit}/(deg s)]", f"D [{unit} s/deg]", "N [1/s]")):
        ax = axes[0, k]
        for i, dv in enumerate(DV):
            ax.plot(AR, gains[i, :, k], "o-", ms=3, lw=0.8, label=f"dV = {dv} V")
        ax.set_title(name)
        ax.set_xlabel("A_r [deg]")
        ax.grid(alpha=0.3)
        lo, hi = robust.bounds(inverse)[GAINS[k]]
        ax.axhline(lo, color="k", lw=0.5, ls=":")
        ax.axhline(hi, color="k", lw=0.5, ls=":")
        ax2 = axes[1, k]
        im = ax2.imshow(sens[:, :, k], origin="lower", aspect="auto", extent=(5, 95, 0.5, 5.5),
                        vmin=0, vmax=np.nanmax(sens))
        ax2.set_title(f"{GAINS[k]} +-20 %: relative cost change", fontsize=9)
        ax2.set_xlabel("A_r [deg]")
        ax2.set_ylabel("dV [V]")
    fig.colorbar(im, ax=axes[1, :].tolist(), shrink=0.8)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title + " (dotted: search bounds)")
    fig.savefig(path, dpi=100)
    plt.close(fig)
