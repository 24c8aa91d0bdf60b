"""A serial line with the wire time of a real one: two pseudo-terminal pairs
whose masters a relay process joins, passing each byte no sooner than a UART
at BAUD 8N1 would (10 bit times a byte, each direction on its own, as a
full-duplex line), in real time. A pty alone passes bytes at once whatever its
baud setting, and QEMU does not pace its UART: this makes the link's speed
visible to the tests.

    python3 paced_line.py --baud 115200 --stats FILE [--cut-every N]

prints "a=/dev/pts/X b=/dev/pts/Y" and relays until SIGTERM; FILE then holds
JSON: per direction the bytes and frames (0x00 delimiters) passed, the frames
by the type byte of their header, and the frames cut. --cut-every N drops 3 bytes from the middle of every N-th frame
from a to b (a line that loses bytes mid-frame).

PacedLine (below) runs it from a test."""
import argparse
import json
import os
import select
import signal
import subprocess
import sys
import termios
import time
import tty
from pathlib import Path


class Direction:
    """One direction of the line: bytes leave the UART one per byte_time, the
    first of a burst byte_time after it arrived on an idle line."""

    def __init__(self, src, dst, byte_time, cut_every=0):
        self.src, self.dst, self.byte_time, self.cut_every = src, dst, byte_time, cut_every
        self.queue = bytearray()  # bytes received, not yet delivered
        self.frame = bytearray()  # the frame being received (for cuts)
        self.start = 0.0          # when the first queued byte began on the wire
        self.sent = self.frames = self.cut = self.frames_in = 0
        self.types = {}  # frames by the type byte of the HIL header (PROTOCOL.md)
        self.sizes = []  # [type, bytes on the wire with COBS and delimiter] of each frame

    def take(self, data, now):
        if not self.queue:
            self.start = max(self.start, now)  # an idle line starts at once
        for b in data:
            self.frame.append(b)
            if b == 0:
                self.frames_in += 1
                kind = frame_type(bytes(self.frame[:-1]))
                self.types[str(kind)] = self.types.get(str(kind), 0) + 1
                self.sizes.append([kind, len(self.frame)])
                if self.cut_every and self.frames_in % self.cut_every == 0 and len(self.frame) > 8:
                    mid = len(self.frame) // 2
                    del self.frame[mid:mid + 3]
                    self.cut += 1
                if self.cut_every:  # a frame to cut is held until it is complete
                    self.queue += self.frame
                self.frame = bytearray()
        if not self.cut_every:
            self.queue += data

    def push(self, now):
        n = min(len(self.queue), int((now - self.start) / self.byte_time))
        if n > 0:
            w = os.write(self.dst, bytes(self.queue[:n]))
            self.frames += self.queue[:w].count(0)
            del self.queue[:w]
            self.start += w * self.byte_time
            self.sent += w

    def next_time(self):
        return self.start + self.byte_time if self.queue else None

    def stats(self):
        return {"bytes": self.sent, "frames": self.frames, "cut": self.cut, "types": self.types,
                "sizes": self.sizes}


def frame_type(cobs):
    """The type of a COBS-encoded frame (version 1: the byte at offset 3;
    version 2: the low half of its first byte, 0xC0 + type; versions 3 and 4:
    its low 3 bits, 0xD0 or 0xE0 + type), or None."""
    out, i = bytearray(), 0
    while i < len(cobs) and len(out) < 4:
        code = cobs[i]
        if code == 0:
            return None
        out += cobs[i + 1:i + code]
        i += code
        if code < 255:
            out.append(0)
    if out and out[0] & 0xF0 == 0xC0:
        return out[0] & 0x0F
    if out and out[0] & 0xF0 in (0xD0, 0xE0):  # versions 3, 4: 0xD0 / 0xE0 + LAST (0x08) + type
        return out[0] & 0x07
    return out[3] if len(out) > 3 else None


def raw_pty():
    master, slave = os.openpty()
    tty.setraw(master, termios.TCSANOW)
    tty.setraw(slave, termios.TCSANOW)
    return master, slave, os.ttyname(slave)


def relay(baud, stats_path, cut_every):
    byte_time = 10.0 / baud
    (ma, sa, da), (mb, sb, db) = raw_pty(), raw_pty()
    for fd in (ma, mb):
        os.set_blocking(fd, False)
    ab = Direction(ma, mb, byte_time, cut_every)
    ba = Direction(mb, ma, byte_time)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    print(f"a={da} b={db}", flush=True)
    while not stop:
        now = time.monotonic()
        waits = [t for t in (ab.next_time(), ba.next_time()) if t is not None]
        timeout = max(0.0, min(waits) - now) if waits else 0.05
        try:
            ready = select.select([ma, mb], [], [], timeout)[0]
        except InterruptedError:
            continue
        for fd, d in ((ma, ab), (mb, ba)):
            if fd in ready:
                try:
                    d.take(os.read(fd, 4096), time.monotonic())
                except (BlockingIOError, OSError):
                    pass  # no one holds the slave open yet
        now = time.monotonic()
        for d in (ab, ba):
            try:
                d.push(now)
            except (BlockingIOError, OSError):
                pass
    Path(stats_path).write_text(json.dumps({"a_to_b": ab.stats(), "b_to_a": ba.stats(),
                                            "baud": baud}))
    for fd in (ma, sa, mb, sb):
        os.close(fd)


class PacedLine:
    """The relay as a process: .a and .b are the two serial devices."""

    def __init__(self, baud, workdir, cut_every=0):
        self.stats_path = Path(workdir) / f"paced-line-{baud}.json"
        self.proc = subprocess.Popen(
            [sys.executable, __file__, "--baud", str(baud), "--stats", str(self.stats_path),
             "--cut-every", str(cut_every)], stdout=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline().split()
        self.a, self.b = (x.split("=", 1)[1] for x in line)

    def stop(self):
        """End the relay; returns its counts."""
        if self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(timeout=10)
        return json.loads(self.stats_path.read_text())


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--baud", type=int, required=True)
    ap.add_argument("--stats", required=True)
    ap.add_argument("--cut-every", type=int, default=0)
    a = ap.parse_args()
    relay(a.baud, a.stats, a.cut_every)
