"""The two tuning costs, the search bounds and the feasibility test.

Both costs run the closed loop of pid_batch.c (the FMU's PID and the plant's
Hammerstein code) on a step of amplitude A_r through the Signals reference
filter (2nd order, tau = 0.25 s, as in the scenarios), 10 s at 12 ms.

literal  The paper's fitness (section 4.2): RMSE of the tracking error passed
         through eq. (24), G_LPF = 0.05 q^-1 / (1 - 0.95 q^-1). The filter hides
         fast voltage chatter (docs/sources.md): its optimum sits on the
         search bounds and often chatters at +-12 V. Reported, not shipped.
smooth   The shipped cost: RMSE of the unfiltered error (deg)
         + W_DU * RMS of the applied voltage increment u(k) - u(k-1) (deg per V)
         + W_SS * RMS error over the last second (steady state, deg).
         The increment term makes chatter expensive (a +-12 V limit cycle costs
         ~24 V per sample) while a smooth 0.5 s move costs ~0.1 V per sample.
         Its reference is one period of a square wave (0 -> A_r, 10 s, then
         -> -A_r, 10 s), as in the scenarios: the loop must also leave a held
         position, where the Hammerstein statics need a voltage on the "wrong"
         side of their dead zone; a single step from rest never tests that.
"""

import numpy as np

from . import batch

# (low, high) per gain, paper units. Signs as the paper found them (P, I, D
# negative: the Hammerstein statics are negative, CW positive); N >= 10 as in
# the paper, N <= 200 keeps the trapezoidal derivative pole
# (1 - N Ts/2)/(1 + N Ts/2) above -0.1 (no sample-rate ringing).
BOUNDS = {"P": (-10.0, 0.0), "I": (-10.0, 0.0), "D": (-1.0, 0.0), "N": (10.0, 200.0)}
W_DU = 10.0  # deg per V
W_SS = 2.0
SS_FEASIBLE = 1.0  # deg: RMS error over the last second above this = infeasible point
COSTS = ("robust", "smooth", "literal")  # robust: robust.py, the shipped one
REVERSAL = {"robust": True, "smooth": True, "literal": False}  # square period vs the paper's single step


def bounds_list():
    return [BOUNDS[k] for k in ("P", "I", "D", "N")]


def combine(kind, m):
    """Cost of metrics rows m (n, 6) from batch.evaluate."""
    if kind == "literal":
        return m[:, batch.PB_LITERAL]
    if kind == "smooth":
        return m[:, batch.PB_RMSE] + W_DU * m[:, batch.PB_DU_RMS] + W_SS * m[:, batch.PB_SS_ERR]
    raise ValueError(f"unknown cost '{kind}': use one of {', '.join(COSTS)}")


def feasible(m_row, A_r, limit_deg=90.0):
    """A point is feasible when the loop settles: small final error and the
    link not parked on a stop it was not asked to reach."""
    on_stop = m_row[batch.PB_OVERSHOOT] >= limit_deg - A_r - 1e-9 and A_r < limit_deg
    return bool(m_row[batch.PB_SS_ERR] <= SS_FEASIBLE and not on_stop)


def rise_time(t, r_final, theta):
    """10-90 % rise time of theta towards r_final (s), nan if never reached."""
    lo = np.nonzero(theta >= 0.1 * r_final)[0]
    hi = np.nonzero(theta >= 0.9 * r_final)[0]
    if len(lo) == 0 or len(hi) == 0:
        return float("nan")
    return float(t[hi[0]] - t[lo[0]])
