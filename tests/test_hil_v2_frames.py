"""Protocol version 2 (c_src/hil/PROTOCOL.md) read and written by an
independent Python implementation of that page, against the Linux
hil-target: the negotiation at HELLO, a version range the target does not
speak refused naming both, and the compact frames of INIT, OUTPUTS with a
step ahead, KEEP and STEP, every value decoded to the bits the model gives."""
import socket
import struct
import zlib

from test_hil_support import H, frame, glueprobe, glueprobe_hash, parse, talk, targets  # noqa: F401

FLAG_V2, FLAG_AHEAD, FLAG_KEEP, FLAG_HAS_OUTPUTS = 0x80, 0x40, 0x01, 0x04
F_TIME, F_H, F_TA, F_BASE, F_TEXT = 0x08, 0x10, 0x20, 0x40, 0x80


def v2_frame(ftype, seq, session, values=(), time_=None, h=None, flags=0, base=None, keep=None):
    """A version 2 request, every value whole (encoding 15), times given."""
    fields = (F_TIME if time_ is not None else 0) | (F_H if h is not None else 0)
    fields |= F_BASE if base is not None else 0
    flags |= FLAG_KEEP if keep is not None else 0
    body = bytes([0xC0 | ftype, flags, fields]) + struct.pack("<IH", seq, session & 0xFFFF)
    if keep is not None:
        body += bytes([keep & 0xFF])
    if base is not None:
        body += bytes([base & 0xFF])
    if time_ is not None:
        body += struct.pack("<d", time_)
    if h is not None:
        body += struct.pack("<d", h)
    body += bytes([len(values)]) + bytes([0xFF] * (len(values) // 2) + [0x0F] * (len(values) % 2))
    body += b"".join(struct.pack("<d", v) for v in values)
    return body + struct.pack("<I", zlib.crc32(body))


def v2_parse(data, base_values=None):
    """A version 2 reply: its fields and values (bases: the outputs it refers to)."""
    assert struct.unpack("<I", data[-4:])[0] == zlib.crc32(data[:-4]), "CRC"
    assert data[0] & 0xF0 == 0xC0
    ftype, flags, fields = data[0] & 0x0F, data[1], data[2]
    seq, session = struct.unpack_from("<IH", data, 3)
    p, out = 9, {"type": ftype, "flags": flags, "status": fields & 7, "seq": seq,
                 "session": session}
    if flags & FLAG_AHEAD:
        out["ahead_status"], p = data[p], p + 1
    if fields & F_BASE:
        out["base"], p = data[p], p + 1
    n, p = data[p], p + 1
    codes = [(data[p + i // 2] >> (4 * (i % 2))) & 15 for i in range(n)]
    p += (n + 1) // 2
    values = []
    for i, c in enumerate(codes):
        ref = struct.unpack("<Q", struct.pack("<d", base_values[i]))[0] if base_values else None
        size = {0: 0, 1: 1, 2: 2, 3: 4, 4: 4, 15: 8}.get(c, c - 4)
        raw = data[p:p + size]
        p += size
        if c == 0:
            x = base_values[i]
        elif c in (1, 2, 3):
            x = float(int.from_bytes(raw, "little", signed=True))
        elif c == 4:
            x = struct.unpack("<f", raw)[0]
        elif c == 15:
            x = struct.unpack("<d", raw)[0]
        else:  # the low bytes of the XOR with the base value
            x = struct.unpack("<d", struct.pack("<Q", ref ^ int.from_bytes(raw, "little")))[0]
        values.append(x)
    out["values"] = tuple(values)
    if fields & F_TEXT:
        tl = struct.unpack_from("<H", data, p)[0]
        out["text"], p = data[p + 2:p + 2 + tl], p + 2 + tl
    assert p == len(data) - 4, "lengths"
    return out


def test_a_hello_for_another_protocol_version_is_refused_naming_both(targets):
    t = targets(glueprobe()["target"])
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(("127.0.0.1", t.port))
    w = talk(s, frame(1, 7, arg=glueprobe_hash(), text=b"GlueProbe", values=(3.0, 3.0)))
    assert w["type"] == 2 and w["status"] == 3 and w["session"] == 0
    assert b"the proxy speaks 3 to 3, this target 1 to 2" in w["text"], w["text"]


def test_version_2_frames_against_the_target(targets):
    t = targets(glueprobe()["target"])
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(("127.0.0.1", t.port))
    s.settimeout(1.0)
    w = talk(s, frame(1, 7, arg=glueprobe_hash(), text=b"GlueProbe", values=(1.0, 2.0),
                      flags=FLAG_V2))
    assert w["status"] == 0 and w["flags"] & FLAG_V2, w
    sid = w["session"]
    assert sid & 0xFFFF
    # CONFIG as in test_hil_support (parameters k, n, mode, discard_after, x0; safe outputs)
    s.send(v2_frame(3, 8, sid, values=(2.5, 1, 1, 1e9, 0.25, 0, 0, 0, 0)))
    # GlueProbe's String parameter goes in the text: a CONFIG without it is refused
    r = v2_parse(s.recv(65536))
    assert r["type"] == 7 and r["seq"] == 8
    s.send(frame(3, 9, sid, values=(2.5, 1, 1, 1e9, 0.25, 0, 0, 0, 0), text=b"probe\0"))
    # a version 1 frame in a version 2 session is still read (the first byte tells)
    assert v2_parse(s.recv(65536))["status"] == 0
    s.send(v2_frame(4, 10, sid, values=(0.5, 0), time_=0.0))  # INIT
    r = v2_parse(s.recv(65536))
    init = (2.5 * 0.5 + 0.25, 0.25, 0, 0)
    assert r["status"] == 0 and r["flags"] & FLAG_HAS_OUTPUTS and r["values"] == init, r
    # OUTPUTS with a step ahead, relative to the INIT (base 10): same inputs, as values whole
    s.send(v2_frame(5, 11, sid, values=(0.5, 1), time_=0.0, h=H, flags=FLAG_AHEAD, base=10))
    r = v2_parse(s.recv(65536), init)
    assert r["base"] == 10 and r["flags"] & FLAG_AHEAD and r["ahead_status"] == 0, r
    assert r["values"] == (2.5 * 0.5 + 0.25, 0.25, 1, 0), r  # flag_out follows the input flag
    # the step ahead is kept: the next request's STEP-less OUTPUTS sees the stepped state
    x = 0.25 + H * 0.5
    s.send(v2_frame(5, 12, sid, values=(0.5, 1), time_=H, flags=0, keep=11, base=11))
    out = v2_parse(s.recv(65536), r["values"])
    assert out["values"][:2] == (2.5 * 0.5 + x, x), out
    # not kept: a second step ahead is undone by the next request, which steps instead
    s.send(v2_frame(5, 13, sid, values=(0.5, 1), time_=H, h=H, flags=FLAG_AHEAD, base=12))
    r = v2_parse(s.recv(65536), out["values"])
    s.send(v2_frame(6, 14, sid, values=(0.5, 1), time_=H, h=H, base=13))  # STEP from H
    r = v2_parse(s.recv(65536), r["values"])
    x2 = x + H * 0.5
    assert r["status"] == 0 and r["values"][:2] == (2.5 * 0.5 + x2, x2), r  # one step, not two
