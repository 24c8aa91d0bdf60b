"""Independent implementations of the paper's equations, for the AVSA plant tests.

Written from the paper (docs/sources.md: Table 1, eq. 4, eq. 5, eq. 10, eq. 21)
and from the decisions documented in c_src/models/AVSAPlant/README.md, not from
the C sources.
"""
import math

import numpy as np

DEG2RAD = math.pi / 180.0

# Table 1: rows a1 a2 a3 r1 r2 r3, columns dV = 1..5 V
TABLE1 = np.array([
    [-2.51, -2.22, -2.25, -2.03, -1.94],
    [2.17, 1.65, 1.67, 1.3, 1.17],
    [-0.655, -0.432, -0.423, -0.268, -0.234],
    [0.0122, 0.0101, 0.00934, 0.00471, 0.00497],
    [4.58e-5, 5.29e-4, 5.06e-4, 4.99e-4, 6.37e-4],
    [-0.00147, -8.67e-4, -4.89e-4, -2.65e-4, -1.95e-4],
])

# eq. 5: (numerator, denominator), highest power first
EQ5 = [
    ([-1.123, 286.2, -6.791e4], [1.0, 30.46, 5278.0, 69.71]),
    ([3.614, -789.1, -2.896e4], [1.0, 131.7, 3298.0, -197.7]),
    ([-6.343, -1.501, -0.9888], [1.0, 0.3916, 0.024, 9.344e-3]),
    ([-6.5, -3.805], [1.0, 0.1177, 7.663e-4]),
    ([-5.696, -2.66], [1.0, 0.1241, 3.707e-8]),
]

# eq. 4, highest power first
EQ4 = {"CW": [1.682e-5, -7.392e-4, 0.08132, -4.416e-4],
       "CCW": [3.199e-5, -3.313e-3, 0.199, 0.05393]}


def dv_from_stiffness(branch, S):
    return float(np.polyval(EQ4[branch], S))


def stiffness_from_dv(branch, dV):
    """The real root of eq. 4 = dV (the cubics are increasing: exactly one)."""
    c = list(EQ4[branch])
    c[3] -= dV
    roots = np.roots(c)
    real = roots[np.abs(roots.imag) < 1e-7 * max(1.0, np.max(np.abs(roots)))].real
    assert len(real) == 1, roots
    return float(real[0])


def voltages(u, dV):
    """The documented rule: the leading motor gets |u| (motor 1 for u >= 0), the other |u| - dV."""
    lead = abs(u)
    return (lead, lead - dV) if u >= 0 else (lead - dV, lead)


def effective_input(V1, V2, v_limit=12.0):
    V1 = min(max(V1, -v_limit), v_limit)
    V2 = min(max(V2, -v_limit), v_limit)
    return (V1, V1 - V2) if V1 >= V2 else (-V2, V2 - V1)


def pick(schedule, dV):
    """(index of the lower model 0..4, weight of the upper one)."""
    if schedule == "nearest":  # eq. 21
        bounds = [1.5, 2.5, 3.5, 4.5]
        return sum(dV >= b for b in bounds), 0.0
    if dV <= 1.0:
        return 0, 0.0
    if dV >= 5.0:
        return 4, 0.0
    f = math.floor(dV)
    return int(f) - 1, dV - f


class Hammerstein:
    """eq. (10), degrees and volts, with the README's inelastic stops."""

    def __init__(self, y0_deg=0.0, limit_deg=90.0, corrected=False):
        self.a = TABLE1[:3].T.copy()
        self.r = TABLE1[3:].T.copy()
        if corrected:
            self.a[:, 2] = -(1.0 + self.a[:, 0] + self.a[:, 1])
        self.limit = limit_deg
        self.rest(y0_deg)

    def rest(self, y):
        self.y1 = self.y2 = self.y3 = y
        self.at_stop = abs(y) >= self.limit

    def eq10(self, i, u):
        a1, a2, a3 = (float(x) for x in self.a[i])
        r1, r2, r3 = (float(x) for x in self.r[i])
        u2 = u * u
        u3 = u2 * u
        return -a1 * self.y1 - a2 * self.y2 - a3 * self.y3 + r1 * u + r2 * u2 + r3 * u3

    def step(self, u, dV, schedule="interpolate"):
        lo, w = pick(schedule, dV)
        y = self.eq10(lo, u)
        if w != 0.0:
            y = (1.0 - w) * y + w * self.eq10(lo + 1, u)
        if abs(y) >= self.limit:
            self.rest(math.copysign(self.limit, y))
        else:
            self.y3, self.y2, self.y1 = self.y2, self.y1, y
            self.at_stop = False
        return self.y1

    def theta(self, limit_rad):
        """The angle the FMU reports (no disturbance): degrees times pi/180, or the stop."""
        return math.copysign(limit_rad, self.y1) if self.at_stop else self.y1 * DEG2RAD
