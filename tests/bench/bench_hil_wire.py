"""HIL over a byte-paced serial line in real time (`make bench`; not collected
by `make test`): each controller's loop with the controller on its Linux
target, PIDScheduler on its firmware in QEMU, and the plant's proxy against
the plant's Linux target and the rig firmware in QEMU (Cortex-M3 and M7), with the
DualLoopController and with the paper's PIDScheduler in the master, the proxy and the target
joined by tests/support/paced_line.py at 115200 baud 8N1 (the AdaptiveController
also at 230400), paced by the master
at the paper's 12 ms for WIRE_STEPS steps (5,000: one minute per run), in
Gauss-Seidel and Jacobi order, with a deadline of one step, protocol version 4
(the default);
the master, the line's relay and the target (QEMU: its threads) at SCHED_FIFO 20
where that is permitted (VSA_BENCH_RT_PRIORITY, 0: the default scheduling).

Goals (the issue's): 0 missed replies and results bit-identical to the
in-process run; a step's wire time (all its exchanges) <= 8 ms at 115200.
Beside the missed replies, what each met (misses_in_host_stalls): a step
whose wire time alone exceeds the deadline, or a CPU of the host stopped
(support/host_stalls.py, a watcher on each CPU) for as long as the step's slack: a loop cannot
answer in time while its CPU is taken away.
Figures beside their goals in the bench summary; results/bench/hil_wire.json.
The short versions (300 steps) are in tests/test_hil_wire.py.
VSA_BENCH_WIRE_ONLY="AVSAPlant firmware" runs only the loops whose name holds it."""
import json
import os
import subprocess
import tempfile
from pathlib import Path

import orchestration as co
from orchestration.errors import CosimError
from orchestration.execution.rt_sched import fifo_permitted
from support import qemu_firmware as qf
from support.paced_line import PacedLine
from support.host_stalls import HostStalls
from support.orders import in_order
from test_hil_support import HIL_FMUS, ROOT, build_hil

WIRE_STEPS = int(os.environ.get("VSA_BENCH_WIRE_STEPS", "5000"))
ONLY = os.environ.get("VSA_BENCH_WIRE_ONLY", "")  # run only the loops whose name holds this


# the master, the line's relay and the target (QEMU: all its threads) at SCHED_FIFO, as a HIL host
# runs its loop; 0 (or not permitted) for the default scheduling. A guest that polls starves QEMU's
# I/O thread at that priority: the simulated rig sleeps until its sensor time (rig_sim.c)
PRIORITY = int(os.environ.get("VSA_BENCH_RT_PRIORITY", "20")) if fifo_permitted() else 0
CONFIGS = ROOT / "orchestration" / "configs"
GOAL_WIRE_MS = 8.0
BAUD = 115200
# (controller, config, its component, on QEMU's firmware: None, or the board, the line's baud)
LOOPS = [("PIDScheduler", "paper_5_1_gaham.toml", "pid", None, BAUD),
         ("AdaptiveController", "thesis_scalar_12ms.toml", "controller", None, BAUD),
         # its 15 moving values fit 8 ms at 115200 only in version 4, on the mean, with
         # ~11 ms steps at the start (c_src/hil/README.md): the same loop at the next rate
         ("AdaptiveController", "thesis_scalar_12ms.toml", "controller", None, 2 * BAUD),
         ("DualLoopController", "rig_5_1.toml", "ctl", None, BAUD),
         ("PIDScheduler", "paper_5_1_gaham.toml", "pid", "qemu", BAUD),
         ("AVSAPlant", "rig_5_1.toml", "plant", None, BAUD),  # the plant proxy, Linux target
         ("AVSAPlant", "rig_5_1.toml", "plant", "qemu", BAUD),  # and against the rig firmware
         # the same firmware on QEMU's Cortex-M7 with a double FPU: the simulated rig's
         # physics (the rig's hardware, free on a Due) takes a sixth of the M3's wall time
         ("AVSAPlant", "rig_5_1.toml", "plant", "qemu-m7", BAUD),
         # the paper's own arrangement: its PIDScheduler on the PC against the plant, in
         # Gauss-Seidel order two exchanges a step (c_src/hil/README.md, Limits): on the
         # plant's Linux target (the Hammerstein model) and on the rig firmware (the M7)
         ("AVSAPlant", "paper_5_1_gaham.toml", "plant", None, BAUD),
         ("AVSAPlant", "rig_5_1_gaham.toml", "plant", "qemu-m7", BAUD)]
