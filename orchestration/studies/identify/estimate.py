"""The stiffness estimate from measured signals only: an identified map from the tendon
pre-deflections (motor encoders and link encoder) to the link stiffness.

Why this one (README "Stiffness estimate"): with the worms locked the tendon deflections
are x1 = x_pre + r_p q1 + r_l theta and x2 = x_pre - r_p q2 - r_l theta, and the stiffness
is r_l^2 (F'(x1) + F'(x2)); with eq. (1)'s cubic spring F' is a quadratic, so with
s1 = q1 + rho theta, s2 = -q2 - rho theta (rho = r_l / r_p, 1 on the paper's rig: all
pulleys 8 cm)

    S = k0 + k1 (s1 + s2) + k2 (s1^2 + s2^2)

exactly, whatever the pre-tension at homing, the motion or the load. The three k are
identified from the rig's own data: at rest (both motors at 0 V, the worms holding), the
tip is pushed and the load cell's torque over the encoder's deflection is the secant
stiffness, the mean of S over the push, which is linear in k0, k1, k2 (the mean of s^2
along the push from a to b is (a^2 + a b + b^2) / 3). Least squares over points at many
tensions and positions."""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import CosimError
from .experiments import CONFIGS, _run
from .excitation import TS, table
from .logs import read_csv

CONFIG = CONFIGS / "identify_drivers.toml"
R_LEVER = 0.09175        # m, where the push acts (the paper's link length)
RHO = 1.0                # r_link / r_pulley: the paper's pulleys are all 8 cm
ENCODER_PPR = 1024
COUNT = 2 * np.pi / ENCODER_PPR
DEFLECTION_DEG = 6.0     # one push: ~17 link encoder counts
S_RANGE = (5.0, 50.0)    # N.m/rad, the goal's range


def centred(reading):
    """An encoder reading moved to the middle of its count (it floors the angle)."""
    return np.asarray(reading, float) + 0.5 * COUNT


def pre_deflections(m1, m2, theta, rho=RHO):
    """(s1, s2) in rad of motor pulley from the encoder readings (rad)."""
    m1, m2, th = centred(m1), centred(m2), centred(theta)
    return m1 + rho * th, -m2 - rho * th


def evaluate(k, s1, s2):
    k0, k1, k2 = k
    return k0 + k1 * (s1 + s2) + k2 * (s1 ** 2 + s2 ** 2)


def estimate(k, m1, m2, theta, rho=RHO):
    """The stiffness estimate (N.m/rad) from the encoder readings (rad)."""
    return evaluate(k, *pre_deflections(m1, m2, theta, rho))


@dataclass
class Push:
    """One stiffness point: the rig at rest (a), then pushed at the tip (b)."""
    m1: float
    m2: float
    theta_a: float       # rad, link encoder before the push
    theta_b: float       # rad, pushed
    tau_a: float         # N.m, load cell
    tau_b: float
    force: float         # N
    S_true: float        # N.m/rad, the rig's own output at rest (for the report only)

    @property
    def S(self):
        return -(self.tau_b - self.tau_a) / (self.theta_b - self.theta_a)


def regressors(pushes, rho=RHO):
    """Rows [1, s1 + s2, mean(s1^2) + mean(s2^2)] over each push."""
    rows = []
    for p in pushes:
        a1, a2 = pre_deflections(p.m1, p.m2, p.theta_a, rho)
        b1, b2 = pre_deflections(p.m1, p.m2, p.theta_b, rho)
        sq = (a1 * a1 + a1 * b1 + b1 * b1 + a2 * a2 + a2 * b2 + b2 * b2) / 3.0
        rows.append([1.0, a1 + a2, sq])
    return np.array(rows)


def fit(pushes, rho=RHO):
    """(k0, k1, k2) by least squares on the pushes' secant stiffnesses, weighted by 1 / S
    so the residuals are relative errors."""
    if len(pushes) < 4:
        raise CosimError("stiffness estimate", f"only {len(pushes)} pushes: the map needs at least 4",
                         "measure more points")
    A = regressors(pushes, rho)
    y = np.array([p.S for p in pushes])
    w = 1.0 / np.maximum(np.abs(y), 1.0)
    k, *_ = np.linalg.lstsq(A * w[:, None], y * w, rcond=None)
    return tuple(float(x) for x in k)


