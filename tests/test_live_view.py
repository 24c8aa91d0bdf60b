"""The live view in a real headless Chromium: the page of a running
`cosim run --realtime --live` shows every recorded variable with its display
unit and values that change, grouped as the config's [[plot]] tables, with
the real-time figures; a closed browser loses no recorded row; the server's
and the master's memory stay within a window; `cosim view` shows a finished
run (values of its results.csv, every row again on zoom) and a sweep folder;
a port in use and a folder without results.csv are one clear error."""

import csv
import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from support.browser import chromium, close, plot_columns, plot_names, shown_values
from support.cosim_helpers import ROOT, cosim

PAPER = ROOT / "orchestration" / "configs" / "paper_5_1_gaham.toml"
URL = re.compile(r"http://127\.0\.0\.1:(\d+)/")


@pytest.fixture(scope="module")
def browser():
    pw, context, profile = chromium()
    yield context
    close(pw, context, profile)


def start(args, env=None, popen=None):
    """The real CLI in a subprocess; returns (process, url) once it printed its URL."""
    proc = subprocess.Popen([sys.executable, "-m", "orchestration.cli", *map(str, args)], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env={**os.environ, **(env or {})},
                            **(popen or {}))
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        m = URL.search(line)
        if m:
            return proc, m.group(0)
    proc.kill()
    raise AssertionError(f"no URL printed: {proc.stdout.read()} {proc.stderr.read()}")


def number(text):
    return float(text)


def wait_for(page, check, timeout=60):
    deadline = time.monotonic() + timeout
    while True:
        got = check()
        if got or time.monotonic() > deadline:
            return got
        page.wait_for_timeout(200)


def rss(pid):
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmRSS:"))


def children(pid):
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()
    return [int(p) for p in out]


RECORDED = ["signals.theta_ref", "signals.theta_ref_raw", "signals.stiffness_ref", "signals.F_dist", "pid.u",
            "pid.V1", "pid.V2", "pid.dV", "pid.P", "pid.I", "pid.D", "pid.N", "pid.active_index", "plant.theta",
            "plant.stiffness"]


def shown_time(page):
    return number(re.search(r"t = ([\d.]+) s", page.inner_text("#status")).group(1))


def check_running_page(page, url):
    """The page of a running --realtime run: every recorded variable in its display unit, the
    config's plot groups, values and time that move on, the real-time figures. -> first values."""
    page.goto(url)
    page.wait_for_selector("#latest tr[data-name='plant.theta']")
    first = wait_for(page, lambda: (v := shown_values(page)) and v["plant.theta"][0] != "-" and v)
    assert sorted(first) == sorted(RECORDED)
    assert first["plant.theta"][1] == "deg" and first["signals.theta_ref"][1] == "deg"  # display units
    assert first["plant.stiffness"][1] == "N.m/rad" and first["pid.V1"][1] == "V"
    for name, (value, _) in first.items():
        assert math.isfinite(number(value)), name
    # the plot groups are the config's [[plot]] tables (paper_5_1_gaham.toml and the loop it includes)
    plots = plot_names(page)
    assert any(n.startswith("plot-Position tracking") for n in plots), plots
    assert any(n.startswith("plot-Stiffness tracking") for n in plots), plots
    t_first = shown_time(page)

    # the values change, the time goes on, the plots grow as the run streams in
    def moved():
        v = shown_values(page)
        return shown_time(page) > t_first + 1.0 and v["signals.theta_ref"] != first["signals.theta_ref"] and v
    assert wait_for(page, moved), "the page did not change within 60 s"
    assert len(plot_columns(page, 0)["c0"]) > 10
    rt = page.inner_text("#realtime")
    assert re.search(r"lateness last [\d.]+ ms, p99 of the last \d+ steps [\d.]+ ms, max [\d.]+ ms", rt), rt
    assert re.search(r"overruns \d+ of \d+ steps", rt) and "missed HIL replies" in rt
    return first


