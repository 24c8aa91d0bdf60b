"""HIL test support (used by the other test_hil_*.py files) and the tests of
what build_hil.py generates: the proxy's interface is the controller's, and
the frames on the wire follow c_src/hil/PROTOCOL.md as read by an independent
implementation here (struct + zlib.crc32 + a COBS written from the paper)."""
import math
import os
import socket
import struct
import subprocess
import sys
import threading
import time
import zlib
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from support.build_lock import build_lock
from support.fmu_harness import Fmu

ROOT = Path(__file__).resolve().parents[1]
HIL_BUILD = ROOT / "build" / "hil"
HIL_TEST_FMUS = HIL_BUILD / "test-fmus"
HIL_FMUS = ROOT / "fmus" / "hil"
TEST_MODELS = ROOT / "tests" / "fixture_fmus"
H = 0.012

_built = set()


def build_hil(controller_dir, out=HIL_TEST_FMUS, target_dir=HIL_BUILD, sanitize=False):
    """Proxy FMUs and hil-target of a controller, built if out of date."""
    key = (str(controller_dir), str(out), sanitize)
    if key not in _built:
        cmd = [sys.executable, str(ROOT / "c_src" / "hil" / "build_hil.py"), str(controller_dir),
               "--out", str(out), "--target-dir", str(target_dir), "--werror",
               "--build-dir", str(HIL_BUILD / ("asan-gen" if sanitize else "gen"))]
        with build_lock():
            r = subprocess.run(cmd + (["--sanitize"] if sanitize else []), capture_output=True,
                               text=True, cwd=ROOT)
        assert r.returncode == 0, r.stderr
        _built.add(key)
    name = Path(controller_dir).name
    return {2: Path(out) / f"{name}Proxy.fmu", 3: Path(out) / "fmi3" / f"{name}Proxy.fmu",
            "target": Path(target_dir) / f"hil-target-{name}"}


ASAN = os.environ.get("VSA_HIL_ASAN") == "1"  # set by test_hil_sanitizer.py


def glueprobe():
    paths = (build_hil(TEST_MODELS / "GlueProbe", out=HIL_BUILD / "asan-fmus",
                       target_dir=HIL_BUILD / "asan", sanitize=True) if ASAN
             else build_hil(TEST_MODELS / "GlueProbe"))
    ref = ROOT / "build" / "test-fmus" / "GlueProbe.fmu"
    with build_lock():
        if not ref.is_file():
            subprocess.run([sys.executable, str(ROOT / "c_src" / "tools" / "build_fmu.py"),
                            str(TEST_MODELS / "GlueProbe"), "--out", str(ROOT / "build" / "test-fmus"),
                            "--werror", "--build-dir", str(ROOT / "build" / "test-fmu")],
                           check=True, capture_output=True, cwd=ROOT)
    paths["ref2"], paths["ref3"] = ref, ref.parent / "fmi3" / "GlueProbe.fmu"
    return paths


class Target:
    """A running hil-target process. udp: port 0 picks a free one (see .port);
    serial: a pseudo-terminal pair, the target on the master side, .device is
    the slave a proxy opens as its serial port."""

    def __init__(self, binary, *args, udp=True, port=0, fault_log=None, stderr_path=None):
        self.binary, self.args, self.fault_log = Path(binary), list(args), fault_log
        self.stderr_path = stderr_path
        self.master = None
        if udp:
            self._start(["--udp", str(port)])
        else:
            self.master, slave = os.openpty()
            self.device = os.ttyname(slave)
            os.close(slave)
            self._start(["--serial-fd", str(self.master)], pass_fds=(self.master,))

    def _start(self, link, pass_fds=()):
        extra = ["--fault-log", str(self.fault_log)] if self.fault_log else []
        self.err = open(self.stderr_path, "a") if self.stderr_path else subprocess.DEVNULL
        self.proc = subprocess.Popen([str(self.binary), *link, *self.args, *extra],
                                     stdout=subprocess.PIPE, stderr=self.err, text=True,
                                     pass_fds=pass_fds)
        self.banner = self.proc.stdout.readline().strip()
        assert self.banner.startswith("hil-target"), f"target did not start: {self.banner!r}"
        if link[0] == "--udp":
            self.port = int(self.banner.rsplit(":", 1)[1])

    def restart(self):
        """Start again on the same UDP port (after a kill)."""
        self._start(["--udp", str(self.port)])

    def kill(self):
        self.proc.kill()
        self.proc.wait()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.kill()
        if self.master is not None:
            os.close(self.master)
            self.master = None
        if self.stderr_path:
            self.err.close()

    def faults(self):
        """Lines of the fault log: (kind, step number, seq)."""
        if not self.fault_log or not Path(self.fault_log).exists():
            return []
        return [(k, int(n), int(s)) for k, n, s, _ in
                (line.split() for line in Path(self.fault_log).read_text().splitlines())]


