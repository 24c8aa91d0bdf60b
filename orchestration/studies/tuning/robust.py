"""The robust cost: every candidate gain set is scored on an uncertainty set of
loops, not on the one loop it will be tuned in.

Each member is one closed loop of pid_batch.c (the FMU's C code): a square
period 0 -> A_r -> -A_r through the reference filter, PLATEAU seconds per
plateau (the scenarios' square references hold 5 s), scored with the smooth
cost of cost.py (error RMSE + W_DU * RMS voltage increment + W_SS * error over
the last second of each plateau). The set spans what a user's loop changes:

  latency      none (Gauss-Seidel, the paper's loop), jacobi (the output a
               Jacobi master such as libcosim's reads: the controller answered
               the previous sample's inputs), one whole sample (pipelined HIL,
               delayed connection)
  plant        Table 1 as published, and integrator-corrected; a plant half way
               to the neighbouring dV's model (NEIGHBOUR_W: the model error of
               half a grid step; a whole step is in the verification set)
  reference    first- and second-order filters, tau = 0.25 s
  events       a stiffness step half way through each plateau; a 12 N force
               pulse on the lever for 0.4 s in the middle of each plateau

Combination (measured, see the PIDScheduler README "Robust tuning"): the mean
over the set, plus the margin penalty; mean + worst gave a higher RMSE in 5.1
under both algorithms (2.33/2.78 against 2.01/2.42 deg on an earlier set).

Identified models (`cosim tune --models FILE`) replace Table 1 in every
member; the integrator-corrected variant is then left out (an identified set
is taken as it is), and "pub" in a member's name means "the models as given".
Two more loops join the set there, "delay2": two samples of delay (a Jacobi
read plus a sample of lag the models lack: identified at dV >= 1 V, they do
not show the rig at its lowest stiffness, where the link lags its motors on
soft springs); without them GAHAM limit-cycled on the rig at 5 N.m/rad in
Jacobi order (+-8 deg at 4-5 Hz after a disturbance pulse). The margins are
taken at the models' holding and moving slopes (moving_margins.py).
An identified set is tuned with the whole neighbouring model and without the
force-pulse members (both are in its verification set): with the half-way
neighbour and the pulses, as on Table 1, the rig's retuned table missed its
margins at one point (dV = 3, A_r = 90, moving slope) and ended a 5.1 plateau
0.514 deg off on the rig, against 24 ms / 6 dB met everywhere and 0.465 deg
with the set used here.
"""

import numpy as np

from . import batch, cost

PLATEAU = 5.0  # s per plateau (834 samples for a whole square period)
W_DU = 1.0  # deg per V of RMS voltage increment (cost.py's smooth cost uses 10)
# With the static inverse the command crosses the dead zone (+-2.9 V at dV = 1) in one sample
# whenever the static output changes sign: the increments say little about smoothness there.
W_DU_INVERSE = 0.0
COMBINATIONS = ("mean+worst", "worst", "mean")


def neighbour(model):
    """The neighbouring dV model (dV = 2 for dV = 1, else dV - 1)."""
    return 1 if model == 0 else model - 1


NEIGHBOUR_W = 0.5  # how far the "nbr" members' plant sits towards the neighbouring dV model


def neighbour_plant(model, w=None):
    """make_spec kwargs of the plant a fraction w of the way to the neighbouring model."""
    w = NEIGHBOUR_W if w is None else w
    n = neighbour(model)
    if w >= 1.0:
        return dict(plant_model=n)
    lo = min(model, n)  # plant = (1 - w') model[lo] + w' model[lo + 1]
    return dict(plant_model=lo, plant_w=w if n > model else 1.0 - w)