def interrupt_and_check_every_row(proc, out, server):
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    metrics = json.loads((out / "metrics.json").read_text())
    with open(out / "results.csv") as f:
        rows = list(csv.reader(f))[2:]
    assert metrics["status"] == "interrupted" and len(rows) == metrics["steps"] + 1  # no row lost
    assert not os.path.exists(f"/proc/{server}")  # the server ended with the run


def start_paced_live_run(out):
    """5.1 paced in real time with its live page, a 3 s plot window: (process, url, [server pid])."""
    proc, url = start(["run", PAPER, "--realtime", "--live", "0", "--stop", "600", "--no-progress", "--out", out],
                      env={"VSA_LIVE_SHOWN_S": "3"})
    server = children(proc.pid)
    if len(server) != 1:
        proc.kill()
    assert len(server) == 1, "the live server is its own process"
    return proc, url, server


def test_the_page_of_a_running_realtime_run_shows_every_variable_changing(browser, tmp_path):
    """make test's version: a paced run, stopped by Ctrl-C as soon as its page has shown
    every variable moving; a 3 s plot window, so the page loads few points."""
    out = tmp_path / "run"
    proc, url, server = start_paced_live_run(out)
    try:
        check_running_page(browser.new_page(), url)
        interrupt_and_check_every_row(proc, out, server[0])
    finally:
        if proc.poll() is None:
            proc.kill()


# about 130 s of wall time on an idle 2-core host (a paced run, the browser attached for 10 s
# and more): too long for make test; run it with `pytest -m slow tests/test_live_view.py`
@pytest.mark.slow
def test_the_page_of_a_realtime_run_keeps_memory_in_a_window_and_a_closed_browser_loses_nothing(
        browser, tmp_path):
    out = tmp_path / "run"
    # a 3 s plot window: it wraps several times during the test, so memory must stay flat
    proc, url, server = start_paced_live_run(out)
    try:
        page = browser.new_page()
        check_running_page(page, url)
        mem0 = (rss(proc.pid), rss(server[0]), time.monotonic())
        # memory: over >= 10 s with the browser attached (the 3 s window wrapped) neither process grows
        # beyond a window: the server holds a ring and its plots' rollover, the master its recording
        page.wait_for_timeout(10_000)
        rows_now = number(re.search(r"(\d+) rows recorded", page.inner_text("#status")).group(1))
        grow_master, grow_server = rss(proc.pid) - mem0[0], rss(server[0]) - mem0[1]
        recorded_bytes = 16 * 8 * rows_now  # the recorder's rows (16 columns of float64), kept by design
        assert grow_server < 16e6, f"server grew {grow_server / 1e6:.1f} MB"
        assert grow_master < recorded_bytes + 8e6, f"master grew {grow_master / 1e6:.1f} MB"

        page.close()  # a closed browser: the run goes on, every row is still recorded
        time.sleep(2)
        interrupt_and_check_every_row(proc, out, server[0])
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("view") / "run"
    r = cosim("run", PAPER, "--stop", "120", "--out", out, "--no-progress")  # 10001 rows: decimated at first
    assert r.returncode == 0, r.stderr
    return out


def test_view_of_a_finished_run_shows_its_last_values_and_every_row_on_zoom(browser, finished_run):
    proc, url = start(["view", finished_run, "--port", "0"])
    try:
        page = browser.new_page()
        page.goto(url)
        page.wait_for_selector("#latest tr[data-name='plant.theta']")
        shown = shown_values(page)
        with open(finished_run / "results.csv") as f:
            rows = list(csv.reader(f))
        names, last = rows[0], rows[-1]
        assert sorted(shown) == sorted(names[1:])
        col = names.index("plant.theta")
        assert shown["plant.theta"] == (f"{np.degrees(float(last[col])):.6g}", "deg")  # rad shown in deg
        col = names.index("pid.V1")
        assert shown["pid.V1"] == (f"{float(last[col]):.6g}", "V")
        assert "completed" in page.inner_text("#status")
        times = np.array([float(r[0]) for r in rows[2:]])
        whole = plot_columns(page, 0)["c0"]
        assert whole[0] == times[0] and whole[-1] == times[-1] and len(whole) < len(times)
        page.wait_for_function("() => window.cosim.shownAt != null")  # the bench times the view by it
        assert 0 <= page.evaluate("() => Date.now() - window.cosim.shownAt") < 120_000

        # zoom in with the mouse wheel over the first plot: its source then holds every row of the span
        box = page.locator("canvas").first.bounding_box()
        page.mouse.move(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.5)
        for _ in range(3):
            page.mouse.wheel(0, -400)
            page.wait_for_timeout(150)

        def zoomed():
            c = plot_columns(page, 0)["c0"]
            return c if len(c) and c[-1] - c[0] < 0.5 * (times[-1] - times[0]) else None
        part = wait_for(page, zoomed, timeout=30)
        assert part, "zooming in did not load the span's rows"
        inside = times[(times >= part[1]) & (times <= part[-2])]
        assert len(inside) > 10 and np.array_equal(np.array(part[1:-1]), inside)  # every row, not a subset
    finally:
        proc.kill()
        proc.wait()


