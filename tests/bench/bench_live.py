"""Live view benchmark (`make bench`; not collected by `make test`).

1. Cost to the step loop: scenario 5.1 as `cosim run --realtime` at 12 ms
   for STEPS steps, PAIRS times without the live view and with `--live` and
   a headless Chromium on the page (the server in its own process, as
   shipped), interleaved (none, live, live, none, ...) so that a change of
   the host's load falls on both; then once with the same server in a
   thread of the run's process (VSA_LIVE_IN_PROCESS=1, the design measured
   and not taken). Goal: the median over the pairs of the added p99
   lateness (metrics.json) is at most 0.2 ms. Where the kernel runs
   scheduler autogroups, the pairs again with the browser's autogroups at
   nice 19 (the live README's advice to a user); where SCHED_FIFO is
   permitted, again with `--rt-priority 20` on both sides; with 2
   CPUs or more, again with each run confined to one CPU (as `taskset -c`;
   its live server takes the others) and the browser on the others. Then the
   stepping thread's wake-ups traced in the kernel, one run without and one
   with the live view (wakeup_trace.py: what held its CPU when it was late). The
   page's update rate is counted in the browser: the updates it has drawn
   and answered (web/page.js, window.cosim.drawn), per second: goal >= 10 Hz.
2. `cosim view` of a 1,000,000-row results.csv (a real run's rows repeated
   to that length): from the command to the first frame of the page that
   shows every figure's rows (on the page's clock),
   the first time (the text parsed) and again (the binary copy the first
   view kept). Goal < 5 s, the first time.
3. A browser attached to a --realtime run for LONG_S (600 s): the RSS of the
   run's process and of the server, every 10 s. Goal: after the first 2
   minutes (the plots' 30 s window and the ring are full) neither grows by
   more than 10 MB beyond the recorder's own rows (the recording, kept by
   design).
Results: results/bench/live.json."""
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from orchestration.execution.rt_sched import fifo_permitted
from support.browser import chromium, close
from wakeup_trace import BROWSER, BROWSER_SIDE, LATE_S, WakeupTrace, roles

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "orchestration" / "configs" / "paper_5_1_gaham.toml"
STEPS = int(os.environ.get("VSA_BENCH_LIVE_STEPS", "5000"))  # 60 s per run: a loaded host's browser takes
# 20 to 40 s to load the page, and the rate is counted while the run goes on
PAIRS = int(os.environ.get("VSA_BENCH_LIVE_PAIRS", "3"))
LONG_S = float(os.environ.get("VSA_BENCH_LIVE_LONG_S", "600"))
ROWS = int(os.environ.get("VSA_BENCH_LIVE_ROWS", "1000000"))
GOAL_ADDED_P99_MS, GOAL_HZ, GOAL_OPEN_S, GOAL_GROWTH_MB = 0.2, 10.0, 5.0, 10.0
TRACE_S = float(os.environ.get("VSA_BENCH_LIVE_TRACE_S", "20"))
PRIORITY = int(os.environ.get("VSA_BENCH_RT_PRIORITY", "20")) if fifo_permitted() else 0
URL = re.compile(r"http://127\.0\.0\.1:(\d+)/")
OUT = ROOT / "results" / "bench"
# every update the page has drawn: it answers the server after the frame that shows it (web/page.js)
COUNT_JS = "() => window.cosim.drawn"


def cosim(args, env=None, cpus=None):
    """The CLI in a subprocess; `cpus`: confined to them, as `taskset -c` does."""
    return subprocess.Popen([sys.executable, "-m", "orchestration.cli", *map(str, args)], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env={**os.environ, **(env or {})},
                            preexec_fn=(lambda: os.sched_setaffinity(0, cpus)) if cpus else None)


def on_threads(wanted, act):
    """act(tid) on every thread alive now whose role (wakeup_trace.roles) is in `wanted`."""
    for tid, role in roles(None).items():
        if role in wanted:
            try:
                act(tid)
            except OSError:  # a thread that ended meanwhile
                pass


def confine_browser(cpus):
    """Every thread of the browser, of its Playwright driver and of this process
    (Playwright's client, which polls the page while a live run goes) on `cpus`
    (new ones inherit it); returns what gives them every CPU again."""
    everything = os.sched_getaffinity(0)
    on_threads(BROWSER_SIDE, lambda tid: os.sched_setaffinity(int(tid), cpus))
    return lambda: on_threads(BROWSER_SIDE, lambda tid: os.sched_setaffinity(int(tid), everything))


