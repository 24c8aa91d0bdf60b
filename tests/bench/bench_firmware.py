"""HIL firmware benchmark (`make bench`; not collected by `make test`): the
full closed loops through the firmware in QEMU's mps2-an385 with -icount
(one instruction per ns of virtual time, so the firmware's SysTick ticks count
instructions), for the goals of c_src/hil/README.md "Firmware":

1. PIDScheduler, scenario 5.1 (GAHAM, 40 s, 3334 steps): instructions per
   controller step; goal at 84 MHz: the 12 ms step with >= 10x margin, judged
   at 2 cycles per instruction (a Cortex-M3 running soft-float code from flash
   with 4 wait states stays below that); and the difference to the in-process run.
   Beside the STEP request alone, the whole step's work: under Gauss-Seidel the
   proxy asks for the outputs (an OUTPUTS request) before the STEP, and both
   compute (the firmware's period figures).
3. The rig firmware (AVSAPlant's interface over the rig's hardware, a simulated
   rig in QEMU), if this tree builds one: its step against the same 10x goal.
2. AdaptiveController, the thesis loop (scalar estimator, 5 s, 417 steps) at its
   defaults and with the options measured for a step that fits (looser
   tolerances, a lower gain; estimator_integrator = exact_linear, also for the FMU's
   default design; a Cortex-M7 with a double precision FPU in QEMU's
   mps2-an500): instructions per step, margin (goal >= 2x), and the accuracy
   cost: the difference to the in-process run at the defaults, and the tracking
   error of the loop itself.
The firmware prints its statistics every 100 steps: figures cover the steps up
to the last full hundred. Results: printed, in results/bench/firmware.json, and
beside their goals in the bench summary (a missed goal is reported there, not
failed)."""
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

import orchestration as co
from support import qemu_firmware as qf
from test_hil_support import HIL_FMUS, ROOT, build_hil

WHY = qf.missing()
pytestmark = pytest.mark.skipif(WHY is not None, reason=f"firmware bench: {WHY}")
CONFIGS = ROOT / "orchestration" / "configs"
BUDGET_CYCLES = 0.012 * 84e6
CPI = 2.0
# (board, parameters of the controller)
OPTIONS = [("qemu", {}),
           ("qemu", {"rtol": 1e-4, "atol": 1e-6}),
           ("qemu", {"gamma": 150.0, "rtol": 1e-4, "atol": 1e-6}),
           ("qemu-m7", {}),
           ("qemu", {"estimator_integrator": "exact_linear", "estimator_substeps": 4})]
# the FMU's default design on the Due with the option that fits (AdaptiveController README)
DUE_DEFAULT = (CONFIGS / "thesis_polynomial_12ms_one_step_ahead.toml",
               [{}, {"estimator_integrator": "exact_linear", "estimator_substeps": 2,
                     "predict_substeps": 2}])
MACHINES = {"qemu": "mps2-an385", "qemu-m7": "mps2-an500"}


def through_firmware(controller, config, component, overrides, workdir, board="qemu",
                     **link):
    build_hil(ROOT / "c_src" / "models" / controller, out=HIL_FMUS)
    target = qf.QemuTarget(qf.build(controller, board), workdir, machine=MACHINES[board])
    try:
        cfg = qf.proxy_config(workdir, config, component, controller, target.device, **link)
        result = co.run(cfg, out=False, overrides=overrides or None)
        stats = target.stats()
    finally:
        target.stop()
    assert result.status == "completed"
    step_mean, step_max = qf.instructions(stats["step_mean"]), qf.instructions(stats["step_max"])
    period_max = qf.instructions(stats.get("period_max", stats["step_max"]))
    return result, dict(steps=stats["steps"], instr_mean=step_mean, instr_max=step_max,
                        request_max=qf.instructions(stats["request_max"]),
                        ms_at_84mhz=step_max * CPI / 84e3,
                        margin=BUDGET_CYCLES / (step_max * CPI),
                        period_instr_mean=qf.instructions(stats.get("period_mean",
                                                                    stats["step_mean"])),
                        period_instr_max=period_max,
                        period_margin=BUDGET_CYCLES / (period_max * CPI))