def test_view_decimates_a_long_run_for_display(tmp_path):
    """4,000 points per plot for a run of any length (the browser test above
    checks the full rows on zoom): here a 200,000-row results.csv."""
    from orchestration.live.view import FileData

    n = 200_000
    t = np.arange(n) * 0.012
    folder = tmp_path / "long"
    folder.mkdir()
    with open(folder / "results.csv", "w") as f:
        f.write("time,plant.theta\ns,rad\n")
        np.savetxt(f, np.column_stack([t, np.sin(t)]), fmt="%.17g", delimiter=",")
    data = FileData(folder, wait=True)
    shown = data.window(None, None, [0, 1])
    assert 2000 <= len(shown[0]) <= 4002
    assert shown[1].max() == np.sin(t).max() and shown[1].min() == np.sin(t).min()  # peaks are kept
    span = data.window(100.0, 110.0, [0, 1])
    assert np.array_equal(span[0][1:-1], t[(t >= 100.0) & (t <= 110.0)][: len(span[0]) - 2])


def test_view_maps_its_binary_copy_of_results_csv_and_drops_it_when_the_file_changes(tmp_path):
    from orchestration.live.view import CACHE, FileData, cached_columns

    folder = tmp_path / "run"
    folder.mkdir()

    def write(y):
        with open(folder / "results.csv", "w") as f:
            f.write("time,plant.theta,note\ns,rad,\n")
            f.writelines(f"{i * 0.012:.17g},{v:.17g},x\n" for i, v in enumerate(y))

    first = np.sin(np.arange(3000) * 0.01)
    write(first)
    FileData(folder, wait=True)
    assert (folder / CACHE).is_file()
    cached = cached_columns(folder / "results.csv", ["time", "plant.theta"])
    assert cached is not None and np.array_equal(cached["plant.theta"], first)
    again = FileData(folder, wait=True)
    assert np.array_equal(again.columns[1], first) and again.meta["names"] == ["plant.theta"]  # text column out
    changed = first[::-1].copy()
    write(changed)  # a new results.csv in the same folder: the copy of the old one is not used
    assert np.array_equal(FileData(folder, wait=True).columns[1], changed)


def test_view_of_a_sweep_folder_shows_its_table_and_plots(browser, tmp_path):
    import orchestration as co

    spec = tmp_path / "sweep.toml"
    spec.write_text(textwrap.dedent("""
        [set]
        "simulation.stop" = 0.6
        [grid]
        "signals.position_amplitude" = { values = [10, 30], unit = "deg" }
        """), encoding="utf-8")
    res = co.sweep(PAPER, spec, out=tmp_path / "sweep", workers=1, progress=False)
    proc, url = start(["view", res.out_dir, "--port", "0"])
    try:
        page = browser.new_page()
        page.goto(url)
        page.wait_for_selector("#sweep-table tr.run")
        assert "2 runs" in page.inner_text("#status")
        cells = page.eval_on_selector_all("#sweep-table tr.run", "rows => rows.map(r => r.textContent)")
        assert len(cells) == 2 and all("completed" in c for c in cells), cells
        pngs = sorted(p.name for p in res.out_dir.glob("*.png"))
        assert pngs and page.eval_on_selector_all("img", "imgs => imgs.map(i => i.alt)") == pngs
    finally:
        proc.kill()
        proc.wait()


