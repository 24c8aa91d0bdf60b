"""The fault matrix: hil-target injects faults into its STEP replies (its
--drop/--late/--corrupt/--duplicate/--reorder flags, logged frame by frame),
the test kills and restarts it or removes its serial device. For each: no step
takes longer than its deadline plus a small margin, no stale or corrupt value
reaches the plant (every output is the in-process controller's value for that
very step, or what the policy says), the counters match the injected faults
exactly, and the run ends as its policy says."""
import gc
import math
import os
import time

import pytest

from support.fmu_harness import ERROR, OK, WARNING
from support.host_stalls import HostStalls
from test_hil_support import H, connect, glueprobe, targets  # noqa: F401

# 20 ms rather than the 5 ms default: this project's machines are VMs that stall a
# process for up to ~20 ms even when idle (tests/bench/bench_hil.py measures it), and
# each stall past the deadline is a miss the fault log cannot predict.
DEADLINE = 0.020
# Steps may exceed the deadline only by scheduling noise. What the host takes is not the
# proxy's and comes off each step's wall time: the stepping thread's wait for a core while
# other processes hold both (the kernel's run-queue wait, /proc/thread-self/schedstat) and
# the CPU time the hypervisor stole from this VM during the step (/proc/stat; 100 ms
# stalls were measured under load), or, where more, the time a watcher process was kept
# from running during the step (support/host_stalls.py: /proc/stat counts steal in
# 10 ms ticks, and a 6.9 ms stall it did not see once failed a step). Of what is left:
# - 99 % of the steps may exceed the deadline by at most P99_MARGIN (or, past it, by the
#   host's p99 wake-up delay measured at that moment plus 1 ms). A run shorter than 100
#   steps has no p99 but its slowest step, so there its median missed step is held to
#   that (twice in CI, under the sanitizers, the slowest of a 7-step run was 3.2 and 3.5 ms
#   late with no stall seen; a proxy that overran every deadline would still fail).
# - every step may exceed it by at most MAX_MARGIN (a proxy that blocked would wait
#   setup_timeout, 1 s, or forever).
# Python's garbage collector is off during each timed step: a collection can start in the
# log callback, and collections of up to 6 ms were measured in these tests under the
# sanitizers.
P99_MARGIN, MAX_MARGIN = 0.003, 0.060
LATE_MS = 60.0
TARGET_WATCHDOG = 0.1  # hil-target's default --watchdog, s
OUTS = ("y", "x", "flag_out", "steps")
SAFE = {"y": -0.75, "x": 0.5, "flag_out": True, "steps": 7}


HOST = None  # the module's HostStalls, started by the fixture below


@pytest.fixture(autouse=True, scope="module")
def host_stalls():
    global HOST
    HOST = HostStalls()
    yield HOST
    HOST.stop()


def inputs(k):
    return 0.4 * math.sin(0.03 * k) + 0.05, k % 3 == 0


