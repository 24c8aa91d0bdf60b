"""Protocol version 3 (c_src/hil/PROTOCOL.md, "Version 3") written and read by
an independent Python implementation of that page, against the Linux
hil-target: the WELCOME names version 3; requests and replies predicted from
their base's history (constant, linear, quadratic in the integers of the 64
bits), the implied references (LAST) and counts (N_BASE); every value the
target computes from the inputs it decoded arrives as the model's own bits."""
import struct
import zlib

from test_hil_support import H, frame, glueprobe, glueprobe_hash, talk, targets, udp_to  # noqa: F401

FLAG_V2, FLAG_HAS_OUTPUTS, FLAG_N_BASE = 0x80, 0x04, 0x80
F_TIME, F_H, F_BASE = 0x08, 0x10, 0x40
LAST = 0x08
M64 = (1 << 64) - 1


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def double(u):
    return struct.unpack("<d", struct.pack("<Q", u & M64))[0]


class Base:
    """An exchange both ends hold: its values and up to two earlier ones (the
    base its request named, and that one's), newest first."""

    def __init__(self, seq, values, history=()):
        self.seq, self.values, self.history = seq, tuple(values), tuple(history)[:2]

    def after(self, seq, values):
        """The exchange made on this base."""
        return Base(seq, values, (self.values,) + self.history)

    def predict(self, i):
        h = [bits(self.values[i])] + [bits(v[i]) for v in self.history]
        if len(h) == 3:
            return (3 * h[0] - 3 * h[1] + h[2]) & M64
        if len(h) == 2:
            return (2 * h[0] - h[1]) & M64
        return h[0]


def encode_value(x, base, i):
    """(code, bytes): equal to the base (0), the residual to the prediction in
    1 to 7 bytes (5 to 11), or the float64 (15)."""
    u = bits(x)
    if base is not None:
        if u == bits(base.values[i]):
            return 0, b""
        r = (u - base.predict(i)) & M64
        r = r - (1 << 64) if r >> 63 else r
        for k in range(1, 8):
            if -(1 << (8 * k - 1)) <= r < (1 << (8 * k - 1)):
                return 4 + k, (r & ((1 << (8 * k)) - 1)).to_bytes(k, "little")
    return 15, struct.pack("<d", x)


def v3_request(ftype, seq, session, values, time_, h=None, base=None):
    """A version 3 request; relative to base, whose references are implied when
    it is the request just before (LAST), and its count too (N_BASE)."""
    last = base is not None and (base.seq & 0xFF) == ((seq - 1) & 0xFF)
    flags = FLAG_N_BASE if base is not None and len(base.values) == len(values) else 0
    fields = F_TIME | (F_H if h is not None else 0) | (F_BASE if base is not None else 0)
    body = bytes([0xD0 | (LAST if last else 0) | ftype, flags, fields])
    body += struct.pack("<IH", seq, session & 0xFFFF)
    if base is not None and not last:
        body += bytes([base.seq & 0xFF])
    body += struct.pack("<d", time_) + (struct.pack("<d", h) if h is not None else b"")
    if not flags & FLAG_N_BASE:
        body += bytes([len(values)])
    coded = [encode_value(x, base, i) for i, x in enumerate(values)]
    nibbles = [c for c, _ in coded] + [0]
    body += bytes(nibbles[i] | nibbles[i + 1] << 4 for i in range(0, len(values), 2))
    body += b"".join(raw for _, raw in coded)
    return body + struct.pack("<I", zlib.crc32(body))


def reply_header(data, tag, base, request=None):
    """A version 3 or 4 reply's CRC and header (tag: 0xD0 or 0xE0): the fields,
    where the values' codes begin, and how many values. request: version 4's
    request number, whose low 8 bits alone a reply with LAST on a base carries, its
    CRC computed over the whole number and then the frame's bytes."""
    assert data[0] & 0xF7 == tag | 0x07, hex(data[0])  # tag + REPLY, LAST or not
    flags, fields = data[1], data[2]
    short = request is not None and data[0] & LAST and fields & F_BASE
    prefix = zlib.crc32(struct.pack("<I", request)) if short else 0
    assert struct.unpack("<I", data[-4:])[0] == zlib.crc32(data[:-4], prefix), "CRC"
    out = {"status": fields & 7, "flags": flags, "last": bool(data[0] & LAST)}
    if request is not None and out["last"] and fields & F_BASE:
        assert data[3] == request & 0xFF, (data[3], request)
        out["seq"], p = request, 6
    else:
        out["seq"], _ = struct.unpack_from("<IH", data, 3)
        p = 9
    if fields & F_BASE and not out["last"]:
        assert data[p] == base.seq & 0xFF
        p += 1
    assert bool(fields & F_BASE) == (base is not None)
    if flags & FLAG_N_BASE:
        return out, p, len(base.values)
    return out, p + 1, data[p]


