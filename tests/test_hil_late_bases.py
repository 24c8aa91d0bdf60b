"""A reply that misses its deadline still arrives, during the next exchange: in
versions 2 and 3 the proxy makes that exchange its base (PROTOCOL.md, "Late
replies"), so that a run of late replies, as a host stall or a slow line makes
them, keeps the frames relative to a base instead of falling back to whole
values, which are longer and on a slow line make the next reply late too.

hil-target-GlueProbe delays 10 STEP replies in a row by 1.4 deadlines (its
--late fault); a UDP relay between the proxy and the target reads each
request's header (PROTOCOL.md, "Version 2"): every STEP must name a base, and
only the delayed replies may be missed.

In Gauss-Seidel order a step's one exchange is an OUTPUTS request that has the target
make the step ahead (PROTOCOL.md, "Steps ahead"); when its reply is late, the doStep
that follows waits for it (up to half its deadline) and takes the step it brings,
instead of asking for the step again: no second exchange in the step."""
import math
import select

import pytest

from support.fmu_harness import OK
from test_hil_support import H, UdpRelay, glueprobe, targets  # noqa: F401

DEADLINE = 0.05
LATE_MS = 70.0  # one deadline and a bit: each late reply lands in the next exchange's wait
FIRST, LAST = 20, 29  # the target's STEPs (counted from 1) whose replies come late
F_BASE = 0x40


class RequestLog(UdpRelay):
    """Passes every datagram on; keeps (type, names a base) of each compact request."""

    def __init__(self, target_port):
        super().__init__(target_port)
        self.requests = []

    def run(self):
        while not self.stop:
            for sock in select.select([self.front, self.back], [], [], 0.05)[0]:
                if sock is self.front:
                    data, self.proxy_addr = self.front.recvfrom(65536)
                    if data[0] & 0xF0 in (0xC0, 0xD0, 0xE0):  # 0xC0 + type (2), 0xD0 / 0xE0 (3, 4)
                        kind = data[0] & (0x0F if data[0] & 0xF0 == 0xC0 else 0x07)
                        self.requests.append((kind, bool(data[2] & F_BASE)))
                    self.back.send(data)
                else:
                    self.front.sendto(self.back.recv(65536), self.proxy_addr)


def delaying_target(targets):  # noqa: F811
    """hil-target-GlueProbe delaying the replies of its steps FIRST to LAST, behind a
    RequestLog (started)."""
    t = targets(glueprobe()["target"], "--late", "1.0", "--late-ms", str(LATE_MS),
                "--faults-from", str(FIRST), "--faults-until", str(LAST))
    relay = RequestLog(t.port)
    relay.start()
    return relay


def proxy_through(open_fmu, relay, protocol):
    proxy = open_fmu(glueprobe()[2], instance_name="proxy")
    for name, value in (("port", relay.port), ("deadline", DEADLINE), ("protocol", protocol)):
        assert proxy.set(name, value) == OK, proxy.messages()
    return proxy


@pytest.mark.parametrize("protocol", [2, 3])
def test_late_replies_become_bases(open_fmu, targets, protocol):  # noqa: F811
    relay = delaying_target(targets)
    try:
        proxy = proxy_through(open_fmu, relay, protocol)
        proxy.set("k", 1.5)
        assert proxy.enter_init() == OK and proxy.exit_init() == OK, proxy.messages()
        for k in range(60):
            proxy.set("u", 0.4 * math.sin(0.03 * k) + 0.05)
            proxy.set("flag", k % 3 == 0)
            assert proxy.do_step(k * H, H) == OK, proxy.messages()
        assert proxy.value("protocol_version") == protocol
        missed = proxy.value("missed_total")
    finally:
        relay.stop = True
        relay.join()
    steps = [based for kind, based in relay.requests if kind == 6]
    assert len(steps) == 60
    assert all(steps), f"STEPs {[i + 1 for i, b in enumerate(steps) if not b]} sent whole"
    assert missed == LAST - FIRST + 1, missed  # the delayed ones, none after them


@pytest.mark.parametrize("protocol", [2, 3, 4])
def test_a_late_outputs_reply_brings_its_step_ahead(open_fmu, targets, protocol):  # noqa: F811
    """Gauss-Seidel order: the controller's outputs are read for the new measurement, then it
    steps on it, and the OUTPUTS exchange brings that step made ahead. When the OUTPUTS reply
    misses its deadline, the doStep that follows waits for it and takes its step: no STEP is
    sent (each step stays one exchange), only the reads miss, and the controller's state
    stays the in-process one's (every answered read is its value, bit for bit)."""
    relay = delaying_target(targets)
    try:
        proxy = proxy_through(open_fmu, relay, protocol)
        ref = open_fmu(glueprobe()["ref2"], instance_name="ref")
        for f in (proxy, ref):
            f.set("k", 1.5)
            assert f.enter_init() == OK and f.exit_init() == OK, f.messages()
        shown, missed_reads = proxy.value("y"), []
        for k in range(60):
            for f in (proxy, ref):
                f.set("u", 0.4 * math.sin(0.03 * k) + 0.05)
                f.set("flag", k % 3 == 0)
            y, y_ref = proxy.value("y"), ref.value("y")
            if proxy.value("link_ok"):
                assert y == y_ref, f"step {k + 1}: not the in-process value"
            else:
                missed_reads.append(k + 1)
                assert y == shown, f"step {k + 1}: the held value not shown"
            shown = y
            assert proxy.do_step(k * H, H) == OK, proxy.messages()
            assert ref.do_step(k * H, H) == OK
        assert proxy.value("x") == ref.value("x")
        counters = [proxy.value(c) for c in ("missed_total", "stale_total", "corrupt_total")]
    finally:
        relay.stop = True
        relay.join()
    # the target counts its steps from 1: the first doStep (a STEP, no step ahead yet) is 1,
    # the OUTPUTS exchange of read k + 1 is k + 1
    assert missed_reads == list(range(FIRST, LAST + 1)), missed_reads
    assert counters == [LAST - FIRST + 1, LAST - FIRST + 1, 0], counters
    kinds = [kind for kind, _ in relay.requests]
    assert kinds.count(6) == 1, f"{kinds.count(6)} STEP requests: a late step ahead not taken"
    probes = 5  # the proxy's round-trip probes at initialization are OUTPUTS requests
    assert kinds.count(5) == probes + 61, kinds.count(5)  # the 60 reads and the last one, of x
