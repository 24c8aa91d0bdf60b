"""Each of the paper's statements on its scenarios (section 5), turned into a
measurable test on the simulated runs. A verdict is computed, never written."""
import math

import numpy as np

DEG = 180.0 / math.pi
HOLD_DEG = 0.5       # "error decays to zero" / "perfect tracking": below this at the end of each hold
SIMILAR = 0.3        # "both similar": RMSEs within 30 % of each other
CLEARLY = 0.7        # "clearly better": RMSE below 70 % of the other's


def _err_deg(res):
    return (res["signals.theta_ref"] - res["plant.theta"]) * DEG


def rmse(res):
    return float(np.sqrt(np.mean(_err_deg(res) ** 2)))


def end_of_hold_errors(res, window=0.5):
    """|error| averaged over the last `window` s before each jump of the raw
    position reference, and before the end of the run."""
    t, raw, e = res.time, res["signals.theta_ref_raw"], np.abs(_err_deg(res))
    ends = list(t[1:][np.diff(raw) != 0]) + [t[-1]]
    return [float(np.mean(e[(t > te - window) & (t <= te)])) for te in ends if te - window > t[0]]


def oscillation(res, mask):
    """Sign changes per second of the voltage increment where mask holds."""
    du = np.diff(res["pid.u"])
    m = mask[1:] & (np.abs(du) > 0.05)
    flips = np.sum(np.diff(np.sign(du[m])) != 0)
    seconds = np.sum(mask) * (res.time[1] - res.time[0])
    return float(flips / seconds) if seconds > 0 else 0.0


def _verdict(ok, detail):
    return ("agrees" if ok else "disagrees") + f" ({detail})"


def judge(scenario, g, ls):
    """[(statement, verdict)] for scenario '5.n' from the GAHAM and LS runs."""
    rg, rl = rmse(g), rmse(ls)
    out = []
    if scenario in ("5.1", "5.4"):
        worst = max(end_of_hold_errors(g))
        what = "GAHAM error decays to zero" if scenario == "5.1" else "GAHAM perfect tracking"
        out.append((what, _verdict(worst < HOLD_DEG, f"worst end-of-hold error {worst:.3g} deg, "
                                                      f"bound {HOLD_DEG} deg")))
    if scenario == "5.1":
        low = ls["signals.stiffness_ref"] <= np.min(ls["signals.stiffness_ref"]) + 1e-9
        ol, og = oscillation(ls, low), oscillation(g, low)
        out.append(("LS oscillates at low stiffness",
                    _verdict(ol > og, f"voltage sign changes at the lowest stiffness: LS {ol:.3g}/s, "
                                      f"GAHAM {og:.3g}/s")))
    if scenario == "5.2":
        rel = abs(rg - rl) / max(rg, rl)
        out.append(("both similar", _verdict(rel < SIMILAR, f"RMSE GAHAM {rg:.3g} deg, LS {rl:.3g} deg, "
                                                             f"differ by {100 * rel:.0f} %")))
    if scenario == "5.3":
        out.append(("GAHAM clearly better", _verdict(rg < CLEARLY * rl, f"RMSE GAHAM {rg:.3g} deg, "
                                                                        f"LS {rl:.3g} deg")))
        idx = ls["pid.active_index"]
        near = np.zeros(len(idx), bool)
        for i in np.flatnonzero(np.diff(idx) != 0):
            near[max(0, i - 40):i + 42] = True  # +-0.5 s around each LS switch
        if near.any() and (~near).any():
            on, off = oscillation(ls, near), oscillation(ls, ~near)
            out.append(("LS oscillates at switching points",
                        _verdict(on > off, f"LS voltage sign changes near switches {on:.3g}/s, "
                                           f"elsewhere {off:.3g}/s")))
        else:
            out.append(("LS oscillates at switching points", "not testable (no LS switch in the run)"))
    if scenario == "5.5":
        for name, res in (("GAHAM", g), ("LS", ls)):
            t, f, k = res.time, res["signals.F_dist"], res["signals.stiffness_ref"]
            starts = t[1:][np.diff(f) > 0]
            by_level = {}
            for ts in starts:
                w = (t >= ts) & (t < ts + 1.5)
                by_level.setdefault(float(k[w][0]), []).append(float(np.sqrt(np.mean(_err_deg(res)[w] ** 2))))
            levels = sorted(by_level)
            rms = [float(np.mean(by_level[s])) for s in levels]
            text = ", ".join(f"{s:g} N.m/rad: {r:.3g} deg" for s, r in zip(levels, rms))
            ok = len(rms) > 1 and all(a > b for a, b in zip(rms, rms[1:]))
            out.append((f"lower stiffness oscillates more ({name})",
                        _verdict(ok, f"RMS error in the 1.5 s after each pulse: {text}")))
    return out