def test_firmware_step_cost_and_accuracy(goal):
    report = {}
    with tempfile.TemporaryDirectory() as tmp:
        cfg = CONFIGS / "paper_5_1_gaham.toml"
        ref = co.run(cfg, out=False)
        swapped, pid = through_firmware("PIDScheduler", cfg, "pid", {}, Path(tmp) / "pid")
        diff = qf.differences(ref, swapped)
        pid["differing_columns"] = {k: v for k, v in diff.items() if v[0]}
        report["PIDScheduler"] = pid
        # pipelined (one exchange a step, the command one sample late): the STEP is all the
        # step's work; its in-process twin is the run with one sample of latency
        ref = co.run(CONFIGS / "paper_5_1_gaham_latency.toml", out=False)
        swapped, piped = through_firmware("PIDScheduler", cfg, "pid", {}, Path(tmp) / "piped",
                                          pipelined=True)
        piped["differing_columns"] = {}
        for name in ("plant.theta", "plant.stiffness", "signals.theta_ref"):
            a, b = np.asarray(ref[name], float), np.asarray(swapped[name], float)
            n = int(np.sum(a.view(np.uint64) != b.view(np.uint64)))
            if n:
                piped["differing_columns"][name] = (n, float(np.max(np.abs(a - b))))
        report["PIDScheduler pipelined"] = piped

        cfg = CONFIGS / "thesis_scalar_12ms.toml"
        ref = co.run(cfg, out=False)
        rows = []
        for i, (board, params) in enumerate(OPTIONS):
            over = {f"controller.{k}": v for k, v in params.items()}
            swapped, row = through_firmware("AdaptiveController", cfg, "controller", over,
                                            Path(tmp) / f"ac{i}", board)
            row.update(board=board, parameters=params)
            for name in ("controller.K_hat", "controller.tau", "plant.q"):
                row[f"max_abs_d_{name}"] = float(np.max(np.abs(
                    np.asarray(swapped[name]) - np.asarray(ref[name]))))
            row["rms_e"] = float(np.sqrt(np.mean(np.asarray(swapped["controller.e"]) ** 2)))
            rows.append(row)
        cfg, options = DUE_DEFAULT
        ref = co.run(cfg, out=False)
        for i, params in enumerate(options):
            over = {f"controller.{k}": v for k, v in params.items()}
            swapped, row = through_firmware("AdaptiveController", cfg, "controller", over,
                                            Path(tmp) / f"due{i}")
            row.update(board="qemu", parameters=dict(params, config=cfg.name))
            for name in ("controller.K_hat", "controller.tau", "plant.q"):
                row[f"max_abs_d_{name}"] = float(np.max(np.abs(
                    np.asarray(swapped[name]) - np.asarray(ref[name]))))
            row["rms_e"] = float(np.sqrt(np.mean(np.asarray(swapped["controller.e"]) ** 2)))
            rows.append(row)
        report["AdaptiveController"] = rows
    print(f"\nPIDScheduler 5.1: {pid['instr_mean']:.0f} instructions per step (max "
          f"{pid['instr_max']:.0f}, whole request {pid['request_max']:.0f}); at 84 MHz and "
          f"{CPI} cycles/instruction {pid['ms_at_84mhz']:.3f} ms of 12 ms: margin "
          f"{pid['margin']:.1f}x (goal >= 10x); with the OUTPUTS request before it "
          f"{pid['period_instr_mean']:.0f} (max {pid['period_instr_max']:.0f}): margin "
          f"{pid['period_margin']:.1f}x; differing columns {pid['differing_columns']}")
    print(f"PIDScheduler 5.1 pipelined: {piped['instr_mean']:.0f} instructions per step (max "
          f"{piped['instr_max']:.0f}): margin {piped['margin']:.1f}x (goal >= 10x); differing "
          f"columns {piped['differing_columns']}")
    for r in rows:
        fpu = r["board"] == "qemu-m7"  # judged at 480 MHz (e.g. an STM32H7), else the Due's 84
        mhz = 480.0 if fpu else 84.0
        r["ms_at_clock"] = r["instr_max"] * CPI / (mhz * 1e3)
        r["margin_at_clock"] = 12.0 / r["ms_at_clock"]
        print(f"AdaptiveController {r['board']} {r['parameters'] or 'defaults'}: "
              f"{r['instr_mean']:.0f} instructions per step (max {r['instr_max']:.0f}), "
              f"{r['ms_at_clock']:.2f} ms at {mhz:.0f} MHz: margin {r['margin_at_clock']:.2f}x "
              f"(goal >= 2x); vs in-process at the defaults: "
              f"K_hat {r['max_abs_d_controller.K_hat']:.2g}, tau {r['max_abs_d_controller.tau']:.2g}"
              f" N.m, q {r['max_abs_d_plant.q']:.2g} rad; rms e {r['rms_e']:.4g} rad")
    out = ROOT / "results" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    (out / "firmware.json").write_text(json.dumps(report, indent=2))
    # figures beside their goals in the bench summary (tests/bench/conftest.py)
    goal("firmware PIDScheduler 5.1: margin to 12 ms (worst step, 84 MHz, 2 cycles/instr)",
         pid["margin"], 10.0, "x", higher_is_better=True,
         note=f"{pid['instr_max']:.0f} instructions max")
    goal("firmware PIDScheduler 5.1: margin to 12 ms, OUTPUTS + STEP (worst step, 84 MHz)",
         pid["period_margin"], 10.0, "x", higher_is_better=True,
         note=f"{pid['period_instr_max']:.0f} instructions max")
    goal("firmware PIDScheduler 5.1: columns differing from in-process",
         len(pid["differing_columns"]), 0)
    goal("firmware PIDScheduler 5.1 pipelined: margin to 12 ms (worst step, 84 MHz)",
         piped["margin"], 10.0, "x", higher_is_better=True,
         note=f"{piped['instr_max']:.0f} instructions max; the first step with the master's "
              f"OUTPUTS request at the start {piped['period_instr_max']:.0f}")
    goal("firmware PIDScheduler 5.1 pipelined: columns differing from the latency run",
         len(piped["differing_columns"]), 0)
    for r in rows:
        label = "M7+FPU 480 MHz" if r["board"] == "qemu-m7" else "Due 84 MHz"
        goal(f"firmware AdaptiveController {label} {r['parameters'] or 'defaults'}: margin",
             r["margin_at_clock"], 2.0, "x", higher_is_better=True)