def v3_reply(data, base=None):
    """A version 3 reply to a request made on base (None: whole values)."""
    out, p, n = reply_header(data, 0xD0, base)
    codes = [(data[p + i // 2] >> (4 * (i % 2))) & 15 for i in range(n)]
    p += (n + 1) // 2
    values = []
    for i, c in enumerate(codes):
        assert c in (0, 15) or 5 <= c <= 11 or c in (1, 2, 3, 4), c
        size = {0: 0, 1: 1, 2: 2, 3: 4, 4: 4, 15: 8}.get(c, c - 4)
        raw, p = data[p:p + size], p + size
        if c == 0:
            values.append(base.values[i])
        elif c in (1, 2, 3):
            values.append(float(int.from_bytes(raw, "little", signed=True)))
        elif c == 4:
            values.append(struct.unpack("<f", raw)[0])
        elif c == 15:
            values.append(struct.unpack("<d", raw)[0])
        else:  # the residual, sign-extended, added to the prediction
            values.append(double(base.predict(i) + int.from_bytes(raw, "little", signed=True)))
    assert p == len(data) - 4, "lengths"
    out["codes"], out["values"] = tuple(codes), tuple(values)
    return out


def test_version_3_frames_against_the_target(targets):  # noqa: F811
    t = targets(glueprobe()["target"])
    s = udp_to(t, timeout=1.0)
    w = talk(s, frame(1, 7, arg=glueprobe_hash(), text=b"GlueProbe", values=(1.0, 3.0),
                      flags=FLAG_V2))
    assert w["status"] == 0 and w["flags"] & FLAG_V2 and w["values"] == (3.0,), w
    sid = w["session"]
    k, x0 = 2.5, 0.25  # CONFIG as in test_hil_support (k, n, mode, discard_after, x0; safe outputs)
    s.send(frame(3, 8, sid, values=(k, 1, 1, 1e9, x0, 0, 0, 0, 0), text=b"probe\0"))
    assert v3_reply(s.recv(65536))["status"] == 0
    u0 = 0.5
    s.send(v3_request(4, 9, sid, (u0, 0.0), 0.0))  # INIT, whole values
    r = v3_reply(s.recv(65536))
    assert r["status"] == 0 and r["flags"] & FLAG_HAS_OUTPUTS and r["values"][:2] == (k * u0 + x0, x0), r
    inputs, outputs = Base(9, (u0, 0.0)), Base(9, r["values"])
    x, time_, residuals = x0, 0.0, set()
    # STEPs on the last exchange (LAST, N_BASE), the inputs moving smoothly, then one
    # named by its byte (the request before it was lost: seq 16 is skipped)
    for seq in (10, 11, 12, 13, 14, 15, 17):
        u = 0.5 + 0.01 * (seq - 9) + 1e-4 * (seq - 9) ** 2
        req_in = (u, 0.0)
        s.send(v3_request(6, seq, sid, req_in, time_, H, base=inputs))
        r = v3_reply(s.recv(65536), base=outputs)
        assert r["seq"] == seq and r["status"] == 0 and r["last"], r
        x = x + H * u  # GlueProbe: x' = u over the step, y = k u + x
        time_ += H
        assert r["values"][:2] == (k * u + x, x), (seq, r)
        residuals |= {c for c in r["codes"] if 5 <= c <= 11}
        inputs, outputs = inputs.after(seq, req_in), outputs.after(seq, r["values"])
    assert residuals, "no value went as a residual to its prediction"
    assert len(inputs.history) == 2