# what a plant proxy's loop is named by beside the target (the DualLoopController's: nothing)
AGAINST = {"paper_5_1_gaham.toml": " against PIDScheduler (Hammerstein)",
           "rig_5_1_gaham.toml": " against PIDScheduler"}
MACHINES = {"qemu": "mps2-an385", "qemu-m7": "mps2-an500"}
# the AdaptiveController warns whenever its loop leaves its envelope, in ~300 characters (26 ms
# at 115200 baud): its target prints them and sends the status alone (c_src/hil/README.md;
# with 40 bytes of each, 15 of 5,000 Jacobi steps at 115200 missed, all of them warning steps)
TARGET_ARGS = {"AdaptiveController": ["--max-text", "0"]}


def loop_name(controller, config, component, firmware):
    """A loop's name in the bench summary: what runs on the target and where (its Linux
    target, or a firmware), and for a plant proxy, against which controller."""
    board = {None: "", "qemu": " firmware"}.get(firmware, f" firmware ({firmware})")
    return controller + board + (AGAINST.get(config, "") if component == "plant" else "")


def paced_run(tmp, controller, config, component, firmware, algorithm, baud, order=None,
              steps=WIRE_STEPS, tag=""):
    """The loop of config (a path) with component on its target through the paced line,
    in real time: (its result or None, the error, the host's stalls). order: the
    sequential algorithm's turns (support/orders.py)."""
    build_hil(ROOT / "c_src" / "models" / controller, out=HIL_FMUS)
    # a folder of its own: two loops may share a target, a board and a config's name
    work = Path(tempfile.mkdtemp(prefix=f"{controller}-{firmware}-{algorithm}-{baud}{tag}-"
                                 .replace(" ", "_"), dir=tmp))
    line = PacedLine(baud, work)
    fifo = ["--rt-priority", str(PRIORITY)] if PRIORITY else []
    if PRIORITY:
        subprocess.run(["chrt", "-f", "-p", str(PRIORITY), str(line.proc.pid)], check=True)
    if firmware:
        target = qf.QemuTarget(qf.build(controller, board=firmware), work / "qemu", serial=line.a,
                               icount=False, machine=MACHINES[firmware])
        if PRIORITY:
            subprocess.run(["chrt", "-a", "-f", "-p", str(PRIORITY), str(target.proc.pid)], check=True)
        target.wait_debug(f"hil-fw {controller}", timeout=30)
    else:
        exe = build_hil(ROOT / "c_src" / "models" / controller, out=HIL_FMUS)["target"]
        target = subprocess.Popen([str(exe), "--serial", line.a, "--baud", str(baud), *fifo,
                                   *TARGET_ARGS.get(controller, [])],
                                  stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        target.stdout.readline()
    cfg = in_order(qf.proxy_config(work, config, component, controller, line.b, baud=baud,
                                   deadline=0.012), algorithm, order)
    cfg.simulation.realtime = True
    cfg.simulation.realtime_priority = PRIORITY
    host = HostStalls(per_cpu=True, report=0.0005)
    try:
        res = co.run(cfg, out=work / "out", stop=steps * 0.012)
        error = None
    except CosimError as e:
        res, error = None, e.text()
    finally:
        host.stop()
        if firmware:
            target.stop()
        else:
            target.terminate()
            target.wait(timeout=5)
        line.stop()
    return res, error, host


def misses_in_host_stalls(rt, hil, host, baud):
    """What each missed reply met: step k's exchange runs between deadline k-1
    and the end of step k; its slack is one step less the step's wire time.
    A miss is the wire's when that slack is <= 0, the host's when one CPU of
    the host stopped (HostStalls, per CPU) for at least the slack in that time,
    in all, else 'other' (e.g. the emulator's own speed, or stalls of both CPUs
    that add up: cpus_stopped_ms). Beside it, how many misses came in the steps
    that had a stall at all, against how many such steps there were."""
    start, h = rt["start_s"], rt["step_s"]
    windows = [(start + (k - 1) * h, start + k * h + late)
               for k, late in enumerate(rt["lateness_per_step_s"], 1)]
    lost, lost_all = host.lost(windows), host.lost(windows, combine=sum)
    wire = hil["wire_bytes_per_step_list"]
    out = {"misses": [], "gaps": len(host.gaps()), "steal_s": rt.get("host_steal_s"),
           "steps_with_a_stall": sum(x > 0 for x in lost), "watchers_at_fifo_99": host.fifo,
           "misses_in_steps_with_a_stall": 0}
    for k, missed in enumerate(hil["missed_per_step"], 1):
        if missed:
            slack = h - wire[k - 1] * 10 / baud
            cause = "wire" if slack <= 0 else "host" if lost[k - 1] >= slack else "other"
            out["misses_in_steps_with_a_stall"] += missed * (lost[k - 1] > 0)
            out["misses"].append({"step": k, "missed": missed, "slack_ms": slack * 1e3,
                                  "cpu_stopped_ms": lost[k - 1] * 1e3,
                                  "cpus_stopped_ms": lost_all[k - 1] * 1e3, "cause": cause})
    for cause in ("wire", "host", "other"):
        out[f"by_the_{cause}"] = sum(m["missed"] for m in out["misses"] if m["cause"] == cause)
    return out


def judge(goal, name, ref, res, error, host, component, baud, steps):
    """The goals of one paced run against its in-process reference ref: it ran, its wire
    time per step, its missed replies (and what each met), its values; returns its figures."""
    r = {"error": error}
    if res is not None:
        rt = res.metrics["realtime"]
        hil = rt["hil"][component]
        diff = qf.differences(ref, res)
        wire = hil["wire_bytes_per_step"]
        r.update(missed_replies=hil["missed_replies"],
                 differing_values=int(sum(n for n, _ in diff.values())),
                 wire_ms_mean=wire["mean"] * 10 / (baud / 1000),
                 wire_ms_max=wire["max"] * 10 / (baud / 1000),
                 lateness_p99_ms=rt["lateness_s"]["p99"] * 1e3,
                 overruns=rt["overruns"], steps=rt["steps"],
                 host_stalls=misses_in_host_stalls(rt, hil, host, baud))
    r["scheduling"] = f"SCHED_FIFO {PRIORITY}" if PRIORITY else "default"
    print(f"HIL wire {name}: {r}")
    goal(f"HIL wire {name}: runs at {baud} baud, 12 ms, {steps} steps",
         int(error is None), 1, "", higher_is_better=True, note=(error or r["scheduling"])[-160:])
    if error is None:
        goal(f"HIL wire {name}: wire time per step at {baud} (mean; max "
             f"{r['wire_ms_max']:.1f})", r["wire_ms_mean"], GOAL_WIRE_MS, "ms")
        stalls = r["host_stalls"]
        goal(f"HIL wire {name}: missed replies", r["missed_replies"], 0,
             note=f"by the wire {stalls['by_the_wire']}, the host {stalls['by_the_host']}, "
                  f"other {stalls['by_the_other']}; "
                  f"{stalls['misses_in_steps_with_a_stall']} in the "
                  f"{stalls['steps_with_a_stall']} steps with a host stall; "
                  f"steal {stalls['steal_s'] or 0:.2f} s")
        goal(f"HIL wire {name}: values differing from in-process",
             r["differing_values"], 0)
    return r


def test_paced_line_at_the_papers_12_ms(goal):
    report = {}
    with tempfile.TemporaryDirectory() as tmp:
        for controller, config, component, firmware, baud in LOOPS:
            for algorithm in ("gauss-seidel", "jacobi"):
                name = (f"{loop_name(controller, config, component, firmware)} {algorithm}"
                        + (f" at {baud}" if baud != BAUD else ""))
                if ONLY not in name:
                    continue
                ref = co.run(in_order(CONFIGS / config, algorithm), out=False,
                             stop=WIRE_STEPS * 0.012)
                res, error, host = paced_run(tmp, controller, CONFIGS / config, component,
                                             firmware, algorithm, baud)
                report[name] = judge(goal, name, ref, res, error, host, component, baud,
                                     WIRE_STEPS)
    out = ROOT / "results" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    (out / "hil_wire.json").write_text(json.dumps(report, indent=2, default=str))
