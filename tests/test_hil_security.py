"""HIL link security (c_src/hil/PROTOCOL.md, "Keys, MACs and sessions"): a target
that listens beyond loopback needs a pre-shared key; with a key every frame
carries a keyed BLAKE2s MAC (checked here with Python's hashlib, not with the
project's C), frames without a valid one are dropped and counted on both ends,
and a running session cannot be taken over by another sender's HELLO until it
has been silent longer than the target's watchdog."""
import hashlib
import os
import socket
import struct
import subprocess
import threading
import time

import pytest

from support.build_lock import build_lock
from test_hil_support import (H, Target, UdpRelay, connect, frame, glueprobe,  # noqa: F401
                              glueprobe_hash, parse, targets, udp_to)
from test_hil_swap import inputs, run

FLAG_MAC, FLAG_BUSY = 0x10, 0x20
KEY = bytes(range(0x40, 0x60))  # 32 bytes


def key_file(tmp_path, key=KEY, mode=0o600, name="link.key"):
    path = tmp_path / name
    path.write_text(key.hex() + "\n")
    path.chmod(mode)
    return path


def seal(raw, key=KEY, flags_at=5):
    """A frame (v1; v2 with flags_at=1) with the MAC flag, its CRC redone, and
    the tag appended."""
    body = bytearray(raw[:-4])
    body[flags_at] |= FLAG_MAC
    import zlib
    body += struct.pack("<I", zlib.crc32(bytes(body)))
    return bytes(body) + hashlib.blake2s(bytes(body), key=key, digest_size=16).digest()


def unseal(data, key=KEY):
    """The frame without its tag, after checking the tag with hashlib."""
    body, tag = data[:-16], data[-16:]
    assert hashlib.blake2s(body, key=key, digest_size=16).digest() == tag, "MAC"
    f = parse(body)
    assert f["flags"] & FLAG_MAC
    return f


def recv(sock, timeout):
    sock.settimeout(timeout)
    try:
        return sock.recv(65536)
    except socket.timeout:
        return None


# ------------------------------------------------------------------ starting a target

def start_target(*args):
    return subprocess.run([str(glueprobe()["target"]), "--udp", "0", *map(str, args)],
                          capture_output=True, text=True, timeout=10)


def test_a_target_beyond_loopback_needs_a_key():
    r = start_target("--bind", "0.0.0.0")
    assert r.returncode == 2 and "--key-file" in r.stderr and "beyond loopback" in r.stderr, r


@pytest.mark.parametrize("content, mode, message", [
    (KEY.hex(), 0o644, "chmod 600"),
    ("not hex at all, not hex at all, not hex", 0o600, "no hex digit"),
    (KEY[:8].hex(), 0o600, "32 to 64 hex digits"),
    (None, 0o600, "cannot read the key file"),
])
def test_a_bad_key_file_is_refused_naming_it(tmp_path, content, mode, message):
    path = tmp_path / "k.key"
    if content is not None:
        path.write_text(content)
        path.chmod(mode)
    r = start_target("--bind", "0.0.0.0", "--key-file", path)
    assert r.returncode == 2 and message in r.stderr and str(path) in r.stderr, r.stderr