def browser_autogroup_nice(nice):
    """The browser's scheduler autogroups (one per session its processes started) at `nice`, as
    the live README advises a user (`echo 19 > /proc/PID/autogroup`, no privilege needed to raise
    it); returns what puts them back at 0, or None when the kernel runs no autogroups."""
    try:
        if Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() != "1":
            return None
    except OSError:
        return None

    def put(n):
        on_threads((BROWSER,), lambda tid: Path(f"/proc/{tid}/autogroup").write_text(str(n)))

    put(nice)
    return lambda: put(0)


def url_of(proc):
    for line in proc.stdout:
        m = URL.search(line)
        if m:
            return m.group(0)
    raise AssertionError(proc.stderr.read())


def realtime_run(tmp, label, browser, live=None, priority=0, trace_s=0.0, cpus=None):
    out = tmp / label
    args = ["run", PAPER, "--realtime", "--no-progress", "--out", out, "--set", f"simulation.stop={STEPS * 0.012:.3f}"]
    args += ["--rt-priority", str(priority)] if priority else []
    env = {"VSA_LIVE_IN_PROCESS": "1"} if live == "thread" else {}
    proc = cosim(args + (["--live", "0"] if live else []), env, cpus)
    rate = None
    if live:
        page = browser.new_page()
        page.goto(url_of(proc))
        page.wait_for_selector("#status")
        page.wait_for_timeout(1000)
        n0, t0 = page.evaluate(COUNT_JS), time.monotonic()
        page.wait_for_timeout(5000)
        rate = (page.evaluate(COUNT_JS) - n0) / (time.monotonic() - t0)
        if not page.inner_text("#status").startswith("running"):
            rate = 0.0  # the page loaded too late: the run ended before (or while) its rate was counted
    wakeups = None
    if trace_s:  # the kernel's account of the stepping thread's wake-ups, for a while of the run
        with WakeupTrace() as trace:
            time.sleep(trace_s)
            who = roles(proc.pid)
        wakeups = trace.wakeups(proc.pid, who)  # the stepping thread is the run's main thread
    proc.communicate(timeout=STEPS * 0.012 + 120)
    if live:
        page.close()
    assert proc.returncode == 0
    rt = json.loads((out / "metrics.json").read_text())["realtime"]
    return {"p99_ms": rt["lateness_s"]["p99"] * 1e3, "max_ms": rt["lateness_s"]["max"] * 1e3,
            "overruns": rt["overruns"], "steps": rt["steps"], "updates_hz": rate, "wakeups": wakeups}


def test_live_view_cost_rate_open_time_and_memory(goal, tmp_path):
    pw, browser, profile = chromium()
    report = {"load_average": [os.getloadavg()[0]]}
    try:
        pairs = measure_pairs(tmp_path, browser, 0, report)
        thread = realtime_run(tmp_path, "thread", browser, "thread")
        report["lateness"] = {"pairs": pairs, "thread": thread}
        added, none_p99 = added_p99(pairs)
        print(f"a server thread in the run's process: p99 {thread['p99_ms']:.3f} ms, overruns {thread['overruns']}")
        goal("live view: added p99 lateness at 12 ms (server process), median of pairs", float(np.median(added)),
             GOAL_ADDED_P99_MS, "ms", note=f"pairs {', '.join(f'{a:+.2f}' for a in added)} ms; without it p99 "
             f"{none_p99:.2f} ms; a server thread adds {thread['p99_ms'] - none_p99:+.2f} ms; load average "
             f"{min(report['load_average']):.1f} to {max(report['load_average']):.1f}")
        restore = browser_autogroup_nice(19)  # the same pairs, the browser given the smaller CPU share
        if restore is None:
            print("the browser's autogroup share: not measured (the kernel runs no scheduler autogroups)")
        else:
            try:
                pairs += judge_pairs(goal, report, "browser_nice_pairs", "the browser's autogroup at nice 19",
                                     measure_pairs(tmp_path, browser, 0, report))
            finally:
                restore()
        if PRIORITY:  # the same pairs with the stepping thread at SCHED_FIFO (--rt-priority), as a HIL host runs
            pairs += judge_pairs(goal, report, "fifo_pairs", f"--rt-priority {PRIORITY}",
                                 measure_pairs(tmp_path, browser, PRIORITY, report))
        if len(os.sched_getaffinity(0)) >= 2:  # the run on a CPU of its own, as `taskset -c 0 cosim run`
            run_cpu = {min(os.sched_getaffinity(0))}
            restore = confine_browser(os.sched_getaffinity(0) - run_cpu)
            try:
                pinned = measure_pairs(tmp_path, browser, 0, report, run_cpu)
            finally:
                restore()
            pairs += judge_pairs(goal, report, "pinned_pairs", "the run on a CPU of its own", pinned,
                                 "; the browser on the other CPUs")
        report["wakeups"] = why_late(tmp_path, browser)
        rates = [g["process"]["updates_hz"] for g in pairs]
        goal("live view: page updates drawn", float(np.median(rates)), GOAL_HZ, "Hz", higher_is_better=True,
             note=f"runs {', '.join(f'{r:.1f}' for r in rates)} Hz")

        report["open"] = open_time(tmp_path, browser)
        o = report["open"]
        goal("cosim view: 1,000,000-row results.csv to values shown", o["shown_s"], GOAL_OPEN_S, "s",
             note=f"reading the CSV {o['read_s']:.2f} s; Playwright saw it after {o['seen_by_playwright_s']:.2f} s; "
             f"a second view (its binary copy) {o['again_s']:.2f} s")

        report["memory"] = long_attach(tmp_path, browser)
        m = report["memory"]
        goal(f"live view: server RSS growth, minute 2 to {LONG_S / 60:g}", m["server_growth_mb"], GOAL_GROWTH_MB, "MB")
        goal(f"live view: run's RSS growth beyond its recording, minute 2 to {LONG_S / 60:g}",
             m["master_growth_mb"] - m["recorded_mb"], GOAL_GROWTH_MB, "MB",
             note=f"grew {m['master_growth_mb']:.1f} MB, of which the recorder's rows {m['recorded_mb']:.1f} MB")
    finally:
        close(pw, browser, profile)
        OUT.mkdir(parents=True, exist_ok=True)
        (OUT / "live.json").write_text(json.dumps(report, indent=2) + "\n")