def test_a_port_in_use_is_a_clear_error_before_the_run_starts(tmp_path, finished_run):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = cosim("run", PAPER, "--live", port, "--out", tmp_path / "never")
        assert r.returncode == 2
        assert f"--live: port {port} on 127.0.0.1 is in use" in r.stderr, r.stderr
        assert not (tmp_path / "never").exists()  # nothing ran
        r = cosim("view", finished_run, "--port", port)
        assert r.returncode == 2 and f"port {port} on 127.0.0.1 is in use" in r.stderr, r.stderr


def test_a_folder_without_results_csv_is_one_line_naming_it(tmp_path):
    (tmp_path / "metrics.json").write_text("{}")
    r = cosim("view", tmp_path, "--port", "0")
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "has no results.csv" in r.stderr, r.stderr


def decode(m):
    """One message of the live page's websocket (orchestration/live/tab.py) -> (header, columns)."""
    import struct

    n = struct.unpack("<I", m[:4])[0]
    head = json.loads(m[4:4 + n])
    start = 4 + n + (-(4 + n) % 8)
    return head, np.frombuffer(m[start:], dtype="<f8").reshape(len(head.get("cols", [])), head.get("n", 0))


async def answering_tab(ws, secs):
    """A tab that answers each update at once, for `secs`: (rows' times, receipt times)."""
    import json as json_

    times, updates = [], []
    t_end = time.monotonic() + secs
    while time.monotonic() < t_end:
        head, cols = decode(await ws.read_message())
        if "rows" in head:
            updates.append(time.monotonic())
            times.extend(cols[0] if len(cols) else [])
            await ws.write_message(json_.dumps({"ack": head["rows"]}))
    return np.array(times), np.array(updates)


def in_thread(coroutine_fn, timeout=60):
    """Run an asyncio coroutine in a thread of its own (the page tests' Playwright holds this thread's loop)."""
    import asyncio

    got = []
    worker = threading.Thread(target=lambda: got.append(asyncio.run(coroutine_fn())))
    worker.start()
    worker.join(timeout)
    return got[0]


def test_a_tab_gets_every_row_once_and_no_update_before_it_answers(tmp_path):
    """The websocket protocol without a browser (tornado's client): one tab that
    answers each update gets every recorded row exactly once, in order, and no
    more than 15 updates a second; one that never answers gets nothing after
    its first update for ACK_TIMEOUT_S (a slow page never builds up a queue)."""
    import asyncio

    from tornado.websocket import websocket_connect

    from orchestration.live.tab import ACK_TIMEOUT_S, UPDATE_S

    async def tabs(url, secs):
        fast = await websocket_connect(url.replace("http", "ws") + "data")
        slow = await websocket_connect(url.replace("http", "ws") + "data")
        slow_updates = 0

        async def never_answer():
            nonlocal slow_updates
            while True:
                head, _ = decode(await slow.read_message())
                slow_updates += "rows" in head

        quiet = asyncio.ensure_future(never_answer())
        times, updates = await answering_tab(fast, secs)
        quiet.cancel()
        return times, updates, slow_updates

    out = tmp_path / "run"
    proc, url = start(["run", PAPER, "--realtime", "--live", "0", "--stop", "600", "--no-progress", "--out", out],
                      env={"VSA_LIVE_SHOWN_S": "3"})
    try:
        times, updates, slow_updates = in_thread(lambda: tabs(url, min(4.0, ACK_TIMEOUT_S - 1)))
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    steps = np.diff(times)
    assert len(times) > 100 and np.allclose(steps, 0.012, atol=1e-9), "a row lost or sent twice"
    assert slow_updates == 1, f"a tab that never answered got {slow_updates} updates"
    span = updates[-1] - updates[0]
    assert (len(updates) - 1) <= span / UPDATE_S + 1, f"{len(updates)} updates in {span:.2f} s"