def test_keyed_frames_as_an_independent_reader_sees_them(targets, tmp_path):
    """hashlib's BLAKE2s makes and checks every tag; unkeyed and wrongly keyed
    frames get no reply, are counted, and the next valid frame is answered."""
    err = tmp_path / "target.err"
    t = targets(glueprobe()["target"], "--key-file", key_file(tmp_path), "--bind", "0.0.0.0",
                stderr_path=err)
    assert "MAC keyed-BLAKE2s on udp 0.0.0.0:" in t.banner
    s = udp_to(t)
    h = glueprobe_hash()
    hello = frame(1, 7, arg=h, text=b"GlueProbe")
    assert recv((s.send(hello), s)[1], 0.3) is None            # no MAC: dropped
    assert recv((s.send(seal(hello, key=bytes(32))), s)[1], 0.3) is None  # another key
    forged = bytearray(seal(hello))
    forged[-1] ^= 1                                              # a wrong tag
    assert recv((s.send(bytes(forged)), s)[1], 0.3) is None
    w = unseal(recv((s.send(seal(hello)), s)[1], 2.0))
    assert w["type"] == 2 and w["status"] == 0 and w["arg"] == h
    r = unseal(recv((s.send(seal(frame(3, 8, w["session"], values=(2.5, 1, 1, 1e9, 0.25, 0, 0, 0, 0),
                                          text=b"probe\0"))), s)[1], 2.0))
    assert (r["type"], r["seq"], r["status"]) == (7, 8, 0), r
    t.stop()
    text = err.read_text()
    assert text.count("without a valid MAC") == 3, text
    assert "no MAC" in text and "MAC mismatch" in text and "(3 so far, 3 without a valid MAC)" in text


@pytest.mark.parametrize("link", ["udp", "pty"])
def test_a_keyed_link_gives_the_in_process_bits(open_fmu, targets, tmp_path, link):
    paths = glueprobe()
    expected = run(open_fmu(paths["ref2"], instance_name="inproc"), n=200)
    k = key_file(tmp_path)
    t = targets(paths["target"], "--key-file", k, udp=link == "udp")
    proxy = open_fmu(paths[2], instance_name="proxy")
    connect(proxy, t, deadline=1.0, key_file=str(k))
    assert run(proxy, n=200) == expected
    for counter in ("missed_total", "corrupt_total", "stale_total", "auth_failed_total"):
        assert proxy.value(counter) == 0, counter


def test_a_proxy_without_the_key_is_told_what_to_set(open_fmu, targets, tmp_path):
    paths = glueprobe()
    t = targets(paths["target"], "--key-file", key_file(tmp_path))
    proxy = open_fmu(paths[2], instance_name="proxy")
    connect(proxy, t, setup_timeout=0.3)
    status = proxy.enter_init()
    assert (status if status else proxy.exit_init()) >= 3
    assert "set 'key_file'" in "\n".join(proxy.messages())


# ------------------------------------------------------------------ forged replies to the proxy

class ForgingRelay(UdpRelay):
    """Between proxy and target (UDP): before each real reply the proxy gets a
    copy with other values and a valid CRC but no MAC, or with another key's."""

    def __init__(self, target_port):
        super().__init__(target_port)
        self.forged = 0

    def run(self):
        import select
        import zlib
        while not self.stop:
            ready = select.select([self.front, self.back], [], [], 0.05)[0]
            if self.front in ready:
                data, self.proxy_addr = self.front.recvfrom(65536)
                self.back.send(data)
            if self.back in ready:
                data = self.back.recv(65536)
                if data[0] & 0xF0 in (0xC0, 0xD0, 0xE0):  # versions 2 to 4: alter it as bytes
                    reply = data[0] == 0xC7 or (data[0] & 0xF0 in (0xD0, 0xE0) and data[0] & 0x07 == 7)
                    if reply and data[1] & 0x04:  # a REPLY with outputs
                        body = bytearray(data[:-16 - 4])
                        body[1] &= ~FLAG_MAC
                        body[-1] ^= 0x01  # a bit of the last value
                        fake = bytes(body) + struct.pack("<I", zlib.crc32(body))
                        if self.forged % 2:
                            fake = seal(fake, key=bytes(32), flags_at=1)
                        self.front.sendto(fake, self.proxy_addr)
                        self.forged += 1
                    self.front.sendto(data, self.proxy_addr)
                    continue
                f = unseal(data)
                if f["type"] == 7 and f["values"]:
                    values = tuple(v + 1.0 for v in f["values"])
                    fake = frame(7, f["seq"], f["session"], f["time"], f["arg"], values,
                                 f["text"], f["status"], f["flags"] & ~FLAG_MAC)
                    if self.forged % 2:
                        fake = seal(fake, key=bytes(32))
                    self.front.sendto(fake, self.proxy_addr)
                    self.forged += 1
                self.front.sendto(data, self.proxy_addr)


