"""Input signals of the identification experiments, as Signals table strings.

PRBS (section 3.2): the sign of u follows a maximum-length binary sequence; its magnitude
follows two more, choosing one of four levels. A binary +-A input cannot identify the
static part r1 u + r2 u^2 + r3 u^3 (u^3 = A^2 u and u^2 = A^2 are collinear with u and a
constant), so each bit's magnitude is one of four levels from just below the dead zone to
near 12 V. The bit sequence is chosen (by its register start state) so that a coarse
integrator estimate of the link keeps inside +-60 deg: the rig has no position control
while the PRBS runs, and a record that reaches a stop is useless (paper, Discussion)."""

import numpy as np
from scipy.signal import max_len_seq

TS = 0.012
BIT_SAMPLES = 12            # 144 ms per bit
N_BITS = 120                # at most; cut to what one Signals table string holds
TABLE_CHARS = 1000          # Signals takes strings shorter than 1024 bytes
V_MAX = 12.0
DEAD_ZONE_OFFSET = 2.45     # the rig's pay-out breakaway, about (README "Physical rig")
SPEED_PER_VOLT = 1.0 / 1.6  # rad/s per volt above the dead zone (1 / k_t)


def split(u, dV):
    """The scheduler's voltage rule: the leading motor |u|, the other |u| - dV."""
    u = np.asarray(u, dtype=float)
    V1 = np.where(u >= 0, u, np.abs(u) - dV)
    V2 = np.where(u >= 0, u - dV, np.abs(u))
    return V1, V2


def levels(dV):
    return np.minimum(np.array([dV + 1.5, dV + 3.0, dV + 4.5, dV + 6.0]), V_MAX)


def prbs_bits(dV, seed):
    """u per bit for one register start state `seed` (0 <= seed < 127 * 31)."""
    sign_state = (seed % 127) + 1
    mag_state = (seed // 127) % 31 + 1
    sgn = max_len_seq(7, state=[int(b) for b in np.binary_repr(sign_state, 7)], length=N_BITS)[0]
    m1 = max_len_seq(5, state=[int(b) for b in np.binary_repr(mag_state, 5)], length=N_BITS)[0]
    m2 = max_len_seq(6, state=[int(b) for b in np.binary_repr(mag_state + 1, 6)], length=N_BITS)[0]
    lv = levels(dV)[2 * m1 + m2]
    return np.where(sgn > 0, lv, -lv)


def predicted_excursion(u_bits, dV):
    """Largest |angle| (deg) of a coarse integrator estimate of the rig under the bits."""
    speed = np.sign(u_bits) * np.maximum(np.abs(u_bits) - dV - DEAD_ZONE_OFFSET, 0.0) * SPEED_PER_VOLT
    pos = np.cumsum(-speed * BIT_SAMPLES * TS)  # u > 0 turns the link CCW (negative)
    return float(np.degrees(np.abs(pos).max()))


def candidate_seeds(dV, limit_deg=60.0, count=6, n_bits=60):
    """Register states whose PRBS stays inside +-limit_deg by the coarse estimate, best
    first (at most `count`)."""
    scored = []
    for seed in range(0, 127 * 31, 7):
        exc = predicted_excursion(prbs_bits(dV, seed)[:n_bits], dV)
        if exc <= limit_deg:
            scored.append((exc, seed))
    scored.sort()
    return [s for _, s in scored[:count]]


def table(times, values):
    """A Signals table string with jumps: each value holds until the next time."""
    pts = []
    for k, (t, v) in enumerate(zip(times, values)):
        if k > 0:
            pts.append(f"{t:.5g} {values[k - 1]:.5g}")
        pts.append(f"{t:.5g} {v:.5g}")
    return ";".join(pts)


def compress(times, values):
    """Drop the points where the value does not change."""
    keep = [0] + [k for k in range(1, len(values)) if values[k] != values[k - 1]]
    return [times[k] for k in keep], [values[k] for k in keep]


def precondition(dV, legs=8, leg=0.3):
    """(times, u) of the lead-in before a PRBS: back and forth at dV so the tendon tension
    settles to what dV gives (it changes only while the motors turn), then 0.3 s at rest."""
    u_mag = min(dV + 5.0, V_MAX)
    t = [k * leg for k in range(legs)]
    u = [u_mag if k % 2 == 0 else -u_mag for k in range(legs)]
    return t, u, legs * leg + 0.3


def prbs_tables(dV, seed):
    """(V1 table, V2 table, PRBS start time, stop time) of one PRBS experiment: the
    preconditioning, as many PRBS bits as the table strings hold, both motors off at the end.
    The identification uses the record from the PRBS start on."""
    t_pre, u_pre, start = precondition(dV)
    u_all = prbs_bits(dV, seed)
    for n in range(len(u_all), 8, -1):
        u = np.asarray(u_all[:n])
        t_end = start + n * BIT_SAMPLES * TS
        t = t_pre + [start - 0.3] + [start + k * BIT_SAMPLES * TS for k in range(n)] + [t_end]
        V1p, V2p = split(np.array(u_pre), dV)
        V1, V2 = split(u, dV)
        a = table(*compress(t, list(V1p) + [0.0] + list(V1) + [0.0]))
        b = table(*compress(t, list(V2p) + [0.0] + list(V2) + [0.0]))
        if len(a) < TABLE_CHARS and len(b) < TABLE_CHARS:
            return a, b, start, round((t_end + 0.6) / TS) * TS
    raise ValueError("no PRBS fits a table string")


def stiffness_tables(dV, direction, legs=10, leg=0.3):
    """(V1 table, V2 table, motion end) for the stiffness experiment at dV: back and forth
    with legs of `leg` seconds so the tension settles, the last leg in `direction`
    (+1 CCW, -1 CW), then both motors off."""
    u_mag = min(dV + 5.0, V_MAX)
    signs = [direction if k % 2 == (legs % 2) else -direction for k in range(legs)] + [direction]
    # legs alternate and the extra last one keeps the direction (the one measured)
    t = [k * leg for k in range(len(signs))]
    V1, V2 = split(np.array(signs) * u_mag, dV)
    t_end = len(signs) * leg
    v1 = list(V1) + [0.0]
    v2 = list(V2) + [0.0]
    t = t + [t_end]
    return table(*compress(t, v1)), table(*compress(t, v2)), t_end
