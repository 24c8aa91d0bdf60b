"""Independent implementations of the paper's controller equations for the
PIDScheduler tests (numpy/scipy only, no project code)."""
import math

import numpy as np
from scipy.signal import lfilter

DEG = 180.0 / math.pi
TS = 0.012
TABLE3 = np.array([[-0.476, -0.544, 0.0115, 10.42], [-0.421, -0.421, 0.013, 7.5],
                   [-0.907, -0.961, -0.025, 21.75], [-0.905, -0.772, 0.0, 0.0],
                   [-0.96, -0.673, -0.04, 8.77]])
EQ4_CW = (1.682e-5, -7.392e-4, 0.08132, -4.416e-4)
EQ4_CCW = (3.199e-5, -3.313e-3, 0.199, 0.05393)


def eq23_tf(P, I, D, N, Ts=TS):
    """(b, a) in q^-1 of eq. (23): P + (I Ts/2)(1+q^-1)/(1-q^-1) + D N / (1 + (N Ts/2)(1+q^-1)/(1-q^-1))."""
    a_n = N * Ts / 2.0
    den_i = np.array([1.0, -1.0])
    den_d = np.array([1.0 + a_n, -(1.0 - a_n)])
    num = (P * np.convolve(den_i, den_d) + np.convolve(I * Ts / 2.0 * np.array([1.0, 1.0]), den_d)
           + np.convolve(D * N * np.array([1.0, -1.0]), den_i))
    return num, np.convolve(den_i, den_d)


def pid_lfilter(gains, e_deg, Ts=TS):
    b, a = eq23_tf(*gains, Ts=Ts)
    return lfilter(b, a, e_deg)


def one_pole(tau_or_pole_time, Ts=TS):
    """(b, a) of 1/(1 + tau s) with its pole matched at Ts and unit DC gain, no delay."""
    alpha = math.exp(-Ts / tau_or_pole_time)
    return np.array([1.0 - alpha]), np.array([1.0, -alpha])


def smooth(x, tau, Ts=TS):
    """eq. (25) as documented: starts at rest on x[0]."""
    b, a = one_pole(tau, Ts)
    return x[0] + lfilter(b, a, np.asarray(x) - x[0])


def eq4(S, cw):
    c = EQ4_CW if cw else EQ4_CCW
    return ((c[0] * S + c[1]) * S + c[2]) * S + c[3]


def eq21(dV):
    return 1 if dV < 1.5 else 2 if dV < 2.5 else 3 if dV < 3.5 else 4 if dV < 4.5 else 5


def bilinear(table, dV, A_r):
    """table (5, 9, k) on dV = 1..5, A_r = 10..90, clamped to the edges."""
    x = min(max(dV, 1.0), 5.0) - 1.0
    y = min(max(A_r, 10.0), 90.0) / 10.0 - 1.0
    i, j = min(int(x), 3), min(int(y), 7)
    wx, wy = x - i, y - j
    return ((1 - wx) * (1 - wy) * table[i, j] + (1 - wx) * wy * table[i, j + 1]
            + wx * (1 - wy) * table[i + 1, j] + wx * wy * table[i + 1, j + 1])


def write_table(path, table):
    lines = ["# test table"]
    for i in range(5):
        for j in range(9):
            lines.append(f"{i + 1} {10 * (j + 1)} " + " ".join(repr(float(v)) for v in table[i, j]))
    path.write_text("\n".join(lines) + "\n")
    return str(path)