def measure_pairs(tmp, browser, priority, report, cpus=None):
    """PAIRS interleaved pairs of runs without and with the live view (a browser on its page);
    `cpus`: each run confined to them (its live server then takes the other CPUs)."""
    pairs = []
    for k in range(PAIRS):
        order = ("none", "process") if k % 2 == 0 else ("process", "none")
        got = {label: realtime_run(tmp, f"{label}{k}-{priority}{'-pinned' if cpus else ''}", browser,
                                   None if label == "none" else label, priority, cpus=cpus) for label in order}
        pairs.append(got)
        report["load_average"].append(os.getloadavg()[0])
        for label, r in got.items():
            print(f"pair {k}{f', SCHED_FIFO {priority}' if priority else ''}, live view {label}: 12 ms real time, "
                  f"{r['steps']} steps: lateness p99 {r['p99_ms']:.3f} ms, max {r['max_ms']:.2f} ms, overruns "
                  f"{r['overruns']}" + (f", page updates {r['updates_hz']:.1f} Hz" if r["updates_hz"] is not None
                                        else ""))
    return pairs


def why_late(tmp, browser):
    """One run without and one with the live view at the default scheduling, the
    stepping thread's wake-ups traced (wakeup_trace.py) for TRACE_S of each."""
    if (why := WakeupTrace.unavailable()) is not None:
        print(f"wake-ups not traced: {why}")
        return None
    out = {}
    for label, live, nice in (("none", None, False), ("process", "process", False),
                              ("process, browser nice 19", "process", True)):
        restore = browser_autogroup_nice(19) if nice else None
        if nice and restore is None:
            continue
        try:
            w = realtime_run(tmp, f"trace-{label}".replace(", ", "-").replace(" ", ""), browser, live,
                             trace_s=TRACE_S)["wakeups"]
        finally:
            if restore:
                restore()
        out[label] = w
        if w["wakeups"]:
            print(f"wake-ups traced, live view {label}: {w['wakeups']}, waited p50 {w['wait_p50_ms']:.3f} ms, p99 "
                  f"{w['wait_p99_ms']:.3f} ms; {w['late']} ({100 * w['late_fraction']:.1f} %) waited > "
                  f"{LATE_S * 1e3:g} ms: CPU held by {w['late_by_holder']}; resched asked at the wake-up for "
                  f"{w['late_resched_asked']}, CPU given at the next tick {w['late_ended_at_tick']}, when the "
                  f"holder slept {w['late_holder_slept']}")
    return out


def judge_pairs(goal, report, key, condition, pairs, note=""):
    """The added-p99 goal of one set of pairs, kept in the report under `key`; returns the pairs."""
    report["lateness"][key] = pairs
    added, none = added_p99(pairs)
    goal(f"live view: added p99 lateness at 12 ms, {condition}, median of pairs", float(np.median(added)),
         GOAL_ADDED_P99_MS, "ms", note=f"pairs {', '.join(f'{a:+.2f}' for a in added)} ms; without it p99 "
         f"{none:.2f} ms{note}")
    return pairs


