"""The rig firmware's sensor grid (c_src/hil/rig/rig_clock.c, compiled here for the
host): when the rig reads its sensors after a STEP's drive. Checked on request
arrival sequences a real-time master makes (paced with jitter, a late start,
a stall, board and host clocks at rates 1e-4 apart) for what the grid is for:
- a reading is never later than `wait` after its request arrived, so that the reply
  reaches the proxy inside the master's step;
- never before the request arrived (the drive must have begun);
- readings of a paced master are h apart on the board's clock, whatever the
  jitter of single requests, and a late request does not drag the grid along;
and step by step against an independent model of the rule written from
rig_clock.h's description."""
import ctypes
import random

import pytest

from support.host_lib import build_shared
from test_hil_support import ROOT

RIG = ROOT / "c_src" / "hil" / "rig"
HZ = 25e6  # QEMU's mps2 core clock; the Due's is 84 MHz (tested below too)
H = 0.012
WAIT = 0.005  # h less the wire time and the guard: about what the rig's 5.1 has


@pytest.fixture(scope="module")
def clock(tmp_path_factory):
    so = build_shared(RIG / "rig_clock.c", tmp_path_factory.mktemp("rigclock"), "rig_clock")
    so.rig_clock_sense_at.argtypes = [ctypes.c_void_p, ctypes.c_uint64, ctypes.c_double,
                                      ctypes.c_double, ctypes.c_double, ctypes.c_uint64]
    so.rig_clock_sense_at.restype = ctypes.c_uint64
    so.rig_clock_reset.argtypes = [ctypes.c_void_p]
    return so


class Grid:
    """The rule of rig_clock.h, written again: the first reading `wait` after its
    request; later ones at the grid point of t + h, the grid moved first: earlier
    at once when that point is later than `wait` after the request, else later by a
    64th of the difference, at most h / 1000; never before the request."""

    def __init__(self):
        self.origin = None

    def sense_at(self, now, t, h, hz, wait):
        wanted = now + wait
        if self.origin is None:
            self.origin_t, self.origin = t + h, float(wanted)
            return now + wait
        point = self.origin + (t + h - self.origin_t) * hz
        if wanted < point:
            self.origin -= point - wanted
        else:
            self.origin += min((wanted - point) / 64.0, h * hz / 1000.0)
        point = self.origin + (t + h - self.origin_t) * hz
        return now if point <= now else int(point)


def run(so, arrivals, hz=HZ, wait=WAIT):
    """Sense ticks for requests arriving at these ticks (step k over [k h, (k + 1) h])."""
    state = ctypes.create_string_buffer(64)
    so.rig_clock_reset(state)
    model = Grid()
    out = []
    for k, a in enumerate(arrivals):
        got = so.rig_clock_sense_at(state, a, k * H, H, hz, round(wait * hz))
        assert got == model.sense_at(a, k * H, H, hz, round(wait * hz)), f"step {k}"
        out.append(got)
    return out


def paced(n, hz=HZ, late_start=0.0, stall=None, rate=1.0, seed=1):
    """A master paced at h on the host's clock, seen on a board clock `rate` times as
    fast: its request k arrives 0.3 ms (the master's work) + 0 to 0.6 ms of jitter
    after its deadline, plus the wire; `late_start` on the first, `stall` = (k, s)."""
    rnd = random.Random(seed)
    out = []
    for k in range(n):
        s = k * H + 0.0003 + rnd.uniform(0.0, 0.0006) + 0.0025
        if k == 0:
            s += late_start
        if stall and k == stall[0]:
            s += stall[1]
        out.append(round(s * hz * rate))
    return out


def check_deadline_and_causality(arrivals, senses, hz=HZ, wait=WAIT):
    for k, (a, s) in enumerate(zip(arrivals, senses)):
        assert a <= s <= a + round(wait * hz), f"step {k}: read {(s - a) / hz * 1e3:.3f} ms after"


@pytest.mark.parametrize("hz", [HZ, 84e6])
def test_a_paced_master_is_read_every_h_whatever_the_jitter(clock, hz):
    arrivals = paced(2000, hz)
    senses = run(clock, arrivals, hz)
    check_deadline_and_causality(arrivals, senses, hz)
    gaps = [(b - a) / hz for a, b in zip(senses, senses[1:])]
    # the arrivals move by up to 0.6 ms; the readings by what the earliest ones set
    assert max(abs(g - H) for g in gaps[100:]) < 0.0006
    assert sorted(abs(g - H) for g in gaps[100:])[len(gaps) // 2] < 2e-5


def test_a_grid_placed_late_moves_earlier_at_the_next_request(clock):
    arrivals = paced(300, late_start=0.008)  # the first step's request came 8 ms late
    senses = run(clock, arrivals)
    check_deadline_and_causality(arrivals, senses)


def test_a_stalled_request_is_read_at_once_and_leaves_the_grid_where_it_was(clock):
    arrivals = paced(600, stall=(300, 0.020))  # the host stalled 20 ms before request 300
    senses = run(clock, arrivals)
    check_deadline_and_causality(arrivals, senses)
    assert senses[300] == arrivals[300]  # its grid point had gone
    # the next readings are where they are without the stall, but for the one step
    # the stall moved the grid later (by at most h / 1000)
    calm = run(clock, paced(600))
    assert senses[:300] == calm[:300]
    assert all(0 <= s - c <= round(H * HZ / 1000) + 1 for s, c in zip(senses[301:], calm[301:]))


@pytest.mark.parametrize("rate", [1 + 1e-4, 1 - 1e-4])
def test_the_grid_follows_a_board_clock_at_another_rate(clock, rate):
    arrivals = paced(5000, rate=rate)  # a minute of a master on a crystal 100 ppm away
    senses = run(clock, arrivals)
    check_deadline_and_causality(arrivals, senses)
    # on the board's clock the readings come h * rate apart: they follow the master
    late = sum(s == a for a, s in zip(arrivals, senses))
    gaps = [(b - a) / HZ for a, b in zip(senses[1000:], senses[1001:])]
    assert abs(sum(gaps) / len(gaps) - H * rate) < 2e-7 and late == 0
