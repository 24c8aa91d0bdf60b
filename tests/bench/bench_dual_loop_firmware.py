"""DualLoopController firmware benchmark (`make bench`; not collected by `make test`):
scenario 5.1 on the physical rig (rig_5_1.toml, 12 s, 1000 steps) with the controller on
its firmware in QEMU's mps2-an385 with -icount (instructions counted as in
bench_firmware.py). Goal: the step fits >= 5 times into the 12 ms sample at 84 MHz, judged
at 2 cycles per instruction; and the run equals the in-process one. Results: printed and
in results/bench/dual_loop_firmware.json."""
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

import orchestration as co
from support import qemu_firmware as qf
from test_hil_support import HIL_FMUS, ROOT, build_hil

WHY = qf.missing()
pytestmark = pytest.mark.skipif(WHY is not None, reason=f"firmware bench: {WHY}")
BUDGET_CYCLES = 0.012 * 84e6
CPI = 2.0
CONFIG = ROOT / "orchestration" / "configs" / "rig_5_1.toml"


def test_dual_loop_firmware_step_cost(goal):
    build_hil(ROOT / "c_src" / "models" / "DualLoopController", out=HIL_FMUS)
    ref = co.run(CONFIG, out=False, stop=12.0)
    with tempfile.TemporaryDirectory() as tmp:
        target = qf.QemuTarget(qf.build("DualLoopController", "qemu"), Path(tmp), machine="mps2-an385")
        try:
            cfg = qf.proxy_config(Path(tmp), CONFIG, "ctl", "DualLoopController", target.device)
            res = co.run(cfg, out=False, stop=12.0)
            stats = target.stats()
        finally:
            target.stop()
    assert res.status == "completed"
    mean, mx = qf.instructions(stats["step_mean"]), qf.instructions(stats["step_max"])
    margin = BUDGET_CYCLES / (mx * CPI)
    diff = float(np.max(np.abs(np.asarray(res["plant.theta"]) - np.asarray(ref["plant.theta"]))))
    out = {"steps": stats["steps"], "instr_mean": mean, "instr_max": mx, "margin": margin,
           "max_theta_difference_rad": diff}
    print(json.dumps(out, indent=1))
    path = ROOT / "results" / "bench"
    path.mkdir(parents=True, exist_ok=True)
    (path / "dual_loop_firmware.json").write_text(json.dumps(out, indent=1), encoding="utf-8")
    goal("DualLoopController firmware: 12 ms over its step at 2 cycles/instruction, 84 MHz", margin, 5.0,
         unit="x", higher_is_better=True, note=f"max {mx:.0f} instructions, mean {mean:.0f}")
    goal("DualLoopController firmware: theta against the in-process run", diff, 1e-9, unit="rad")