def added_p99(pairs):
    added = [g["process"]["p99_ms"] - g["none"]["p99_ms"] for g in pairs]
    print(f"added p99 per pair: {', '.join(f'{a:+.3f}' for a in added)} ms")
    return added, float(np.median([g["none"]["p99_ms"] for g in pairs]))


def open_time(tmp, browser):
    """A real run's rows, repeated (time shifted) to ROWS rows."""
    base = tmp / "base"
    subprocess.run([sys.executable, "-m", "orchestration.cli", "run", PAPER, "--out", base, "--no-progress"],
                   cwd=ROOT, check=True, capture_output=True)
    lines = (base / "results.csv").read_text().splitlines()
    head, body = lines[:2], np.loadtxt(lines[2:], delimiter=",")
    reps = -(-ROWS // len(body))
    span = body[-1, 0] + 0.012
    big = np.concatenate([body + np.r_[k * span, np.zeros(body.shape[1] - 1)] for k in range(reps)])[:ROWS]
    folder = tmp / "million"
    folder.mkdir()
    with open(folder / "results.csv", "w") as f:
        f.write("\n".join(head) + "\n")
        np.savetxt(f, big, fmt="%.17g", delimiter=",")
    from orchestration.live.view import read_results

    t = time.perf_counter()
    read_results(folder / "results.csv")
    read_s = time.perf_counter() - t
    (shown_s, seen_s), (again_s, again_seen_s) = (view_time(browser, folder) for _ in range(2))
    print(f"cosim view of {ROWS:,} rows: values shown after {shown_s:.2f} s (reading the CSV {read_s:.2f} s; "
          f"Playwright saw it after {seen_s:.2f} s), again (its binary copy) {again_s:.2f} s ({again_seen_s:.2f} s)")
    return {"rows": ROWS, "shown_s": shown_s, "read_s": read_s, "again_s": again_s, "seen_by_playwright_s": seen_s,
            "again_seen_by_playwright_s": again_seen_s}


def view_time(browser, folder):
    """From `cosim view` to the first frame of the page that shows every figure's
    rows, on the page's own clock (web/page.js, window.cosim.shownAt: epoch ms);
    also when Playwright saw the page's status say so (its polling adds up to
    2 s on a busy host). -> (shown s, seen by Playwright s)"""
    page = browser.new_page()
    t, wall = time.perf_counter(), time.time()
    proc = cosim(["view", folder, "--port", "0"])
    try:
        page.goto(url_of(proc))
        page.wait_for_selector("#status:has-text('rows to t')")
        seen = time.perf_counter() - t
        page.wait_for_function("() => window.cosim.shownAt != null")
        return page.evaluate("() => window.cosim.shownAt") / 1e3 - wall, seen
    finally:
        proc.kill()
        proc.wait()
        page.close()


def rss_mb(pid):
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) / 1024 for line in f if line.startswith("VmRSS:"))


def long_attach(tmp, browser):
    steps = int(LONG_S / 0.012)
    proc = cosim(["run", PAPER, "--realtime", "--no-progress", "--live", "0", "--out", tmp / "long",
                  "--set", f"simulation.stop={steps * 0.012:.3f}"])
    page = browser.new_page()
    page.goto(url_of(proc))
    server = int(subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()[0])
    t0, samples = time.monotonic(), []
    # while it steps: not once the run writes its outputs (the PNG plots import matplotlib then)
    while proc.poll() is None and time.monotonic() - t0 < LONG_S - 5 and \
            page.inner_text("#status").startswith("running"):
        try:
            samples.append((time.monotonic() - t0, rss_mb(proc.pid), rss_mb(server)))
        except (OSError, StopIteration):
            break
        page.wait_for_timeout(10_000)
    proc.communicate(timeout=120)
    page.close()
    later = [s for s in samples if s[0] >= min(120.0, LONG_S / 5)]
    first, last = later[0], later[-1]
    recorded = (last[0] - first[0]) / 0.012 * 16 * 8 / 2**20
    out = {"samples": samples, "server_growth_mb": last[2] - first[2], "master_growth_mb": last[1] - first[1],
           "recorded_mb": recorded}
    print(f"browser attached {samples[-1][0]:.0f} s: server RSS {first[2]:.1f} -> {last[2]:.1f} MB, run's RSS "
          f"{first[1]:.1f} -> {last[1]:.1f} MB (its recording {recorded:.1f} MB of it)")
    return out