def test_the_proxy_drops_and_counts_forged_replies(open_fmu, targets, tmp_path):
    paths = glueprobe()
    expected = run(open_fmu(paths["ref2"], instance_name="inproc"), n=100)
    k = key_file(tmp_path)
    t = targets(paths["target"], "--key-file", k)
    relay = ForgingRelay(t.port)
    relay.start()
    try:
        proxy = open_fmu(paths[2], instance_name="proxy")
        for name, value in (("port", relay.port), ("deadline", 1.0), ("key_file", str(k))):
            assert proxy.set(name, value) == 0
        assert run(proxy, n=100) == expected
        assert proxy.value("auth_failed_total") == relay.forged > 100
        assert proxy.value("corrupt_total") == proxy.value("missed_total") == 0
    finally:
        relay.stop = True
        relay.join()


# ------------------------------------------------------------------ no takeover

class HelloSender(threading.Thread):
    """Another sender on the same host: a valid HELLO every 5 ms (keyed if
    given a key), each with a new sequence number; collects the WELCOMEs."""

    def __init__(self, port, key=None):
        super().__init__(daemon=True)
        self.s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.s.connect(("127.0.0.1", port))
        self.key, self.replies, self.stop = key, [], False

    def run(self):
        seq = 1000
        while not self.stop:
            seq += 1
            hello = frame(1, seq, arg=glueprobe_hash(), text=b"GlueProbe")
            self.s.send(seal(hello, self.key) if self.key else hello)
            data = recv(self.s, 0.005)
            if data:
                self.replies.append(unseal(data, self.key) if self.key else parse(data))
            time.sleep(0.005)


@pytest.mark.parametrize("keyed", [False, True], ids=["loopback", "key"])
def test_a_running_session_is_not_taken_over(open_fmu, targets, tmp_path, keyed):
    paths = glueprobe()
    expected = run(open_fmu(paths["ref2"], instance_name="inproc"), n=300)
    k = key_file(tmp_path)
    t = targets(paths["target"], *(["--key-file", k] if keyed else []))
    proxy = open_fmu(paths[2], instance_name="proxy")
    connect(proxy, t, deadline=1.0, **({"key_file": str(k)} if keyed else {}))
    sender = HelloSender(t.port, KEY if keyed else None)
    proxy.set("k", 2.0)
    proxy.set("x0", 0.125)
    assert proxy.enter_init() == 0 and proxy.exit_init() == 0, proxy.messages()
    sender.start()
    time.sleep(0.05)
    rows = []
    try:
        for i in range(300):  # the run of test_hil_swap.run, after its initialization
            u, flag = inputs(i)
            proxy.set("u", u)
            proxy.set("flag", flag)
            rows.append([proxy.value(n) for n in ("y", "x", "flag_out", "steps")])
            assert proxy.do_step(i * H, H) == 0, proxy.messages()
            rows.append([proxy.value(n) for n in ("y", "x", "flag_out", "steps")])
            if i == 150:
                assert proxy.set("k", -1.5) == 0
            time.sleep(0.001)
        refused = list(sender.replies)
        # the proxy falls silent: after the watchdog (0.1 s) the other sender gets in
        deadline = time.monotonic() + 5.0
        while not any(r["status"] == 0 for r in sender.replies[len(refused):]):
            assert time.monotonic() < deadline, "the silent session was never released"
            time.sleep(0.02)
    finally:
        sender.stop = True
        sender.join()
    assert rows == expected, "the run differs from the in-process run"
    assert len(refused) > 20
    assert all(r["type"] == 2 and r["status"] == 3 and r["flags"] & FLAG_BUSY for r in refused)
    for counter in ("missed_total", "stale_total", "resync_total", "auth_failed_total"):
        assert proxy.value(counter) == 0, counter


