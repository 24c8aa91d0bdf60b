"""An independent implementation of the DualLoopController's sample
(c_src/models/DualLoopController/README.md) in plain Python: the stiffness estimate from
the encoders, the two loops (position on the common mode, stiffness on the differential
mode of the two motors) and the breakaway inverse that turns wanted motor speeds into the
drivers' signed voltages."""
import math
from dataclasses import dataclass

STATUS_OK, STATUS_REF_SATURATED, STATUS_ESTIMATE_OUTSIDE = 0, 1, 2


@dataclass
class Params:
    k0: float = 5.0
    k1: float = 16.0
    k2: float = 30.0
    rho: float = 1.0
    S_min: float = 3.0          # identified range of the estimate
    S_max: float = 60.0
    S_ref_min: float = 5.0      # what the rig is asked for at most
    S_ref_max: float = 50.0
    K_theta: float = 15.0       # 1/s, position loop
    K_sigma: float = 15.0       # 1/s, stiffness loop (on the pre-deflection sum)
    feedforward: float = 1.0    # of the reference's rate, 0..1
    kv: float = 1.625           # V per rad/s of motor speed
    B_pay1: float = 2.57
    B_pay2: float = 2.3
    B_wind1: float = 3.1        # V at zero tension
    B_wind2: float = 2.83
    G_wind1: float = 0.0        # V per N.m/rad of estimated stiffness
    G_wind2: float = 0.0
    band_theta: float = 1.0     # counts of the link encoder
    band_sigma: float = 1.0     # counts of the motor encoders
    w_min: float = 0.03         # rad/s: slower wanted speeds leave the motor locked
    w_reverse: float = 0.2      # rad/s: least demand against a motor's last direction
    V_limit: float = 12.0
    ppr: int = 1024
    motor_ppr: int = 1024
    Ts: float = 0.012


def _dead_zone(x, band):
    """0 inside +-band, x -+ band beyond it."""
    return 0.0 if abs(x) <= band else x - math.copysign(band, x)


class Controller:
    def __init__(self, p=None):
        self.p = p or Params()
        self.theta_ref_prev = None
        self.last = [0, 0]
        self._last_next = [0, 0]

    def _sigma_at(self, S):
        """The pre-deflection sum s1 + s2 at balance (s1 = s2) that the map gives S."""
        p = self.p
        # k0 + k1 x + k2 x^2 / 2 = S
        a, b, c = p.k2 / 2, p.k1, p.k0 - S
        return (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)

    def estimate(self, m1, m2, theta):
        p = self.p
        h, hm = math.pi / p.ppr, math.pi / p.motor_ppr
        th = theta + h
        s1 = m1 + hm + p.rho * th
        s2 = -(m2 + hm) - p.rho * th
        if p.k2 > 0:  # a tendon going slack: its share stays at the map's least
            vertex = -p.k1 / (2 * p.k2)
            s1, s2 = max(s1, vertex), max(s2, vertex)
        return p.k0 + p.k1 * (s1 + s2) + p.k2 * (s1 * s1 + s2 * s2)

    def _volts(self, w, i, wind_dir, S_hat):
        """The voltage that turns motor i at w rad/s (common frame), past its breakaway."""
        p = self.p
        if abs(w) < p.w_min:
            return 0.0
        s = 1.0 if w > 0 else -1.0
        if s == -self.last[i] and abs(w) < p.w_reverse:
            return 0.0
        if s == wind_dir:
            B = (p.B_wind1 + p.G_wind1 * S_hat) if i == 0 else (p.B_wind2 + p.G_wind2 * S_hat)
        else:
            B = p.B_pay1 if i == 0 else p.B_pay2
        return s * min(B + p.kv * abs(w), p.V_limit)

    def sample(self, theta_ref, S_ref, theta, m1, m2):
        """One sample: (drive1, drive2, S_hat, status)."""
        p = self.p
        status = STATUS_OK
        S_hat = self.estimate(m1, m2, theta)
        if not (p.S_min <= S_hat <= p.S_max):
            status |= STATUS_ESTIMATE_OUTSIDE
        S_r = min(max(S_ref, p.S_ref_min), p.S_ref_max)
        if S_r != S_ref:
            status |= STATUS_REF_SATURATED
        S_use = min(max(S_hat, p.S_min), p.S_max)
        # stiffness loop: the error in pre-deflection units (the map's slope at balance)
        sig = self._sigma_at(S_use)
        slope = p.k1 + p.k2 * sig
        e_sig = (S_r - S_use) / slope
        count_m = 2 * math.pi / p.motor_ppr
        w_d = 0.5 * p.K_sigma * _dead_zone(e_sig, p.band_sigma * count_m)
        # position loop: theta CW positive, both motors CCW (+) turn the link CCW (-)
        count = 2 * math.pi / p.ppr
        e_th = theta_ref - (theta + count / 2)
        rate = 0.0 if self.theta_ref_prev is None else (theta_ref - self.theta_ref_prev) / p.Ts
        w_c = -p.rho * (p.K_theta * _dead_zone(e_th, p.band_theta * count) + p.feedforward * rate)
        # the position keeps its share: w_d cut to what both motors can add at V_limit
        caps = [max((p.V_limit - max(bw + g * S_use, bp)) / p.kv, 0.0)
                for bw, g, bp in ((p.B_wind1, p.G_wind1, p.B_pay1), (p.B_wind2, p.G_wind2, p.B_pay2))]
        lo, hi = max(-caps[0] - w_c, w_c - caps[1]), min(caps[0] - w_c, w_c + caps[1])
        w_d = 0.0 if lo > hi else min(max(w_d, lo), hi)
        d1 = self._volts(w_c + w_d, 0, +1, S_use)
        d2 = self._volts(w_c - w_d, 1, -1, S_use)
        self._last_next = [int(math.copysign(1, d)) if d != 0 else self.last[k] for k, d in enumerate((d1, d2))]
        return d1, d2, S_hat, status

    def update(self, theta_ref):
        """After a sample: the state it leaves (the previous reference)."""
        self.theta_ref_prev = theta_ref
        self.last = list(self._last_next)
