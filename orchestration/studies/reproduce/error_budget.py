"""Where a run's position error comes from: each sample is put in one class by
what happened just before it, and each class's share of the RMSE is
sqrt(sum of its squared errors / all samples), so the shares' squares add up
to RMSE^2.

Classes, later ones win where windows overlap:
  hold         nothing below happened (the loop holds or tracks a slow reference)
  S ramp       the stiffness reference moves (a ramp or sine)
  S step       within WINDOW of a stiffness jump (> 1 N.m/rad in one sample)
  ref jump     within WINDOW of a jump of the raw position reference
  start        the first WINDOW of the run (the link starts at rest on the reference
               with the controller's integral at 0, far from its holding voltage)
  disturbance  the external force acts
  after dist.  within AFTER_DIST of the force's end
"""

import numpy as np

WINDOW, AFTER_DIST = 1.5, 1.0  # s
CLASSES = ("hold", "S ramp", "S step", "ref jump", "start", "disturbance", "after dist.")


def classify(t, raw, S, F):
    cls = np.zeros(len(t), dtype=int)
    dS = np.abs(np.diff(S, prepend=S[0]))
    cls[dS > 1e-9] = 1

    def after(events, dur, c):
        for i in events:
            cls[(t >= t[i]) & (t < t[i] + dur)] = c

    after(np.nonzero(dS > 1.0)[0], WINDOW, 2)
    after(np.nonzero(np.diff(raw, prepend=raw[0]) != 0)[0], WINDOW, 3)
    cls[t < t[0] + WINDOW] = 4
    cls[F != 0] = 5
    after(np.nonzero((F[:-1] != 0) & (F[1:] == 0))[0] + 1, AFTER_DIST, 6)
    return cls


def budget(res, error_deg):
    """{class: (share of the time, RMSE share in deg, max |e| in deg)} of a run."""
    t = np.asarray(res.time)
    cls = classify(t, np.asarray(res["signals.theta_ref_raw"]), np.asarray(res["signals.stiffness_ref"]),
                   np.asarray(res["signals.F_dist"]))
    e = np.asarray(error_deg)
    out = {}
    for c, name in enumerate(CLASSES):
        m = cls == c
        if m.any():
            out[name] = (float(m.mean()), float(np.sqrt(np.sum(e[m] ** 2) / len(e))), float(np.abs(e[m]).max()))
    return out


def lines(runs, error_deg, keys):
    """A markdown table: one row per (scenario, loop) key of runs, RMSE share per class."""
    head = ["| run | RMSE | " + " | ".join(CLASSES) + " |", "|---|---|" + "---|" * len(CLASSES)]
    rows = []
    for key in keys:
        res = runs[key]
        e = error_deg(res)
        b = budget(res, e)
        cells = [f"{b[c][1]:.2f} (max {b[c][2]:.1f})" if c in b else "" for c in CLASSES]
        rows.append(f"| 5.{key[0]} {key[2]} | {np.sqrt(np.mean(e ** 2)):.2f} | " + " | ".join(cells) + " |")
    return head + rows