def rig_firmware():
    """The controller folder of the rig firmware, or None if this tree builds none
    (build_firmware.py's RIG_FIRMWARES)."""
    sys.path.insert(0, str(ROOT / "c_src" / "hil" / "firmware"))
    import build_firmware
    rigs = getattr(build_firmware, "RIG_FIRMWARES", None)
    return "AVSAPlant" if rigs and "AVSAPlant" in rigs else None


def test_rig_firmware_step_cost(goal):
    """The rig firmware's step in QEMU (the simulated rig behind its board layer) in
    scenario 5.1 with the physical plant: the same 12 ms budget and 10x goal."""
    rig = rig_firmware()
    if rig is None:
        pytest.skip("no rig firmware in this tree (build_firmware.RIG_FIRMWARES): no figure")
    cfg = CONFIGS / "paper_5_1_gaham.toml"
    with tempfile.TemporaryDirectory() as tmp:
        _, row = through_firmware(rig, cfg, "plant", {"plant.model": "physical"},
                                  Path(tmp) / "rig")
    print(f"\nrig firmware 5.1: {row['instr_mean']:.0f} instructions per step (max "
          f"{row['instr_max']:.0f}): margin {row['margin']:.1f}x (goal >= 10x)")
    goal("firmware rig (AVSAPlant) 5.1: margin to 12 ms (worst step, 84 MHz, 2 cycles/instr)",
         row["margin"], 10.0, "x", higher_is_better=True,
         note=f"{row['instr_max']:.0f} instructions max")
