"""The thesis loop (Signals -> AdaptiveController -> FlexibleJoint) coupled in a
plain fmpy loop, as a new user or another importer would couple it, in three
orders:

- "same_instant": at t_k the controller gets the plant's and the trajectory's
  values of t_k, its torque goes to the plant, all FMUs step (the controller's
  output is computed from the measurement of the same instant);
- "jacobi": every output is read at t_k before any input is set, so the torque
  read at t_k was computed from the inputs of t_(k-1) (libcosim, most importers);
- "latency": as same_instant, but the measurement reaches the controller one
  communication step late (a rig's transport delay);
- "gs_controller_first": sequential Gauss-Seidel, the textbook fmpy loop: the
  controller gets the values of t_k and steps, then the plant integrates
  [t_k, t_k+1] with the torque the controller gives after its step;
- "gs_plant_first": sequential Gauss-Seidel the other way round: the plant
  integrates [t_k, t_k+1] with the controller's last torque, then the
  controller gets the plant's and the trajectory's values of t_k+1 and steps
  from t_k (its torque drives the plant's next step).

Used by the envelope sweep (envelope.py) and its tests; independent of the
co-simulation master on purpose."""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

FMUS = Path(__file__).resolve().parents[3] / "fmus"
MEAS = ["q", "qd", "theta", "thetad", "tau_e"]
YD = ["yd", "yd_d1", "yd_d2", "yd_d3", "yd_d4"]
ORDERS = ("same_instant", "jacobi", "latency")
SEQUENTIAL = ("gs_controller_first", "gs_plant_first")  # legal orders no FMI-consistent master uses
# the thesis experiment: true K = 30 + 2200 phi^2, x(0) = [0, 0, 0.1, 0, 0]
PLANT = dict(mode="single", K_c0=30.0, K_c1=0.0, K_c2=2200.0, K_c3=0.0, q0=0.0, qd0=0.0,
             theta0=0.1, thetad0=0.0, tau_e0=0.0)
CTRL_RECORD = ["tau", "K_hat", "e", "c0_hat", "c1_hat", "c2_hat"]
PLANT_RECORD = ["q", "phi", "K"]
_UNZIPPED = {}


class _Fmu:
    def __init__(self, name, instance):
        path = FMUS / f"{name}.fmu"
        if not path.is_file():
            raise FileNotFoundError(f"{path} is missing: run `make fmus` first")
        key = (path, path.stat().st_mtime)
        if key not in _UNZIPPED:
            _UNZIPPED[key] = extract(str(path))
        d = _UNZIPPED[key]
        self.md = read_model_description(d)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages = []
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=d,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=instance)
        # own logger per instance: the FMUs' warnings are kept with the result, not printed
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb
        self.slave.instantiate(callbacks=cb, loggingOn=False)

    def _log(self, env, name, status, category, message):
        self.messages.append((status, message.decode(errors="replace").replace("%%", "%")))

    def vr(self, name):
        return self.vars[name].valueReference

    def set_param(self, name, value):
        v = self.vars[name]
        if v.type == "Enumeration":
            if isinstance(value, str):
                items = [it.name for it in v.declaredType.items]
                value = items.index(value) + 1
            self.slave.setInteger([v.valueReference], [int(value)])
        elif v.type == "Integer":
            self.slave.setInteger([v.valueReference], [int(value)])
        elif v.type == "Boolean":
            self.slave.setBoolean([v.valueReference], [bool(value)])
        else:
            self.slave.setReal([v.valueReference], [float(value)])

    def start(self, params):
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for k, v in params.items():
            self.set_param(k, v)
        self.slave.exitInitializationMode()

    def close(self):
        try:
            self.slave.terminate()
        except FMICallException:
            pass
        self.slave.freeInstance()


@dataclass
class LoopResult:
    status: str                      # "ok", or "discard: <which FMU> at t = ..." when a step failed
    t: np.ndarray
    rec: dict = field(default_factory=dict)
    t_end: float = 0.0
    warnings: list = field(default_factory=list)   # (t, controller status flags) where they turned on
    messages: list = field(default_factory=list)   # (FMU, FMI status, text) the FMUs logged

    def __getitem__(self, k):
        return self.rec[k]


def _sequential_step(order, t, step, sig, pl, ct, tau, vr_meas_p, vr_yd_s, vr_in_c, vr_tau_c,
                     vr_tau_p):
    """One step of sequential Gauss-Seidel; the torque the controller gives after its
    step, or the text of the failed step."""
    def do(f, name):
        try:
            f.slave.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        except FMICallException as exc:
            return f"{name} step failed at t = {t:.3f} s ({exc})"

    def feed():
        ct.slave.setReal(vr_in_c, list(pl.slave.getReal(vr_meas_p)) + list(sig.slave.getReal(vr_yd_s)))

    if order == "gs_controller_first":  # its inputs are set already, with the values of t_k
        failed = do(ct, "AdaptiveController")
        if failed:
            return failed
        tau = ct.slave.getReal([vr_tau_c])[0]
        pl.slave.setReal([vr_tau_p], [tau])
        return do(pl, "FlexibleJoint") or do(sig, "Signals") or tau
    pl.slave.setReal([vr_tau_p], [tau])
    failed = do(pl, "FlexibleJoint") or do(sig, "Signals")
    if failed:
        return failed
    feed()
    return do(ct, "AdaptiveController") or ct.slave.getReal([vr_tau_c])[0]