def members(model, full=False, identified=False):
    """[(name, make_spec kwargs)] of the uncertainty set for one Table 1 column.
    full=False: the tuning's set (14 loops chosen so that every uncertainty
    appears with the latencies it interacts with; the first-order reference
    with one sample of latency on the point's own model was added after it
    limit-cycled at 10 N.m/rad in the sweep without it); full=True: all 24
    combinations, the 2 stiffness steps and the 2 force pulses (the
    verification after tuning, 28 loops)."""
    lat = [("gs", dict(latency="none")), ("jacobi", dict(latency="jacobi")),
           ("delay1", dict(latency="delay", delay=1.0))]
    if identified:  # moving_margins.py: an identified set's lowest stiffness lags more than its models
        lat.append(("delay2", dict(latency="delay", delay=2.0)))
    coef = [("pub", dict(corrected=False))] + ([] if identified else [("corr", dict(corrected=True))])
    plant = [("own", dict(plant_model=-1)), ("nbr", neighbour_plant(model, 1.0 if full or identified else None))]
    ref = [("ref2", dict(ref_order=2)), ("ref1", dict(ref_order=1))]
    out = []
    for ln, lk in lat:
        for cn, ck in coef:
            for pn, pk in plant:
                for rn, rk in ref:
                    keep = full or (pn == "own" and rn == "ref2") or (ln != "gs" and rn == "ref1" and
                                                                        cn == "pub")
                    if keep:
                        out.append((f"{ln}/{cn}/{pn}/{rn}", {**lk, **ck, **pk, **rk}))
    for ln, lk in lat[:2]:  # a stiffness step half way through each plateau
        out.append((f"{ln}/pub/step/ref2", {**lk, "corrected": False, "plant_before": neighbour(model)}))
    if DISTURBANCE and (full or not identified):
        for ln, lk in lat[:2]:  # the external force pulse of the disturbance scenario
            out.append((f"{ln}/pub/dist/ref2", {**lk, "corrected": False, "disturbance": True}))
    return out


# A force pulse in the middle of each plateau, as in the disturbance scenario: 12 N on the
# lever for 0.4 s; the springs deflect by r_lever F / S (12.6 deg at 5 N.m/rad, 1.3 deg at 50).
DISTURBANCE = True
# The PIDScheduler's integrator_preset the table is tuned for (it must match the FMU's);
# with a preset the evaluator gives the controller the plant's dV on both branches and
# through the stiffness step (pid_batch.c).
PRESET = "off"
# The PIDScheduler's inverse_statics default, so the table `make tune` writes and the studies
# that score the shipped FMU (the oracle, the reproduction report) use the same controller.
INVERSE = True
DIST_FORCE, DIST_DURATION, R_LEVER = 12.0, 0.4, 0.09175  # N, s, m (the AVSAPlant FMU's r_lever)