def test_a_second_proxy_waits_for_the_first_to_fall_silent(open_fmu, targets):
    """Two runs back to back on one target: the second's handshake is refused
    as busy until the first has been silent for the watchdog, then it gets in
    within its setup_timeout, without a message."""
    paths = glueprobe()
    t = targets(paths["target"])
    first = open_fmu(paths[2], instance_name="first")
    connect(first, t, deadline=1.0)
    assert first.enter_init() == 0 and first.exit_init() == 0
    assert first.do_step(0.0, H) == 0
    t0 = time.monotonic()
    second = open_fmu(paths[2], instance_name="second")
    connect(second, t, deadline=1.0, setup_timeout=2.0)
    assert second.enter_init() == 0 and second.exit_init() == 0, second.messages()
    assert time.monotonic() - t0 >= 0.1 - 0.01  # not before the first fell silent
    assert first.do_step(H, H) != 0 or first.value("missed_total") >= 1  # the first lost it


# ------------------------------------------------------------------ the firmware on its UART

def test_the_firmware_with_a_key_drops_unkeyed_frames_and_refuses_takeover(tmp_path):
    """A firmware image built with a key (build_firmware.py --key-file) in QEMU:
    hashlib checks its WELCOME's tag; an unkeyed HELLO gets no reply and is
    counted; a second HELLO while the session runs is refused as busy; and the
    proxy with the same key file runs 5.1 with the in-process bits."""
    from support import qemu_firmware as qf
    why = qf.missing()
    if why:
        pytest.skip(f"HIL firmware tests: {why}")
    import sys
    import orchestration as co
    from test_hil_firmware import CONFIGS, MODELS, Wire, interface
    from test_hil_support import HIL_FMUS, ROOT, build_hil
    k = key_file(tmp_path)
    out = tmp_path / "fw"
    with build_lock():
        r = subprocess.run([sys.executable, str(qf.BUILD), str(MODELS / "PIDScheduler"), "--out",
                            str(out), "--werror", "--boards", "qemu", "--key-file", str(k)],
                           capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    build_hil(MODELS / "PIDScheduler", out=HIL_FMUS)
    h, config, inputs = interface("PIDScheduler")
    fw = qf.QemuTarget(out / "PIDScheduler-qemu.elf", tmp_path / "qemu-raw")
    try:
        assert fw.wait_debug("MAC keyed BLAKE2s"), fw.debug()
        w = Wire(fw.fd)
        w.frame(frame(1, 1, arg=h, text=b"PIDScheduler"))          # no MAC
        w.frame(seal(frame(1, 2, arg=h, text=b"PIDScheduler"), key=bytes(32)))  # another key
        w.frame(seal(frame(1, 3, arg=h, text=b"PIDScheduler")))
        raw = w.raw_reply()
        welcome = unseal(raw)
        assert welcome["type"] == 2 and welcome["status"] == 0 and welcome["seq"] == 3
        w.frame(seal(frame(1, 4, arg=h, text=b"PIDScheduler")))     # another proxy, at once
        busy = unseal(w.raw_reply())
        assert busy["status"] == 3 and busy["flags"] & FLAG_BUSY, busy
        assert fw.wait_debug(r"(?s)no MAC.*MAC mismatch.*refused a HELLO"), fw.debug()
        # the raw session falls silent: the proxy's handshake gets in after the watchdog
        config = CONFIGS / "paper_5_1_gaham.toml"
        ref = co.run(config, out=False, stop=1.008)
        swapped = co.run(qf.proxy_config(tmp_path, config, "pid", "PIDScheduler", fw.device,
                                         key_file=str(k)), out=False, stop=1.008)
        assert ref.status == swapped.status == "completed"
        diff = qf.differences(ref, swapped)
        assert all(n == 0 for n, _ in diff.values()), diff
    finally:
        fw.stop()