@pytest.fixture
def targets():
    started = []

    def _start(*a, **kw):
        t = Target(*a, **kw)
        started.append(t)
        return t

    yield _start
    for t in started:
        t.stop()


def connect(proxy, target, **params):
    """Point a proxy at a target (udp or serial) and set more parameters."""
    if target.master is None:
        proxy.set("port", target.port)
    else:
        proxy.set("transport", "serial")
        proxy.set("device", target.device)
    for name, value in params.items():
        assert proxy.set(name, value) == 0, proxy.messages()


class UdpRelay(threading.Thread):
    """A thread between a proxy (which sends to .port) and a UDP target; the
    subclass's run() moves the datagrams: .front faces the proxy (its address in
    .proxy_addr once it sent), .back the target; stop = True ends it."""

    def __init__(self, target_port):
        super().__init__(daemon=True)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.port = self.front.getsockname()[1]
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.connect(("127.0.0.1", target_port))
        self.proxy_addr, self.stop = None, False


def udp_to(target, timeout=None):
    """A UDP socket connected to a target's port (timeout: for its recv, s)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(("127.0.0.1", target.port))
    s.settimeout(timeout)
    return s


def free_udp_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


# ---------------------------------------------------------------- the generated interface

@pytest.mark.parametrize("version", [2, 3])
def test_proxy_has_the_controllers_interface(version):
    paths = glueprobe()
    ctrl = read_model_description(str(paths["ref2" if version == 2 else "ref3"]))
    proxy = read_model_description(str(paths[version]))
    pv = {v.name: v for v in proxy.modelVariables}
    for v in ctrl.modelVariables:
        if v.causality not in ("parameter", "input", "output") and v.variability != "constant":
            continue
        p = pv[v.name]
        for attr in ("valueReference", "type", "causality", "variability", "start", "min", "max",
                     "unit", "displayUnit", "description"):
            assert getattr(p, attr) == getattr(v, attr), (v.name, attr)
    for name in ("link_ok", "rtt", "missed_total", "missed_consecutive", "corrupt_total",
                 "stale_total", "transport", "host", "port", "device", "baud", "deadline",
                 "on_miss", "max_missed", "safe_y", "safe_x", "safe_steps", "safe_flag_out"):
        assert name in pv, name
    assert pv["deadline"].start == "0.005" and pv["host"].start == "127.0.0.1"
    assert pv["transport"].start in ("1", 1) and pv["on_miss"].start in ("1", 1)
    # the same feedthrough structure
    deps = lambda md: {u.variable.name: sorted(d.name for d in u.dependencies or [])  # noqa: E731
                       for u in md.outputs}
    ctrl_deps, proxy_deps = deps(ctrl), deps(proxy)
    assert all(proxy_deps[n] == d for n, d in ctrl_deps.items() if d), (ctrl_deps, proxy_deps)


def test_every_proxy_passes_fmpy_validate():
    paths = [p for p in (glueprobe()[2], glueprobe()[3])] + sorted(HIL_FMUS.glob("*.fmu")) + \
        sorted((HIL_FMUS / "fmi3").glob("*.fmu"))
    for p in paths:
        assert validate_fmu(str(p)) == [], p


def test_controller_with_a_clashing_name_is_refused(tmp_path):
    src = (TEST_MODELS / "GlueProbe" / "model.toml").read_text()
    folder = tmp_path / "Clash"
    folder.mkdir()
    (folder / "model.c").write_text((TEST_MODELS / "GlueProbe" / "model.c").read_text())
    (folder / "model.h").write_text((TEST_MODELS / "GlueProbe" / "model.h").read_text())
    (folder / "model.toml").write_text(src.replace('name = "GlueProbe"', 'name = "Clash"')
                                       .replace('name = "x0"', 'name = "deadline"'))
    r = subprocess.run([sys.executable, str(ROOT / "c_src" / "hil" / "build_hil.py"), str(folder),
                        "--out", str(tmp_path / "out"), "--target-dir", str(tmp_path / "out"),
                        "--build-dir", str(tmp_path / "b")], capture_output=True, text=True)
    assert r.returncode == 1
    assert "variable 'deadline' clashes with a variable of the HIL proxy" in r.stderr


# ---------------------------------------------------------------- the wire, read independently

HEADER = struct.Struct("<HBBBBHIIdQ")  # PROTOCOL.md "Frame layout"


def frame(ftype, seq, session=0, time_=0.0, arg=0, values=(), text=b"", status=0, flags=0):
    body = HEADER.pack(0x4856, 1, ftype, status, flags, len(values), session, seq, time_, arg)
    body += struct.pack(f"<{len(values)}d", *values) + struct.pack("<H", len(text)) + text
    return body + struct.pack("<I", zlib.crc32(body))


def parse(data):
    assert struct.unpack("<I", data[-4:])[0] == zlib.crc32(data[:-4]), "CRC"
    magic, ver, ftype, status, flags, n, session, seq, t, arg = HEADER.unpack_from(data)
    assert (magic, ver) == (0x4856, 1)
    values = struct.unpack_from(f"<{n}d", data, HEADER.size)
    (tl,) = struct.unpack_from("<H", data, HEADER.size + 8 * n)
    text = data[HEADER.size + 8 * n + 2:HEADER.size + 8 * n + 2 + tl]
    assert len(data) == HEADER.size + 8 * n + 2 + tl + 4
    return dict(type=ftype, status=status, flags=flags, session=session, seq=seq, time=t, arg=arg,
                values=values, text=text)


def cobs_encode(data):
    out, block = bytearray(), bytearray()
    for b in data:
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
            if len(block) == 254:
                out += b"\xff" + block
                block = bytearray()
    return bytes(out + bytes([len(block) + 1]) + block)


def cobs_decode(data):
    out, i = bytearray(), 0
    while i < len(data):
        code = data[i]
        out += data[i + 1:i + code]
        i += code
        if code < 255 and i < len(data):
            out.append(0)
    return bytes(out)


def quantum_rule(var, by_name):
    """A quantized variable's (numerator, parameter vr) from its model.toml `quantum`
    (PROTOCOL.md, "Version 2"): a number, or "2*pi/<parameter>"."""
    q = var["quantum"]
    if isinstance(q, (int, float)):
        return float(q), 0
    num, per = (x.strip() for x in q.split("/"))
    return (2 * math.pi if num == "2*pi" else float(num)), by_name[per]["vr"]


def glueprobe_hash(folder=TEST_MODELS / "GlueProbe"):
    """The interface hash of PROTOCOL.md over a model.toml (GlueProbe's), in Python."""
    import tomllib
    d = tomllib.loads((Path(folder) / "model.toml").read_text())
    types = {"Real": 0, "Integer": 1, "Boolean": 2, "String": 3, "Enumeration": 4}
    caus = {"parameter": 0, "input": 2, "output": 3}
    by_name = {v["name"]: v for v in d["var"]}
    h = 0xcbf29ce484222325

    def fnv(h, data):
        for b in data:
            h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
        return h

    h = fnv(h, b"\x01")
    for v in sorted(d["var"], key=lambda v: v["vr"]):
        if v["causality"] not in caus or v.get("variability") == "constant":
            continue
        h = fnv(h, struct.pack("<IBB", v["vr"], types[v["type"]], caus[v["causality"]]))
        h = fnv(h, v["name"].encode() + b"\0")
        if "quantum" in v:
            h = fnv(h, b"Q" + struct.pack("<dI", *quantum_rule(v, by_name)))
        if "wire_relation" in v:  # "a" or "a - b": the inputs' vrs (0: none)
            ops = [by_name[n.strip()]["vr"] for n in v["wire_relation"].split("-")] + [0]
            h = fnv(h, b"R" + struct.pack("<II", ops[0], ops[1]))
    return h


def talk(sock, data, timeout=1.0):
    sock.send(data)
    sock.settimeout(timeout)
    return parse(sock.recv(65536))


def test_target_speaks_the_documented_frames_over_udp(targets):
    t = targets(glueprobe()["target"])
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(("127.0.0.1", t.port))
    h = glueprobe_hash()
    assert f"interface {h:016x}" in t.banner
    w = talk(s, frame(1, 7, arg=h, text=b"GlueProbe"))
    assert w["type"] == 2 and w["status"] == 0 and w["arg"] == h and w["text"] == b"GlueProbe"
    sid = w["session"]
    assert sid != 0
    # CONFIG: params k, n, mode, discard_after, x0 (vr order), safe y, x, flag_out, steps; label
    r = talk(s, frame(3, 8, sid, values=(2.5, 1, 1, 1e9, 0.25, 0, 0, 0, 0), text=b"probe\0"))
    assert (r["type"], r["seq"], r["status"]) == (7, 8, 0), r
    r = talk(s, frame(4, 9, sid, 0.0, values=(0.5, 0)))  # INIT: inputs u, flag
    assert r["status"] == 0 and r["flags"] & 4 and r["values"] == (2.5 * 0.5 + 0.25, 0.25, 0, 0)
    step = struct.unpack("<Q", struct.pack("<d", H))[0]
    r = talk(s, frame(6, 10, sid, 0.0, step, values=(0.5, 1)))  # STEP
    x = 0.25 + H * 0.5
    assert r["status"] == 0 and r["values"] == (2.5 * 0.5 + x, x, 1, 1)
    # a repeated request is answered from the cache: the controller does not step twice
    r2 = talk(s, frame(6, 10, sid, 0.0, step, values=(0.5, 1)))
    assert r2 == r
    # a corrupted request is dropped without a reply
    bad = bytearray(frame(6, 11, sid, H, step, values=(0.5, 1)))
    bad[20] ^= 0x10
    s.send(bytes(bad))
    s.settimeout(0.2)
    with pytest.raises(socket.timeout):
        s.recv(65536)
    # an unknown session is told to handshake again
    r = talk(s, frame(6, 12, sid + 1, H, step, values=(0.5, 1)))
    assert r["status"] == 3 and r["flags"] & 1 and b"handshake again" in r["text"]
    # a bad parameter is refused with the model's own message
    r = talk(s, frame(3, 13, sid, values=(5000.0, 1, 1, 1e9, 0.25, 0, 0, 0, 0), text=b"probe\0"))
    assert r["status"] == 3 and b"|k| must be <= 1000" in r["text"]
    # a target for another interface refuses the handshake
    w = talk(s, frame(1, 14, arg=h ^ 1, text=b"Other"))
    assert w["type"] == 2 and w["status"] == 3
    s.close()


def test_target_speaks_cobs_over_a_pty(targets):
    t = targets(glueprobe()["target"], udp=False)
    fd = os.open(t.device, os.O_RDWR | os.O_NOCTTY)
    try:
        import termios
        import tty
        tty.setraw(fd, termios.TCSANOW)
        os.write(fd, cobs_encode(frame(1, 1, arg=glueprobe_hash(), text=b"GlueProbe")) + b"\0")
        buf, deadline = b"", time.monotonic() + 2.0
        while b"\0" not in buf and time.monotonic() < deadline:
            import select
            if select.select([fd], [], [], 0.1)[0]:
                buf += os.read(fd, 4096)
        w = parse(cobs_decode(buf[:buf.index(b"\0")]))
        assert w["type"] == 2 and w["status"] == 0 and w["session"] != 0
    finally:
        os.close(fd)


def test_cobs_of_this_file_matches_the_paper_examples():
    """Cheshire & Baker's examples, so the Python COBS used above is right."""
    assert cobs_encode(b"\x00") == b"\x01\x01"
    assert cobs_encode(b"\x11\x22\x00\x33") == b"\x03\x11\x22\x02\x33"
    assert cobs_encode(bytes(range(1, 255))) == b"\xff" + bytes(range(1, 255)) + b"\x01"
    for data in (b"", b"\x00\x00", bytes(range(256)) * 3):
        assert cobs_decode(cobs_encode(data)) == data
