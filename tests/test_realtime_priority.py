"""Real-time scheduling of a `--realtime` run and of a Linux HIL target:
simulation.realtime_priority / --rt-priority N steps the run at SCHED_FIFO N
(restored after the run, reported in metrics.json), hil-target --rt-priority N
serves at it; without the right to (no root, no CAP_SYS_NICE: setpriv drops it)
both stop before anything runs with a message saying what to do."""
import os
import shutil
import subprocess
import sys

import pytest

import orchestration as co
from orchestration.config import load_config
from orchestration.errors import CosimError
from orchestration.execution.observers import Observer
from orchestration.execution.rt_sched import fifo_permitted
from orchestration.run import run_config
from test_hil_support import HIL_FMUS, ROOT, build_hil

PAPER = ROOT / "orchestration" / "configs" / "paper_5_1_gaham.toml"
SETPRIV = shutil.which("setpriv")
NO_NICE = [SETPRIV, "--bounding-set=-sys_nice", "--inh-caps=-sys_nice"] if SETPRIV else None


needs_fifo = pytest.mark.skipif(not fifo_permitted(), reason="SCHED_FIFO not permitted here: run as root "
                                "(CI does) or give python CAP_SYS_NICE")
needs_setpriv = pytest.mark.skipif(SETPRIV is None or os.geteuid() != 0,
                                   reason="needs root and setpriv (Debian package util-linux) to drop CAP_SYS_NICE")


def config(tmp_path, text):
    path = tmp_path / "rt.toml"
    path.write_text(f'include = "{PAPER}"\n[simulation]\nstop = 0.6\n' + text)
    return path


@pytest.mark.parametrize("value, why", [("100", "integer 0 to 99"), ("-1", "integer 0 to 99"),
                                        ("true", "integer 0 to 99"), ("2.5", "integer 0 to 99")])
def test_a_bad_priority_is_refused_naming_the_line(tmp_path, value, why):
    path = config(tmp_path, f"realtime = true\nrealtime_priority = {value}\n")
    with pytest.raises(CosimError) as e:
        load_config(path)
    assert f"{path}:5" in e.value.text() and why in e.value.text()


def test_a_priority_without_real_time_is_refused(tmp_path):
    path = config(tmp_path, "realtime_priority = 10\n")
    with pytest.raises(CosimError) as e:
        co.run(path, out=False)
    assert "real-time runs only" in e.value.text() and f"{path}:4" in e.value.text()


class PolicySeen(Observer):
    def __init__(self):
        self.seen = set()

    def start(self, master):
        def after_step(k, t):
            self.seen.add((os.sched_getscheduler(0), os.sched_getparam(0).sched_priority))
        self.after_step = after_step


@needs_fifo
def test_the_run_steps_at_sched_fifo_and_gives_it_back(tmp_path):
    before = os.sched_getscheduler(0)
    seen = PolicySeen()
    res = run_config(load_config(config(tmp_path, "realtime = true\nrealtime_priority = 7\n")),
                     out=False, observers=[seen])
    assert seen.seen == {(os.SCHED_FIFO, 7)}
    assert os.sched_getscheduler(0) == before
    assert res.metrics["realtime"]["scheduling"] == "SCHED_FIFO 7"
    res = co.run(config(tmp_path, "realtime = true\n"), out=False)
    assert res.metrics["realtime"]["scheduling"] == "default"


@needs_setpriv
def test_without_the_right_the_run_stops_before_it_starts_and_says_what_to_do(tmp_path):
    r = subprocess.run([*NO_NICE, sys.executable, "-m", "orchestration.cli", "run", str(PAPER), "--stop", "0.12",
                        "--realtime", "--rt-priority", "10", "--out", str(tmp_path / "out"), "--no-progress"],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert "--rt-priority: realtime_priority = 10: this process may not use SCHED_FIFO" in r.stderr
    assert "CAP_SYS_NICE" in r.stderr and "rtprio" in r.stderr
    csv = tmp_path / "out" / "results.csv"
    assert not csv.exists() or len(csv.read_text().splitlines()) <= 2  # nothing initialized, no step made


@needs_fifo
def test_the_linux_target_serves_at_sched_fifo():
    exe = build_hil(ROOT / "c_src" / "models" / "PIDScheduler", out=HIL_FMUS)["target"]
    p = subprocess.Popen([str(exe), "--udp", "0", "--rt-priority", "12"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        assert "interface" in p.stdout.readline()
        assert os.sched_getscheduler(p.pid) == os.SCHED_FIFO and os.sched_getparam(p.pid).sched_priority == 12
    finally:
        p.terminate()
        p.wait(timeout=5)


@needs_setpriv
def test_the_linux_target_without_the_right_stops_and_says_what_to_do():
    exe = build_hil(ROOT / "c_src" / "models" / "PIDScheduler", out=HIL_FMUS)["target"]
    r = subprocess.run([*NO_NICE, str(exe), "--udp", "0", "--rt-priority", "12"], capture_output=True,
                       text=True, timeout=10)
    assert r.returncode == 2 and "--rt-priority 12: Operation not permitted" in r.stderr, r.stderr
    assert "CAP_SYS_NICE" in r.stderr