def disturbance_spec(model, A_r, anti_windup, plateau, coeffs, latency="none", delay=0.0, corrected=False,
                     inverse=False):
    """The square period of the other members with the force pulse half way through each
    plateau, the stiffness reference that gives this point's dV on each branch, in the batch
    evaluator's scenario mode."""
    square = batch.make_spec(model, A_r, anti_windup=anti_windup, reversal=True, duration=plateau, coeffs=coeffs)
    r = batch.trace(square, np.array([0.0, 0.0, 0.0, 1.0]))[1]
    t_in = (np.arange(len(r)) % (len(r) // 2)) * square.Ts
    pulse = (t_in >= plateau / 2) & (t_in < plateau / 2 + DIST_DURATION - 1e-9)
    return batch.make_scenario_spec(r, batch.stiffness_for_dv(r, model + 1), R_LEVER * DIST_FORCE * pulse,
                                    theta0=0.0, anti_windup=anti_windup, latency=latency, delay=delay,
                                    corrected=corrected, coeffs=coeffs, preset=PRESET, inverse=inverse)


def specs(model, A_r, anti_windup="clamping", full=False, plateau=PLATEAU, coeffs=None, inverse=False):
    """inverse: the controller's static inverse (the PIDScheduler's inverse_statics)."""
    out = []
    for name, kw in members(model, full, identified=coeffs is not None):
        if kw.pop("disturbance", False):
            out.append((name, disturbance_spec(model, A_r, anti_windup, plateau, coeffs, inverse=inverse, **kw)))
        else:
            out.append((name, batch.make_spec(model, A_r, anti_windup=anti_windup, reversal=True, duration=plateau,
                                              coeffs=coeffs, preset=PRESET, inverse=inverse, **kw)))
    return out


def scores(spec_list, gains):
    """(n_members, n_candidates) smooth costs and the (n_members, n, 6) metrics."""
    m = np.stack([batch.evaluate(s, gains) for _, s in spec_list])
    w_du = np.array([W_DU_INVERSE if s.inverse else W_DU for _, s in spec_list])[:, None]
    c = m[..., batch.PB_RMSE] + w_du * m[..., batch.PB_DU_RMS] + cost.W_SS * m[..., batch.PB_SS_ERR]
    return c, m


def combine(kind, c):
    """c: (n_members, n) -> (n,)."""
    if kind == "mean+worst":
        return c.mean(axis=0) + c.max(axis=0)
    if kind == "worst":
        return c.max(axis=0)
    if kind == "mean":
        return c.mean(axis=0)
    raise ValueError(f"unknown combination '{kind}': use one of {', '.join(COMBINATIONS)}")


# ---- the robust tuning's fitness --------------------------------------------

# (low, high) per gain, paper units; README.md "Robust tuning" gives the reasons.
#   P: one encoder count (0.35 deg) must not command more than ~1 V: |P| <= 3 V/deg.
#   I: a 1 deg error may ramp the command to the full 12 V in no less than 0.4 s
#      (a stiffness step moves the holding voltage by up to ~15 V, see README.md).
#   D: |D| <= 0.5 V s/deg, with N <= 200 1/s: the derivative's response to an
#      error jump of one count, D N / (1 + N Ts / 2) * 0.35 deg, stays below 16 V.
#   N: the trapezoidal derivative pole (1 - N Ts/2) / (1 + N Ts/2) stays above
#      -0.09 (no ringing at the sample rate) for N <= 200; N >= 1 1/s (a derivative
#      filter slower than that is an integrator in disguise).
BOUNDS = {"P": (-3.0, 0.0), "I": (-30.0, 0.0), "D": (-0.5, 0.0), "N": (1.0, 200.0)}
BOUND_REASONS = {"P": "one encoder count (0.35 deg) would command more than 1 V",
                 "I": "a 1 deg error would ramp the full 12 V in less than 0.4 s",
                 "D": "an error jump of one count would kick the derivative past 16 V",
                 "N": "the trapezoidal derivative pole would ring at the sample rate (N > 200) or "
                      "act as a second integrator (N < 1)"}
# With the static inverse the gains act on eq. 10's static output w (deg) instead of volts, and
# are positive (w raises the position). The largest static output 12 V gives is 2.4 deg at
# dV = 1 and 0.19 deg at dV = 5 (CW), so:
#   P: one encoder count (0.35 deg) must not command more than ~0.18 deg of w: P <= 0.5.
#   I: a 1 deg error may ramp w through dV = 1's whole range (2.4 deg) in no less than 0.5 s.
#   D: D <= 0.05 deg s/deg, with N <= 200 1/s: the kick of an error jump of one count,
#      D N / (1 + N Ts / 2) * 0.35 deg, stays below 1.6 deg of w.
#   N: as above.
BOUNDS_INVERSE = {"P": (0.0, 0.5), "I": (0.0, 5.0), "D": (0.0, 0.05), "N": (1.0, 200.0)}
BOUND_REASONS_INVERSE = {"P": "one encoder count (0.35 deg) would command more than 0.18 deg of static output",
                         "I": "a 1 deg error would ramp the static output through its range at dV = 1 "
                              "(2.4 deg) in less than 0.5 s",
                         "D": "an error jump of one count would kick the static output past 1.6 deg",
                         "N": BOUND_REASONS["N"]}
DM_GOAL = 0.024  # s, two samples
GM_GOAL_DB = 6.0
W_MARGIN = 20.0  # cost per missing sample of delay margin / per missing 6 dB


def bounds(inverse=False):
    return BOUNDS_INVERSE if inverse else BOUNDS


def bounds_list(inverse=False):
    return [bounds(inverse)[k] for k in ("P", "I", "D", "N")]


def inverse_op(model, A_r, corrected=False, coeffs=None):
    """Where the static-inverse loop is linearized: at the holding point, with the slope
    1 from w to eq. 10's static output (the inverse cancels the statics there and at any
    slope the link moves at); None where the point cannot be held."""
    from . import margins

    op = margins.operating_point(model, A_r, corrected, coeffs=coeffs)
    return None if op is None else (op[0], 1.0)


def margin_penalty(model, A_r, gains, coeffs=None, kinds=None, inverse=False):
    """W_MARGIN * (missing delay margin in samples + missing gain margin in units
    of 6 dB), worst of the published and corrected coefficients (a set where
    the point cannot be held is skipped); on identified models (coeffs) worst of
    the slopes `kinds` of moving_margins.py (default both); with the static
    inverse at slope 1 (inverse_op)."""
    from . import margins, moving_margins

    if coeffs is not None and not inverse:  # identified models: at the holding and the moving slope
        return moving_margins.penalty(model, A_r, gains, coeffs, DM_GOAL, GM_GOAL_DB, W_MARGIN, kinds)
    pen = np.zeros(len(np.atleast_2d(gains)))
    for corrected in (False, True) if coeffs is None else (False,):
        op = inverse_op(model, A_r, corrected, coeffs) if inverse else None
        if inverse and op is None:
            continue
        m = margins.margins(model, A_r, gains, corrected, coeffs, op=op)
        if m is None:
            continue
        dm = np.maximum(0.0, DM_GOAL - m["dm"]) / 0.012
        gm = np.maximum(0.0, GM_GOAL_DB - margins.margin_db(m)) / GM_GOAL_DB
        pen = np.maximum(pen, W_MARGIN * (dm + gm))
    return pen


def fitness(job):
    """x (4, S) -> (S,) for scipy's vectorized differential_evolution."""
    coeffs, inverse = job.get("coeffs"), job.get("inverse", False)
    sl = specs(job["model"], job["A_r"], job["anti_windup"], coeffs=coeffs, inverse=inverse)
    how = job.get("combination", "mean")

    def f(x):
        g = np.ascontiguousarray(x.T)
        return combine(how, scores(sl, g)[0]) + margin_penalty(job["model"], job["A_r"], g, coeffs,
                                                                job.get("margin_slopes"), inverse)
    return f


def describe(job, gains):
    """What the report needs about one tuned point: per-member metrics on the
    full set of 24 loops and the margins."""
    from . import margins

    g = np.asarray(gains, float)[None]
    coeffs, inverse = job.get("coeffs"), job.get("inverse", False)
    full = specs(job["model"], job["A_r"], job["anti_windup"], full=True, coeffs=coeffs, inverse=inverse)
    c, m = scores(full, g)
    names = [n for n, _ in full]
    worst = int(np.argmax(m[:, 0, batch.PB_RMSE]))
    out = {"members": {n: dict(zip(batch.METRIC_NAMES, map(float, m[i, 0]))) for i, n in enumerate(names)},
           "worst_member": names[worst], "worst_rmse": float(m[worst, 0, batch.PB_RMSE]),
           "worst_ss_err": float(m[:, 0, batch.PB_SS_ERR].max()),
           "gs_rmse": float(m[names.index("gs/pub/own/ref2"), 0, batch.PB_RMSE]),
           "jacobi_rmse": float(m[names.index("jacobi/pub/own/ref2"), 0, batch.PB_RMSE]),
           "margins": {}}
    if coeffs is not None and not inverse:
        from . import moving_margins

        out["margins"] = moving_margins.describe(job["model"], job["A_r"], gains, coeffs)
        return out
    for corrected in (False, True) if coeffs is None else (False,):
        op = inverse_op(job["model"], job["A_r"], corrected, coeffs) if inverse else None
        mm = None if inverse and op is None else margins.margins(job["model"], job["A_r"], g, corrected, coeffs,
                                                                 op=op)
        key = "corrected" if corrected else "published"
        out["margins"][key] = None if mm is None else {
            "u_star_V": float(mm["u_star"]), "slope_deg_per_V": float(mm["k"]),
            "gm_dB": float(margins.margin_db(mm)[0]), "dm_s": float(mm["dm"][0]),
            "stable": bool(mm["stable"][0])}
    return out


def on_bounds(gains, rel=1e-3, inverse=False):
    """Names of the gains that ended on a search bound (within rel of its width)."""
    out = []
    reasons = BOUND_REASONS_INVERSE if inverse else BOUND_REASONS
    for name, x in zip(("P", "I", "D", "N"), gains):
        lo, hi = bounds(inverse)[name]
        tol = rel * (hi - lo)
        if x <= lo + tol:
            out.append(f"{name} on its bound {lo:g} (beyond it {reasons[name]})")
        elif x >= hi - tol:
            out.append(f"{name} on its bound {hi:g} (beyond it {reasons[name]})")
    return out