def run_loop(amplitude, period, controller, step=0.012, stop=5.0, ramp=2.0, order="same_instant",
             plant=None, extra_record=(), trajectory=None):
    """Run the loop; never raises for a failed step: the result says where it stopped.
    trajectory: Signals parameters replacing the ramped sine (amplitude, period, ramp)."""
    if order not in ORDERS + SEQUENTIAL:
        raise ValueError(f"order {order!r}: one of {ORDERS + SEQUENTIAL}")
    sig = _Fmu("Signals", "signals")
    pl = _Fmu("FlexibleJoint", "plant")
    ct = _Fmu("AdaptiveController", "controller")
    try:
        sig.start(trajectory or dict(traj_kind="ramped_sine", traj_amplitude=amplitude,
                                     traj_period=period, traj_ramp=ramp))
        pl.start(dict(PLANT, **(plant or {})))
        ct.start(controller)
        flags = [f for f in ("tau_saturated", "adaptation_frozen", "envelope_warning", "fallback_active")
                 if f in ct.vars]
        rec_c = list(CTRL_RECORD) + [n for n in extra_record if n in ct.vars]
        vr_meas_p = [pl.vr(n) for n in MEAS]
        vr_meas_c = [ct.vr(n) for n in MEAS]
        vr_yd_s = [sig.vr(n) for n in YD]
        vr_yd_c = [ct.vr(n) for n in YD]
        vr_rec_c = [ct.vr(n) for n in rec_c]
        vr_rec_p = [pl.vr(n) for n in PLANT_RECORD]
        vr_flags = [ct.vr(n) for n in flags]
        vr_tau_c, vr_tau_p = ct.vr("tau"), pl.vr("tau")
        n = int(round(stop / step))
        rows, flag_rows, ts, status, on = [], [], [], "ok", set()
        warnings = []
        held = None  # the measurement one step late ("latency")
        sequential, tau = order in SEQUENTIAL, None

        def record(t, rc, yd0):
            rows.append(list(rc) + list(pl.slave.getReal(vr_rec_p)) + [yd0])
            ts.append(t)
            if flags:
                fv = ct.slave.getBoolean(vr_flags)
                flag_rows.append([bool(x) for x in fv])
                for name, val in zip(flags, fv):
                    if val and name not in on:
                        on.add(name)
                        warnings.append((t, name))
        if order == "gs_plant_first":  # the controller's first torque, from the values of t_0
            ct.slave.setReal(vr_meas_c + vr_yd_c, list(pl.slave.getReal(vr_meas_p)) +
                             list(sig.slave.getReal(vr_yd_s)))
            tau = ct.slave.getReal([vr_tau_c])[0]
        for k in range(n + 1):
            t = k * step
            if order == "gs_controller_first":  # the values of t_k, before anything is read
                ct.slave.setReal(vr_meas_c + vr_yd_c, list(pl.slave.getReal(vr_meas_p)) +
                                 list(sig.slave.getReal(vr_yd_s)))
            if sequential:
                record(t, ct.slave.getReal(vr_rec_c), sig.slave.getReal(vr_yd_s)[0])
                if k == n:
                    break
                status = _sequential_step(order, t, step, sig, pl, ct, tau, vr_meas_p, vr_yd_s,
                                          vr_meas_c + vr_yd_c, vr_tau_c, vr_tau_p)
                if isinstance(status, str):
                    break
                tau, status = status, "ok"
                continue
            meas = pl.slave.getReal(vr_meas_p)
            yd = sig.slave.getReal(vr_yd_s)
            if order == "jacobi":
                tau = ct.slave.getReal([vr_tau_c])[0]
                rc = ct.slave.getReal(vr_rec_c)
            if order == "latency":
                meas, held = (held if held is not None else meas), meas
            ct.slave.setReal(vr_meas_c + vr_yd_c, list(meas) + list(yd))
            if order != "jacobi":
                tau = ct.slave.getReal([vr_tau_c])[0]
                rc = ct.slave.getReal(vr_rec_c)
            record(t, rc, yd[0])
            if k == n:
                break
            pl.slave.setReal([vr_tau_p], [tau])
            for f, name in ((sig, "Signals"), (pl, "FlexibleJoint"), (ct, "AdaptiveController")):
                try:
                    f.slave.doStep(currentCommunicationPoint=t, communicationStepSize=step)
                except FMICallException as exc:
                    status = f"{name} step failed at t = {t:.3f} s ({exc})"
                    break
            if status != "ok":
                break
        arr = np.array(rows)
        names = rec_c + PLANT_RECORD + ["yd"]
        rec = {nm: arr[:, i] for i, nm in enumerate(names)}
        fl = np.array(flag_rows, dtype=bool).reshape(len(ts), len(flags))
        rec.update({nm: fl[:, i] for i, nm in enumerate(flags)})
        messages = [(f.md.modelName, st, text) for f in (sig, pl, ct) for st, text in f.messages]
        return LoopResult(status, np.array(ts), rec, ts[-1], warnings, messages)
    finally:
        for f in (ct, pl, sig):
            f.close()