def point_tables(wind_v, wind_s, move_v, move_s):
    """(drive1 table, drive2 table, time the rig is at rest) of one point: both motors wind
    (wind_v > 0) or pay out for wind_s, then turn together (move_v > 0: CCW) for move_s."""
    t1 = wind_s
    t2 = t1 + move_s
    times = [0.0, t1, t2]
    d1 = table(times, [wind_v, move_v, 0.0])
    d2 = table(times, [-wind_v, move_v, 0.0])
    return d1, d2, t2


def _window(cols, t0, t1):
    sel = (cols["time"] >= t0 - 1e-9) & (cols["time"] < t1 - 1e-9)
    return {k: v[sel] for k, v in cols.items()}


NEED = ("plant.motor_encoder1", "plant.motor_encoder2", "plant.theta_measured", "plant.link_torque")


def measure(state, force, out_dir, plant_sets=None):
    """One push at the state `state` = (wind_v, wind_s, move_v, move_s)."""
    d1, d2, t_rest = point_tables(*state)
    push = round((t_rest + 1.5) / TS) * TS
    sets = {"signals.position_table": d1, "signals.stiffness_table": d2,
            "signals.dist_amplitude": float(force), "signals.dist_start": push,
            "signals.dist_duration": 1.5, "signals.dist_period": 0.0,
            "simulation.stop": round((push + 1.5) / TS) * TS, **(plant_sets or {})}
    path = _run(CONFIG, out_dir, sets)
    names, _, data = read_csv(path)
    cols = dict(zip(names, data.T))
    for need in NEED:
        if need not in cols:
            raise CosimError(str(path), f"no column '{need}'", f"record it in {CONFIG.name}")
    a = _window(cols, push - 0.5, push)
    b = _window(cols, push + 1.0, push + 1.5)
    if np.ptp(a["plant.motor_encoder1"]) or np.ptp(a["plant.motor_encoder2"]):
        raise CosimError(str(path), "the motor encoders count while the rig should rest",
                         "lengthen the rest before the push")
    S_true = float(a["plant.stiffness"].mean()) if "plant.stiffness" in a else float("nan")
    return Push(a["plant.motor_encoder1"][-1], a["plant.motor_encoder2"][-1],
                float(np.median(a["plant.theta_measured"])), float(np.median(b["plant.theta_measured"])),
                float(a["plant.link_torque"].mean()), float(b["plant.link_torque"].mean()), force, S_true)


# the states: both motors wind for wind_s at 9 V (0 s: the homing tension), then the link is
# moved CW, not at all, or CCW at 7 V for 0.25 s
WIND_S = (0.0, 0.03, 0.06, 0.1, 0.14, 0.19, 0.25, 0.32, 0.4, 0.5, 0.62)
MOVES = ((-7.0, 0.25), (0.0, 0.0), (7.0, 0.25))


def states():
    return [(9.0, w, mv, ms) for w in WIND_S for mv, ms in MOVES]


def experiment(out_root, plant_sets=None, points=None):
    """Every push; each sized for DEFLECTION_DEG from the previous point's stiffness at the
    same winding (re-pushed, at most twice, when the deflection is off by more than 25 %)."""
    out_root = Path(out_root)
    pushes, guess = [], 5.0
    for n, st in enumerate(points or states()):
        force = max(guess, 2.0) * np.radians(DEFLECTION_DEG) / R_LEVER
        for _ in range(3):
            p = measure(st, force, out_root / "runs" / f"estimate_{n:02d}", plant_sets)
            ratio = np.degrees(p.theta_b - p.theta_a) / DEFLECTION_DEG
            if 0.75 <= ratio <= 1.25 or abs(p.theta_b - p.theta_a) < 1e-12:
                break
            force = force / ratio
        if abs(p.theta_b - p.theta_a) < COUNT / 2:
            raise CosimError(f"stiffness estimate, point {n}", "the link encoder saw no deflection",
                             "raise the push force")
        pushes.append(p)
        guess = p.S
    return pushes