def test_idle_slot_is_the_first_moment_after_a_steps_work():
    """live_data.idle_slot against the rule written out here: deadlines t0 + k h,
    the loop busy for `work` after each, the server AFTER_WORK_S later (never
    later than h / 2 into the step)."""
    from orchestration.live.live_data import AFTER_WORK_S, idle_slot

    t0, h = 1000.25, 0.012
    for work, offset in ((0.0003, 0.0003 + AFTER_WORK_S), (0.004, 0.004 + AFTER_WORK_S), (0.011, h / 2),
                         (-1.0, AFTER_WORK_S)):
        slots = t0 + np.arange(-2, 200) * h + offset  # every candidate, in order
        for at in t0 + np.linspace(-0.01, 2.0, 1777):
            want = slots[np.searchsorted(slots, at - 1e-12)]
            assert idle_slot(at, t0, h, work) == pytest.approx(want, abs=1e-9), (work, at)


@pytest.mark.realtime
def test_the_server_sends_while_the_loop_sleeps(tmp_path):
    """Live updates leave the server in the loop's idle part of a step: the
    phase of their arrival in the 12 ms step (from the run's clock origin in the
    ring, found in the run's memory maps) gathers a few ms after the deadline.
    Unaligned it is uniform: concentration about 1 / sqrt(n), here < 0.2."""
    from tornado.websocket import websocket_connect

    from orchestration.live.ring import T0

    out = tmp_path / "run"
    proc, url = start(["run", PAPER, "--realtime", "--live", "0", "--stop", "600", "--no-progress", "--out", out])
    try:
        ring = None
        for _ in range(600):  # the run makes its ring once its FMUs are ready, after it printed the URL
            maps = (Path("/proc") / str(proc.pid) / "maps").read_text()
            ring = next((line.split()[-1] for line in maps.splitlines() if "cosim-live-" in line), None)
            if ring:
                break
            time.sleep(0.1)

        async def tab():
            ws = await websocket_connect(url.replace("http", "ws") + "data")
            return await answering_tab(ws, 5.0)

        _, updates = in_thread(tab)
        t0 = float(np.fromfile(ring, dtype=np.float64, count=T0 + 1)[T0])
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert "a browser drawing this page on this machine can make steps late" in err  # the default scheduling
    phase = 2 * np.pi * ((updates - t0) % 0.012) / 0.012
    concentration = abs(np.exp(1j * phase).mean())
    mean_ms = (np.angle(np.exp(1j * phase).mean()) % (2 * np.pi)) / (2 * np.pi) * 12
    assert len(updates) > 30 and t0 > 0
    assert concentration > 0.5, f"update phases spread over the step: concentration {concentration:.2f}"
    assert mean_ms < 8.0, f"updates arrive {mean_ms:.1f} ms into the step, not after its work"


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs 2 CPUs to keep the run on one")
def test_a_run_confined_to_a_cpu_gets_its_server_elsewhere(tmp_path):
    """`taskset -c N cosim run --live`: every thread of the live server runs on
    the other CPUs, none on the run's (a woken step waits for a CPU the server
    holds: README.md, "Cost to the loop")."""
    mine = min(os.sched_getaffinity(0))
    confine = {"preexec_fn": lambda: os.sched_setaffinity(0, {mine})}  # as taskset -c does
    proc, _ = start(["run", PAPER, "--realtime", "--live", "0", "--stop", "600", "--no-progress", "--out",
                     tmp_path / "run"], popen=confine)
    try:
        server = int(subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()[0])
        time.sleep(2)  # its threads have started
        threads = {int(t): os.sched_getaffinity(int(t)) for t in os.listdir(f"/proc/{server}/task")}
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    assert len(threads) >= 2 and all(mine not in cpus and cpus for cpus in threads.values()), threads


def test_the_scheduling_note_is_for_real_time_runs_at_the_default_scheduling():
    from orchestration.live.observer import scheduling_note

    assert "--rt-priority" in scheduling_note(True, 0)
    assert scheduling_note(True, 20) is None and scheduling_note(False, 0) is None
