"""An independent implementation of the physical AVSA rig (AVSAPlant model = physical,
c_src/models/AVSAPlant/README.md "Physical rig") in numpy, integrated by
scipy.integrate.solve_ivp between the mode-check times.

State [I1, I2, q1, q2, w1, w2, theta, omega]; motor voltages in the common frame
(CCW positive); theta CW positive.
"""
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

MODE_DT = 1e-3
WIND = (1, -1)  # the direction in which motor i winds its tendon


@dataclass
class RigParams:
    c: tuple = (0.4221, 210.2, -1.578e4, 3.906e6)
    r_pulley: float = 0.04
    r_link: float = 0.04
    r_lever: float = 0.09175
    R_a: float = 0.8
    L_a: float = 1e-3
    k_t: float = 1.6
    J_m: float = 0.01
    b_m: float = 0.05
    V_wind: tuple = (3.1, 2.83)
    V_pay: tuple = (2.57, 2.3)
    mu: tuple = (0.35, 0.0)
    J_l: float = 5e-4
    b_l: float = 0.1
    theta_lim: float = math.pi / 2
    k_stop: float = 500.0
    c_stop: float = 2.0
    stiffness_start: float = 5.0
    x_pre: float = field(init=False)

    def __post_init__(self):
        # both springs pre-deflected where 2 r_link^2 F'(x) = stiffness_start
        c0, c1, c2, c3 = self.c
        k = self.stiffness_start / (2 * self.r_link ** 2)
        roots = np.roots([3 * c3, 2 * c2, c1 - k])
        self.x_pre = float(max(r.real for r in roots if abs(r.imag) < 1e-12))


def spring(p, x):
    """(force, slope) of one spring: eq. 1 for x >= 0, its tangent below down to 0 N."""
    c0, c1, c2, c3 = p.c
    if x >= 0:
        return c0 + c1 * x + c2 * x * x + c3 * x ** 3, c1 + 2 * c2 * x + 3 * c3 * x * x
    f = c0 + c1 * x
    return (f, c1) if f > 0 else (0.0, 0.0)


def deflections(p, x):
    return (p.x_pre + p.r_pulley * x[2] + p.r_link * x[6],
            p.x_pre - p.r_pulley * x[3] - p.r_link * x[6])


def resist(p, i, s, tension):
    k = p.k_t / p.R_a
    if s == WIND[i]:
        return k * p.V_wind[i] + (1 + p.mu[i]) * p.r_pulley * tension
    return k * p.V_pay[i]


def rhs(p, e, F_dist, moving):
    def f(t, x):
        d = deflections(p, x)
        T = [spring(p, d[0])[0], spring(p, d[1])[0]]
        dx = np.zeros(8)
        for i in (0, 1):
            I, w = x[i], x[4 + i]
            dx[i] = (e[i] - p.R_a * I - p.k_t * w) / p.L_a
            if moving[i]:
                s = moving[i]
                dx[2 + i] = w
                dx[4 + i] = (p.k_t * I - p.b_m * w - s * resist(p, i, s, T[i])) / p.J_m
        th, om = x[6], x[7]
        stop = 0.0
        pen = th - p.theta_lim if th > p.theta_lim else (th + p.theta_lim if th < -p.theta_lim else 0.0)
        if pen:
            stop = -(p.k_stop * pen + p.c_stop * om)
            stop = min(stop, 0.0) if pen > 0 else max(stop, 0.0)
        dx[6] = om
        dx[7] = (p.r_link * (T[1] - T[0]) + p.r_lever * F_dist - p.b_l * om + stop) / p.J_l
        return dx
    return f


class Rig:
    def __init__(self, p=None, theta0=0.0):
        self.p = p or RigParams()
        q = -self.p.r_link * theta0 / self.p.r_pulley
        self.x = np.array([0, 0, q, q, 0, 0, theta0, 0.0])
        self.moving = [0, 0]
        self.t = 0.0

    def _modes(self):
        p, x = self.p, self.x
        th = x[6]
        switch = 1 if th >= p.theta_lim else (-1 if th <= -p.theta_lim else 0)
        d = deflections(p, x)
        for i in (0, 1):
            if self.moving[i] and x[4 + i] * self.moving[i] <= 0:
                self.moving[i] = 0
                x[4 + i] = 0.0
            if not self.moving[i]:
                D = p.k_t * x[i]
                s = int(np.sign(D))
                if s and abs(D) > resist(p, i, s, spring(p, d[i])[0]):
                    self.moving[i] = s
        return switch

    def step(self, e, F_dist, h):
        t_end = self.t + h
        ta = self.t
        while ta < t_end - 1e-12:
            tb = min((math.floor(ta / MODE_DT + 1e-6) + 1) * MODE_DT, t_end)
            if tb > t_end - 1e-12:
                tb = t_end
            switch = self._modes()
            ee = [max(v, 0.0) if switch > 0 else (min(v, 0.0) if switch < 0 else v) for v in e]
            sol = solve_ivp(rhs(self.p, ee, F_dist, list(self.moving)), (ta, tb), self.x,
                            method="DOP853", rtol=1e-11, atol=1e-13)
            self.x = sol.y[:, -1].copy()
            ta = tb
        self.t = t_end

    def outputs(self):
        d = deflections(self.p, self.x)
        (F1, k1), (F2, k2) = spring(self.p, d[0]), spring(self.p, d[1])
        th = self.x[6]
        return {"theta": th, "tendon_force1": F1, "tendon_force2": F2,
                "link_torque": self.p.r_link * (F2 - F1),
                "stiffness": self.p.r_link ** 2 * (k1 + k2),
                "current1": self.x[0], "current2": self.x[1],
                "motor_angle1": self.x[2], "motor_angle2": self.x[3],
                "limit_cw": th >= self.p.theta_lim, "limit_ccw": th <= -self.p.theta_lim}


def encoder(angle, ppr=1024):
    """An incremental encoder's reading: whole counts of 2 pi / ppr from the homing point,
    rounded towards minus infinity."""
    q = 2 * math.pi / ppr
    return q * math.floor(angle / q)


def driver_voltages(d1, d2, V_limit=12.0):
    """input_mode = drivers: the drivers' signed voltages, common frame, only saturated."""
    return [min(max(d1, -V_limit), V_limit), min(max(d2, -V_limit), V_limit)]


def common_voltages(V1, V2):
    """Both motors turn in the leading motor's direction (the higher voltage leads)."""
    sgn = 1.0 if V1 >= V2 else -1.0
    return [sgn * V1, sgn * V2]


def split(u, dV):
    """The section 3.2 rule: the leading motor gets |u|, the other |u| - dV."""
    return (u, u - dV) if u >= 0 else (abs(u) - dV, abs(u))
