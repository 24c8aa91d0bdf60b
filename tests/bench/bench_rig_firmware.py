"""Rig firmware benchmark (`make bench`; not collected by `make test`): scenario 5.1 on
the physical rig (rig_5_1.toml, 12 s, 1000 steps) with the DualLoopController in the
master and the plant on the rig firmware (c_src/hil/rig) in QEMU's mps2-an385 with
-icount, its simulated rig the hardware. The simulation's time is left out of the
firmware's clock (rig_sim.c), so the counts are the firmware's own work: the STEP's
conversions (model_step and the outputs) and the whole request (decode, CRC, step,
encode). Goal: >= 10x in the 12 ms sample at 84 MHz, judged at 2 cycles per
instruction as bench_firmware.py does. Also the plant proxy's bytes on the wire per
step, in Gauss-Seidel and Jacobi order, and their time at 115200 baud 8N1 (goal 8 ms).
Results: printed and in results/bench/rig_firmware.json."""
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

import orchestration as co
from support import qemu_firmware as qf
from test_hil_support import HIL_FMUS, ROOT, build_hil

WHY = qf.missing()
pytestmark = pytest.mark.skipif(WHY is not None, reason=f"rig firmware bench: {WHY}")
BUDGET_CYCLES = 0.012 * 84e6
CPI = 2.0
CONFIG = ROOT / "orchestration" / "configs" / "rig_5_1.toml"
STOP = 12.0


def run(tmp, target, algorithm):
    cfg = Path(tmp) / f"rig_{algorithm}.toml"
    cfg.write_text(f'include = "{CONFIG}"\n[simulation]\nalgorithm = "{algorithm}"\n'
                   '[record]\nvariables = ["plant.theta", "plant.stiffness", "ctl.drive1", '
                   '"ctl.drive2", "signals.theta_ref", "signals.stiffness_ref", '
                   '"ctl.stiffness_estimate", "plant.wire_bytes_total", "plant.protocol_version"]\n'
                   f'[components.plant]\nfmu = "{HIL_FMUS / "AVSAPlantProxy.fmu"}"\n'
                   '[components.plant.parameters]\ntransport = "serial"\n'
                   f'device = "{target.device}"\ndeadline = 5.0\nsetup_timeout = 10.0\n')
    return co.run(cfg, out=False, stop=STOP)


def test_rig_firmware_step_cost(goal):
    build_hil(ROOT / "c_src" / "models" / "AVSAPlant", out=HIL_FMUS)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        target = qf.QemuTarget(qf.build("AVSAPlant", "qemu"), Path(tmp))
        try:
            res = {a: run(tmp, target, a) for a in ("gauss-seidel", "jacobi")}
            stats = target.stats()
        finally:
            (ROOT / "results" / "bench").mkdir(parents=True, exist_ok=True)
            (ROOT / "results" / "bench" / "rig_firmware_debug.txt").write_text(target.debug())
            target.stop()
    ref = {a: co.run(CONFIG, out=False, stop=STOP, overrides={"simulation.algorithm": a})
           for a in ("gauss-seidel", "jacobi")}
    for a, r in res.items():
        assert r.status == "completed"
        same = all(np.array_equal(np.asarray(r[n]).view(np.uint64),
                                  np.asarray(ref[a][n]).view(np.uint64))
                   for n in ("plant.theta", "plant.stiffness", "ctl.drive1", "ctl.drive2"))
        wire = np.asarray(r["plant.wire_bytes_total"])
        per_step = float(wire[-1] - wire[0]) / (len(wire) - 1)
        version = int(np.asarray(r["plant.protocol_version"])[-1])
        out[a] = {"bit_identical": same, "wire_bytes_per_step": per_step, "protocol_version": version,
                  "wire_ms_at_115200": per_step * 10 / 115200 * 1e3}
        goal(f"plant proxy on the rig firmware, {a}: bit-identical to in-process", 0.0 if same else 1.0,
             0.0, note="theta, stiffness, drive1, drive2")
        goal(f"plant proxy wire time per step at 115200 8N1, {a}", out[a]["wire_ms_at_115200"], 8.0,
             unit="ms", note=f"{per_step:.0f} bytes a step, protocol version {version}")
    step_mean, step_max = qf.instructions(stats["step_mean"]), qf.instructions(stats["step_max"])
    req_mean, req_max = qf.instructions(stats["request_mean"]), qf.instructions(stats["request_max"])
    out.update(steps=stats["steps"], step_instr_mean=step_mean, step_instr_max=step_max,
               request_instr_mean=req_mean, request_instr_max=req_max,
               step_margin=BUDGET_CYCLES / (step_max * CPI),
               request_margin=BUDGET_CYCLES / (req_max * CPI))
    print(json.dumps(out, indent=1))
    path = ROOT / "results" / "bench"
    path.mkdir(parents=True, exist_ok=True)
    (path / "rig_firmware.json").write_text(json.dumps(out, indent=1), encoding="utf-8")
    goal("rig firmware: 12 ms over its step at 2 cycles/instruction, 84 MHz", out["step_margin"], 10.0,
         unit="x", higher_is_better=True, note=f"max {step_max:.0f} instructions, mean {step_mean:.0f}")
    goal("rig firmware: 12 ms over a whole STEP request (frames, CRC, step)", out["request_margin"],
         10.0, unit="x", higher_is_better=True,
         note=f"max {req_max:.0f} instructions, mean {req_mean:.0f}")
