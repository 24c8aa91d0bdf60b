"""HIL over a byte-paced serial line in real time (`make bench`; not collected
by `make test`): scenario 5.1 with PIDScheduler on its Linux target, the
proxy and the target joined by tests/support/paced_line.py, paced by the
master at the paper's 12 ms for WIRE_STEPS steps (5,000: one minute per run),
in Gauss-Seidel and Jacobi order, with a deadline of one step.

Goals (the issue's): at 115200 baud 8N1, 0 missed replies and results
bit-identical to the in-process run; a step's wire time (all its exchanges)
<= 8 ms. Protocol version 1 needs 32.6 ms (Gauss-Seidel) and 16.6 ms (Jacobi)
a step at 115200 (c_src/hil/README.md, "Wire time"): the proxy refuses such a
line at initialization, which is reported here with the baud rate it names;
the same runs at 921600 baud show the rest of the loop in real time.
Figures beside their goals in the bench summary; results/bench/hil_wire.json."""
import json
import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np

import orchestration as co
from orchestration.errors import CosimError
from support import qemu_firmware as qf
from support.paced_line import PacedLine
from test_hil_support import HIL_FMUS, ROOT, build_hil

WIRE_STEPS = int(os.environ.get("VSA_BENCH_WIRE_STEPS", "5000"))
CONFIG = ROOT / "orchestration" / "configs" / "paper_5_1_gaham.toml"
GOAL_WIRE_MS = 8.0


def paced_run(tmp, baud, algorithm):
    paths = build_hil(ROOT / "c_src" / "models" / "PIDScheduler", out=HIL_FMUS)
    (Path(tmp) / f"{baud}-{algorithm}").mkdir()
    line = PacedLine(baud, tmp)
    target = subprocess.Popen([str(paths["target"]), "--serial", line.a, "--baud", str(baud)],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    target.stdout.readline()
    over = {"simulation.algorithm": algorithm, "simulation.realtime": True}
    cfg = qf.proxy_config(Path(tmp) / f"{baud}-{algorithm}", CONFIG, "pid", "PIDScheduler", line.b,
                          baud=baud, deadline=0.012)

    try:
        res = co.run(cfg, out=Path(tmp) / f"out-{baud}-{algorithm}", stop=WIRE_STEPS * 0.012,
                     overrides=over)
        error = None
    except CosimError as e:
        res, error = None, e.text()
    finally:
        target.terminate()
        target.wait(timeout=5)
        stats = line.stop()
    return res, error, stats


def test_paced_line_at_the_papers_12_ms(goal):
    report = {}
    with tempfile.TemporaryDirectory() as tmp:
        for algorithm in ("gauss-seidel", "jacobi"):
            ref = co.run(CONFIG, out=False, stop=WIRE_STEPS * 0.012,
                         overrides={"simulation.algorithm": algorithm})
            row = {}
            for baud in (115200, 921600):
                res, error, stats = paced_run(tmp, baud, algorithm)
                r = row[baud] = {"refused_at_initialization": error}
                if res is not None:
                    rt = res.metrics["realtime"]
                    pid = rt["hil"]["pid"]
                    diff = qf.differences(ref, res)
                    r.update(missed_replies=pid["missed_replies"],
                             differing_values=int(sum(n for n, _ in diff.values())),
                             wire_bytes_per_step=pid["wire_bytes_per_step"],
                             wire_ms_per_step_at_115200=pid["wire_bytes_per_step"]["mean"] * 10 / 115.2,
                             lateness_p99_ms=rt["lateness_s"]["p99"] * 1e3,
                             overruns=rt["overruns"], steps=rt["steps"])
                print(f"{algorithm} at {baud} baud: {r}")
            report[algorithm] = row
            fast = row[921600]
            wire_ms = fast.get("wire_ms_per_step_at_115200", float("nan"))
            goal(f"HIL wire {algorithm}: wire time per step at 115200 (protocol 1)", wire_ms,
                 GOAL_WIRE_MS, "ms")
            slow = row[115200]
            goal(f"HIL wire {algorithm}: 115200 baud, 12 ms, {WIRE_STEPS} steps runs",
                 int(slow["refused_at_initialization"] is None), 1, "",
                 higher_is_better=True,
                 note=(slow["refused_at_initialization"] or "")[-160:])
            for baud in (115200, 921600):
                r = row[baud]
                if r["refused_at_initialization"] is None:
                    goal(f"HIL wire {algorithm} {baud} baud: missed replies", r["missed_replies"], 0)
                    goal(f"HIL wire {algorithm} {baud} baud: values differing from in-process",
                         r["differing_values"], 0)
    out = ROOT / "results" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    (out / "hil_wire.json").write_text(json.dumps(report, indent=2, default=str))
    assert all(np.isfinite(report[a][921600].get("wire_ms_per_step_at_115200", np.nan))
               for a in report), "the 921600 baud runs must complete"