def identified_range(k, pushes, rho=RHO):
    """The stiffness range the pushes covered (N.m/rad): outside it the map is extrapolated."""
    S = evaluate(k, *pre_deflections(np.array([p.m1 for p in pushes]), np.array([p.m2 for p in pushes]),
                                     np.array([p.theta_a for p in pushes]), rho))
    return float(S.min()), float(S.max())


def errors_at_rest(k, pushes, lo=S_RANGE[0], hi=S_RANGE[1]):
    """(S_true, S_estimate, relative error) at each push's rest state within [lo, hi]."""
    out = []
    for p in pushes:
        if lo <= p.S_true <= hi:
            S = float(estimate(k, p.m1, p.m2, p.theta_a))
            out.append((p.S_true, S, (S - p.S_true) / p.S_true))
    return out


def errors_moving(k, log_paths, lo=S_RANGE[0], hi=S_RANGE[1], min_speed=0.2):
    """Relative errors of the estimate against the rig's true stiffness over the samples
    of the logs where the link moves faster than min_speed rad/s, S_true in [lo, hi]."""
    errs = []
    for path in log_paths:
        names, _, data = read_csv(path)
        c = dict(zip(names, data.T))
        S_hat = estimate(k, c["plant.motor_encoder1"], c["plant.motor_encoder2"], c["plant.theta_measured"])
        speed = np.abs(np.gradient(c["plant.theta"], c["time"]))
        sel = (speed > min_speed) & (c["plant.stiffness"] >= lo) & (c["plant.stiffness"] <= hi)
        errs.append((S_hat[sel] - c["plant.stiffness"][sel]) / c["plant.stiffness"][sel])
    return np.concatenate(errs) if errs else np.array([])


def write_map(path, k, rng, rho=RHO):
    """The estimate's parameters as the controller reads them (one `name value` a line)."""
    Path(path).write_text(
        "# stiffness estimate identified by `cosim identify`: S = k0 + k1 (s1 + s2) + k2 (s1^2 + s2^2),\n"
        "# s1 = m1 + rho theta, s2 = -m2 - rho theta (encoder readings in rad, centred in their counts)\n"
        f"k0 {k[0]!r}\nk1 {k[1]!r}\nk2 {k[2]!r}\nrho {rho!r}\nS_min {rng[0]!r}\nS_max {rng[1]!r}\n",
        encoding="utf-8")


def read_map(path):
    """{name: value} of a stiffness_estimate.txt; every problem names the file and line."""
    out = {}
    for n, line in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), start=1):
        line = line.split("#")[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) != 2:
            raise CosimError(f"{path}:{n}", f"'{line}' is not 'name value'", "write one name and one number a line")
        try:
            out[parts[0]] = float(parts[1])
        except ValueError:
            raise CosimError(f"{path}:{n}", f"'{parts[1]}' is not a number", "write a number") from None
    missing = [m for m in ("k0", "k1", "k2", "rho", "S_min", "S_max") if m not in out]
    if missing:
        raise CosimError(str(path), f"missing {', '.join(missing)}", "write the file with `cosim identify`")
    return out


def moving_tables(seed, n=28, hold=0.144):
    """(drive1 table, drive2 table, stop) of a validation record with the link moving: a
    random common mode (4..8 V either way, alternating so the link stays inside the stops)
    and a random differential mode (-4..7 V), each held for `hold` seconds."""
    rng = np.random.default_rng(seed)
    c = rng.uniform(4.0, 8.0, n) * np.where(np.arange(n) // 3 % 2, 1.0, -1.0)
    d = rng.uniform(-4.0, 7.0, n)
    t = [round(k * hold, 3) for k in range(n + 1)]
    d1 = table(t, list(np.clip(c + d, -12, 12)) + [0.0])
    d2 = table(t, list(np.clip(c - d, -12, 12)) + [0.0])
    return d1, d2, round((n * hold + 0.5) / TS) * TS


def moving_runs(out_root, seeds=(1, 2, 3), plant_sets=None):
    """The validation records (paths) for errors_moving."""
    paths = []
    for s in seeds:
        d1, d2, stop = moving_tables(s)
        sets = {"signals.position_table": d1, "signals.stiffness_table": d2, "simulation.stop": stop,
                "signals.dist_enabled": False, **(plant_sets or {})}
        paths.append(_run(CONFIG, Path(out_root) / "runs" / f"estimate_moving{s}", sets))
    return paths