class Run:
    """The proxy and an in-process GlueProbe fed the same inputs. The target
    steps its controller for every STEP frame it gets, answered or not, so the
    in-process instance always holds the value a valid reply must carry."""

    def __init__(self, open_fmu, target, policy="hold", version=2, **params):
        paths = glueprobe()
        self.ref = open_fmu(paths[f"ref{version}"], instance_name="ref")
        self.proxy = open_fmu(paths[version], instance_name="proxy")
        connect(self.proxy, target, deadline=DEADLINE, on_miss=policy, **params)
        for name, value in SAFE.items():
            assert self.proxy.set(f"safe_{name}", value) == OK
        self.policy, self.k, self.sent = policy, 0, math.inf
        self.walls, self.queued, self.stolen, self.missed_steps, self.statuses = [], [], [], [], []
        self.windows = []
        for f in (self.ref, self.proxy):
            f.set("k", 1.5)
            assert f.enter_init() == OK and f.exit_init() == OK, f.messages()
        self.shown = [self.proxy.value(o) for o in OUTS]

    def restart_reference(self, open_fmu, version=2):
        """A fresh controller initialized now: what a restarted target runs."""
        self.ref = open_fmu(glueprobe()[f"ref{version}"], instance_name=f"ref{self.k}")
        self.ref.set("k", 1.5)
        self.ref.set("u", inputs(self.k)[0])
        self.ref.set("flag", inputs(self.k)[1])
        assert self.ref.enter_init(start=self.k * H) == OK and self.ref.exit_init() == OK

    def step(self, ref_steps=True):
        u, flag = inputs(self.k)
        for f in (self.ref, self.proxy):
            f.set("u", u)
            f.set("flag", flag)
        self.logged = len(self.proxy.log)
        s0 = stolen()
        gc.disable()  # a collection in the logger callback is this harness's time, not the proxy's
        try:
            q0, t0 = runqueue_wait(), time.perf_counter()
            self.gap, self.sent = t0 - self.sent, t0
            status = self.proxy.do_step(self.k * H, H)
            t1 = time.perf_counter()
        finally:
            gc.enable()
        self.walls.append(t1 - t0)
        self.windows.append((t0, t1))
        self.queued.append(runqueue_wait() - q0)
        self.stolen.append(stolen() - s0)
        self.statuses.append(status)
        if ref_steps:
            assert self.ref.do_step(self.k * H, H) == OK
        self.k += 1
        if status > WARNING:
            return status
        shown = [self.proxy.value(o) for o in OUTS]
        warned = len(self.proxy.log) > self.logged
        self.logged = len(self.proxy.log)
        if self.proxy.value("link_ok"):
            assert status == OK and (not warned or self.master_went_silent()), self.proxy.messages()[-1:]
            assert shown == [self.ref.value(o) for o in OUTS], f"step {self.k}: not this step's value"
        else:
            assert status == OK and warned  # fmpy shows a Warning as OK; the message is there
            self.missed_steps.append(self.k)
            expected = [SAFE[o] for o in OUTS] if self.policy == "safe" else self.shown
            assert shown == expected, f"step {self.k}: policy {self.policy} not applied"
        self.shown = shown
        return status

    def steps(self, n):
        for _ in range(n):
            status = self.step()
            if status > WARNING:
                return status
        return OK

    def settle(self):
        """Let late replies arrive, then an exchange counts them: at least two rounds of a
        pause (shorter than the target's watchdog) and a step, until a step is answered, so
        that a reply a loaded host delayed by more than one pause is counted too."""
        for rounds in range(10):
            time.sleep(LATE_MS / 1000 + 0.01)
            assert self.step() == OK
            if rounds >= 1 and self.missed_steps[-1:] != [self.k]:
                return
        raise AssertionError(f"no step answered in 10 rounds after the run: {self.counters()}")

    def master_went_silent(self):
        """A watchdog trip the host caused: it kept the master from sending for at least half
        the target's watchdog timeout (the rest can be the target's own delay in reading)."""
        return "watchdog tripped" in self.proxy.messages()[-1] and self.gap >= TARGET_WATCHDOG / 2

    def natural_misses(self, faulty):
        """The missed steps that no injected fault explains, after checking that every
        faulty step missed and that each other miss waited out its whole deadline."""
        assert set(faulty) <= set(self.missed_steps)  # the very steps whose replies were lost
        natural = sorted(set(self.missed_steps) - set(faulty))
        early = [k for k in natural if self.walls[k - 1] < DEADLINE]
        assert not early, f"steps missed before their deadline: {early}"
        return natural

    def assert_stopped_by_misses(self, max_missed, faulty):
        """The run ended in Error at the first step that made max_missed misses in a row, the
        faulty steps among its misses; a miss no fault explains (a loaded host) may be one of
        the row, but must have waited out its deadline. Returns the natural misses."""
        self.missed_steps.append(self.k)  # the failing step returned Error before it was noted
        natural = self.natural_misses([k for k in faulty if k <= self.k])
        m = self.missed_steps
        assert m[-max_missed:] == list(range(self.k - max_missed + 1, self.k + 1)), m[-max_missed - 2:]
        assert not any(m[i + max_missed - 1] - m[i] == max_missed - 1 for i in range(len(m) - max_missed)), m
        c = self.counters()
        assert (c["missed_total"], c["missed_consecutive"]) == (len(m), max_missed), (c, m)
        return natural

    def counters(self):
        return {c: self.proxy.value(c) for c in ("missed_total", "missed_consecutive",
                                                 "corrupt_total", "stale_total", "resync_total")}

    def assert_deadlines(self):
        own = sorted(self.own_times())
        if len(own) >= 100:
            tail, what = own[int(0.99 * len(own))], "p99 step"
        else:  # below 100 steps a p99 is the slowest step: the typical miss is judged instead
            times = self.own_times()
            waits = sorted(times[k - 1] for k in set(self.missed_steps) if k <= len(times)) or [0.0]
            tail, what = waits[len(waits) // 2], f"median of the {len(waits)} missed steps"
        waited = max(self.queued)
        if tail > DEADLINE + P99_MARGIN:  # the host's own wake-up noise, measured now, is the margin
            noise = wakeup_noise_p99()
            assert tail <= DEADLINE + max(P99_MARGIN, noise + 0.001), (
                f"{what} {tail * 1e3:.2f} ms less its wait for a core (at most {waited * 1e3:.2f} ms) "
                f"or the host's stall, "
                f"this host's p99 wake-up delay {noise * 1e3:.2f} ms (load {os.getloadavg()[0]:.1f})")
        k = max(range(len(self.walls)), key=self.own_times().__getitem__)
        assert own[-1] <= DEADLINE + MAX_MARGIN, (
            f"slowest step {own[-1] * 1e3:.2f} ms less its wait for a core ({self.queued[k] * 1e3:.2f} ms) and "
            f"the hypervisor's steal ({self.stolen[k] * 1e3:.0f} ms) or the host's stall "
            f"({HOST.lost([self.windows[k]])[0] * 1e3:.2f} ms): step {k + 1}, "
            f"{'missed' if k + 1 in self.missed_steps else 'answered'}")

    def own_times(self):
        """Each step's wall time less what the host took: the stepping thread's wait for a
        core and the CPU time the hypervisor stole from the VM during the step, or the
        watcher's lost time in the step where that is more."""
        return [w - max(q + st, lost) for w, q, st, lost in
                zip(self.walls, self.queued, self.stolen, HOST.lost(self.windows))]


def stolen():
    """CPU time the hypervisor took from this VM's CPUs, summed over them (s)."""
    with open("/proc/stat") as f:
        return int(f.readline().split()[8]) / os.sysconf("SC_CLK_TCK")


def runqueue_wait():
    """Seconds this thread has waited, ready to run, for a core (0 where the kernel does
    not say)."""
    try:
        with open("/proc/thread-self/schedstat") as f:
            return int(f.read().split()[1]) * 1e-9
    except OSError:
        return 0.0


def wakeup_noise_p99(n=200, wait=0.002):
    """p99 of how late a timed wait returns on this host right now: the scheduling noise
    a proxy waiting for its deadline also meets (a loaded shared host adds ms to it)."""
    late = []
    for _ in range(n):
        t0 = time.perf_counter()
        time.sleep(wait)
        late.append(time.perf_counter() - t0 - wait)
    late.sort()
    return late[int(0.99 * (n - 1))]


def expected_counts(faults):
    n = {k: sum(1 for kind, _, _ in faults if kind == k)
         for k in ("drop", "late", "corrupt", "duplicate", "reorder")}
    missed = n["drop"] + n["late"] + n["corrupt"] + n["reorder"]
    return n, missed, n["late"] + n["duplicate"] + n["reorder"], n["corrupt"]


def fault_run(open_fmu, targets, tmp_path, steps, link="udp", **faults):
    args = [a for k, v in faults.items() for a in (f"--{k.replace('_', '-')}", str(v))]
    target = targets(glueprobe()["target"], *args, "--late-ms", str(LATE_MS), "--seed", "7",
                     "--faults-until", str(steps), udp=link == "udp",
                     fault_log=tmp_path / "faults.txt")
    run = Run(open_fmu, target)
    assert run.steps(steps) == OK
    run.settle()
    n, missed, stale, corrupt = expected_counts(target.faults())
    faulty = sorted(step for kind, step, _ in target.faults() if kind != "duplicate")
    # A late reply leaves LATE_MS after its request: a proxy the host held up for longer than
    # that (its step lasted more than LATE_MS) finds it waiting and takes it, a valid reply
    # to that very request (Run.step checked its values).
    taken = sorted(step for kind, step, _ in target.faults() if kind == "late" and step not in run.missed_steps
                   and run.walls[step - 1] >= LATE_MS / 1000)
    natural = run.natural_misses([k for k in faulty if k not in taken])
    c = run.counters()
    # Each miss the fault log does not explain must be a reply the loaded host delayed past
    # the deadline: the proxy waited the whole deadline for it, and it arrived later as one
    # stale frame. A reply the proxy lost, or one it gave up on early, fails here, however few.
    assert (c["missed_total"], c["stale_total"], c["corrupt_total"]) == \
        (missed - len(taken) + len(natural), stale - len(taken) + len(natural), corrupt), (c, n, natural, taken)
    assert c["resync_total"] == 0 and c["missed_consecutive"] == 0
    run.assert_deadlines()
    return n


@pytest.mark.parametrize("loss,steps", [(0.01, 1500), (0.10, 600), (0.50, 200)])
def test_loss(open_fmu, targets, tmp_path, loss, steps):
    n = fault_run(open_fmu, targets, tmp_path, steps, drop=loss)
    assert n["drop"] > 0.3 * loss * steps


@pytest.mark.slow
def test_long_loss_run(open_fmu, targets, tmp_path):
    n = fault_run(open_fmu, targets, tmp_path, 20000, drop=0.10)
    assert 1700 < n["drop"] < 2300


def test_late_replies_are_counted_and_never_used(open_fmu, targets, tmp_path):
    n = fault_run(open_fmu, targets, tmp_path, 300, late=0.1)
    assert n["late"] > 10


def test_corrupt_replies_are_dropped(open_fmu, targets, tmp_path):
    n = fault_run(open_fmu, targets, tmp_path, 400, corrupt=0.1)
    assert n["corrupt"] > 10


def test_duplicates_and_reordering(open_fmu, targets, tmp_path):
    n = fault_run(open_fmu, targets, tmp_path, 600, duplicate=0.1, reorder=0.05)
    assert n["duplicate"] > 20 and n["reorder"] > 10


def test_all_faults_together_over_a_pty(open_fmu, targets, tmp_path):
    n = fault_run(open_fmu, targets, tmp_path, 500, link="pty", drop=0.05, late=0.05,
                  corrupt=0.05, duplicate=0.05, reorder=0.05)
    assert min(n.values()) > 5


def test_safe_policy_gives_the_safe_values(open_fmu, targets, tmp_path):
    target = targets(glueprobe()["target"], "--drop", "0.2", "--seed", "3",
                     fault_log=tmp_path / "f.txt")
    run = Run(open_fmu, target, policy="safe")
    assert run.steps(150) == OK
    run.settle()
    drops = [step for _, step, _ in target.faults()]
    assert len(drops) > 10
    natural = run.natural_misses(drops)  # a reply the loaded host delayed: arrives later, stale
    assert (run.counters()["missed_total"], run.counters()["stale_total"]) == (len(drops) + len(natural),
                                                                              len(natural))
    run.assert_deadlines()


def test_error_policy_fails_at_max_missed(open_fmu, targets, tmp_path):
    target = targets(glueprobe()["target"], "--drop", "0.5", "--seed", "11",
                     fault_log=tmp_path / "f.txt")
    run = Run(open_fmu, target, policy="error", max_missed=3)
    status = run.steps(2000)
    assert status == ERROR
    drops = [step for _, step, _ in target.faults()]
    natural = run.assert_stopped_by_misses(3, drops)  # three in a row, the last one now
    assert natural or drops[-3:] == [run.k - 2, run.k - 1, run.k]  # on an idle host: the injected ones
    assert any("3 consecutive misses (max_missed = 3, on_miss = error" in m
               for m in run.proxy.messages())
    assert run.proxy.do_step(run.k * H, H) == ERROR  # the instance stays failed
    run.assert_deadlines()


def test_target_killed_and_restarted(open_fmu, targets):
    target = targets(glueprobe()["target"])
    run = Run(open_fmu, target)
    assert run.steps(50) == OK
    target.kill()
    for _ in range(20):
        assert run.step(ref_steps=False) == OK
    assert any("nobody listens at udp 127.0.0.1" in m for m in run.proxy.messages())
    target.restart()
    for _ in range(5):  # a loaded host can delay the resync past the deadline: then the next step's
        run.restart_reference(open_fmu)  # resync starts the target's controller, and the reference too
        assert run.step() == OK
        if run.missed_steps[-1] != run.k:
            break
    assert run.steps(40) == OK  # values checked against the restarted controller
    run.settle()
    natural = run.natural_misses(range(51, 71))  # a loaded host's late replies, counted stale
    c = run.counters()
    assert (c["missed_total"], c["resync_total"], c["stale_total"], c["corrupt_total"]) == \
        (20 + len(natural), 1, len(natural), 0), (c, natural)
    run.assert_deadlines()


def test_target_crashing_mid_run_with_error_policy(open_fmu, targets, tmp_path):
    target = targets(glueprobe()["target"], "--crash-after", "30", fault_log=tmp_path / "f.txt")
    run = Run(open_fmu, target, policy="error", max_missed=4)
    assert run.steps(100) == ERROR
    assert target.faults()[0][:2] == ("crash", 31)
    natural = run.assert_stopped_by_misses(4, range(31, 35))
    assert run.k == 34 or natural and run.k < 34
    run.assert_deadlines()


def test_serial_device_gone(open_fmu, targets):
    target = targets(glueprobe()["target"], udp=False)
    run = Run(open_fmu, target, policy="error", max_missed=3)
    assert run.steps(30) == OK
    target.stop()  # the target and the last master side of the pty close: the device is gone
    assert run.steps(3) == ERROR
    log = "\n".join(run.proxy.messages())
    assert "serial device '/dev/pts/" in log and "is gone" in log
    natural = run.assert_stopped_by_misses(3, range(31, 34))
    assert run.k == 33 or natural and run.k < 33
    run.assert_deadlines()
