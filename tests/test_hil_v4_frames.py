"""Protocol version 4 (c_src/hil/PROTOCOL.md, "Version 4") written and read by
an independent Python implementation of that page, against the Linux
hil-target: the WELCOME names version 4; each value predicted by the candidate
that would have predicted its base value best (polynomials of order 0 to 3 in
the integers of the 64 bits, the sinusoid's recurrence in float64), by an
output equal to it at the base, or by the relation its model.toml declares
(GlueProbe's y as u, which holds only while k = 1 and x = 0); code 4 is the
prediction itself. Every value the target computes from the inputs it decoded
arrives as the model's own bits."""
import math
import socket
import struct
import zlib

import pytest

from test_hil_support import H, frame, glueprobe, glueprobe_hash, talk, targets, udp_to  # noqa: F401
from test_hil_v3_frames import (F_BASE, F_H, F_TIME, FLAG_HAS_OUTPUTS, FLAG_N_BASE, FLAG_V2, LAST,
                                M64, bits, double, reply_header)

PREDICT_MAX, HISTORY = 64, 4


def signed(r):
    r &= M64
    return r - (1 << 64) if r >> 63 else r


def residual_bytes(r):
    r = signed(r)
    if r == 0:
        return 0
    return next((k for k in range(1, 8) if -(1 << (8 * k - 1)) <= r < (1 << (8 * k - 1))), 8)


def candidates(h):
    """Each candidate's prediction of the value after h (newest first), None
    where it needs more history or gives no finite number; in the page's order."""
    b = [bits(x) for x in h]
    sine = None
    if h[1] != 0.0:
        p = (h[0] + h[2]) / h[1] * h[0] - h[1]
        sine = bits(p) if math.isfinite(p) else None
    return [(3 * b[0] - 3 * b[1] + b[2]) & M64, (2 * b[0] - b[1]) & M64, b[0], sine,
            (4 * b[0] - 6 * b[1] + 4 * b[2] - b[3]) & M64 if len(h) >= 4 else None]


class Base:
    """An exchange both ends hold: its values and up to four earlier ones (the
    base its request named, and so on), newest first."""

    def __init__(self, seq, values, history=()):
        self.seq, self.values, self.history = seq, tuple(values), tuple(history)[:HISTORY]

    def after(self, seq, values):
        return Base(seq, values, (self.values,) + self.history)

    def predict(self, i, now, relation=None):
        """The prediction at place i; now: this frame's values before i; relation:
        the value the model's relation gives from the request's inputs."""
        if relation is not None:
            return bits(relation)
        h0 = bits(self.values[i])
        past = [v[i] for v in self.history]
        if i < PREDICT_MAX and len(past) >= 3:
            costs = [residual_bytes(h0 - p) if p is not None else 9 for p in candidates(past)]
            best = costs.index(min(costs))
            if min(costs) > 0:
                for j in range(i):
                    if bits(self.values[j]) == h0 and bits(self.history[0][j]) == bits(past[0]):
                        return bits(now[j])
            return candidates([self.values[i]] + past)[best]
        if len(past) >= 2:
            return (3 * h0 - 3 * bits(past[0]) + bits(past[1])) & M64
        if len(past) == 1:
            return (2 * h0 - bits(past[0])) & M64
        return h0


def encode_value(x, base, i, now):
    """(code, bytes): the base's value (0), the prediction (4), the residual to it
    in 1 to 7 bytes (5 to 11), or the float64 (15)."""
    u = bits(x)
    if base is not None:
        if u == bits(base.values[i]):
            return 0, b""
        p = base.predict(i, now)
        if u == p:
            return 4, b""
        r = signed(u - p)
        for k in range(1, 8):
            if -(1 << (8 * k - 1)) <= r < (1 << (8 * k - 1)):
                return 4 + k, (r & ((1 << (8 * k)) - 1)).to_bytes(k, "little")
    return 15, struct.pack("<d", x)


def v4_request(ftype, seq, session, values, time_, h=None, base=None):
    """A version 4 request (first byte 0xE0 + type); LAST and N_BASE as in version
    3, and with LAST on a base only the sequence number's low 8 bits, the whole
    number covered by the CRC (computed over it, then the frame's bytes)."""
    last = base is not None and (base.seq & 0xFF) == ((seq - 1) & 0xFF)
    flags = FLAG_N_BASE if base is not None and len(base.values) == len(values) else 0
    fields = F_TIME | (F_H if h is not None else 0) | (F_BASE if base is not None else 0)
    body = bytes([0xE0 | (LAST if last else 0) | ftype, flags, fields])
    body += struct.pack("<BH" if last else "<IH", seq & 0xFF if last else seq, session & 0xFFFF)
    if base is not None and not last:
        body += bytes([base.seq & 0xFF])
    body += struct.pack("<d", time_) + (struct.pack("<d", h) if h is not None else b"")
    if not flags & FLAG_N_BASE:
        body += bytes([len(values)])
    coded = [encode_value(x, base, i, values) for i, x in enumerate(values)]
    nibbles = [c for c, _ in coded] + [0]
    body += bytes(nibbles[i] | nibbles[i + 1] << 4 for i in range(0, len(values), 2))
    body += b"".join(raw for _, raw in coded)
    crc = zlib.crc32(body, zlib.crc32(struct.pack("<I", seq))) if last else zlib.crc32(body)
    return body + struct.pack("<I", crc)


def v4_reply(data, base=None, relations=None, request=None):
    """A version 4 reply to request (its sequence number) made on base (None:
    whole values); relations: {place: the value its relation gives from the
    request's inputs}. With LAST only the low 8 bits of the sequence number come:
    they must be the request's."""
    out, p, n = reply_header(data, 0xE0, base, request)
    codes = [(data[p + i // 2] >> (4 * (i % 2))) & 15 for i in range(n)]
    p += (n + 1) // 2
    values = []
    for i, c in enumerate(codes):
        assert c in (0, 1, 2, 3, 4, 15) or 5 <= c <= 11, c
        size = {0: 0, 1: 1, 2: 2, 3: 4, 4: 0, 15: 8}.get(c, c - 4)
        raw, p = data[p:p + size], p + size
        pred = lambda: base.predict(i, values, (relations or {}).get(i))  # noqa: E731
        if c == 0:
            values.append(base.values[i])
        elif c in (1, 2, 3):
            values.append(float(int.from_bytes(raw, "little", signed=True)))
        elif c == 4:
            values.append(double(pred()))
        elif c == 15:
            values.append(struct.unpack("<d", raw)[0])
        else:  # the residual, sign-extended, added to the prediction
            values.append(double(pred() + int.from_bytes(raw, "little", signed=True)))
    assert p == len(data) - 4, "lengths"
    out["codes"], out["values"] = tuple(codes), tuple(values)
    return out


def session(s, k, x0=0.0):
    """HELLO for versions 1 to 4 (the WELCOME names 4), CONFIG (k, n, mode,
    discard_after, x0; safe outputs) and INIT with u = 0.5: the session id and
    the INIT's bases."""
    w = talk(s, frame(1, 7, arg=glueprobe_hash(), text=b"GlueProbe", values=(1.0, 4.0),
                      flags=FLAG_V2))
    assert w["status"] == 0 and w["flags"] & FLAG_V2 and w["values"] == (4.0,), w
    sid = w["session"]
    s.send(frame(3, 8, sid, values=(k, 1, 1, 1e9, x0, 0, 0, 0, 0), text=b"probe\0"))
    assert v4_reply(s.recv(65536))["status"] == 0
    s.send(v4_request(4, 9, sid, (0.5, 0.0), 0.0))  # INIT, whole values
    r = v4_reply(s.recv(65536))
    assert r["status"] == 0 and r["flags"] & FLAG_HAS_OUTPUTS and r["values"][:2] == (k * 0.5 + x0, x0), r
    return sid, Base(9, (0.5, 0.0)), Base(9, r["values"])


def run_steps(s, sid, k, us, inputs, outputs, x):
    """STEPs on the last exchange with inputs u in turn; each reply's y = k u + x
    and x (x' = u over the step) checked. Returns the codes of each reply and the
    last bases."""
    codes, time_ = [], 0.0
    for n, u in enumerate(us):
        seq = 10 + n
        req_in = (u, 0.0)
        s.send(v4_request(6, seq, sid, req_in, time_, H, base=inputs))
        r = v4_reply(s.recv(65536), base=outputs, relations={0: u}, request=seq)  # y's relation: u
        assert r["seq"] == seq and r["status"] == 0 and r["last"], r
        x = x + H * u
        time_ += H
        assert r["values"][:2] == (k * u + x, x), (seq, r)
        codes.append(r["codes"])
        inputs, outputs = inputs.after(seq, req_in), outputs.after(seq, r["values"])
    assert len(inputs.history) == min(HISTORY, len(us))
    return codes, inputs, outputs


def test_version_4_frames_against_the_target(targets):  # noqa: F811
    t = targets(glueprobe()["target"])
    s = udp_to(t, timeout=1.0)
    # k = 1, x0 = 0: u goes +a, -a in pairs, so after each pair x is 0 again, bit for
    # bit, and y = u: the relation holds there (code 4, no bytes), elsewhere it misses
    sid, inputs, outputs = session(s, 1.0)
    us = [a * sign for a in (0.31, 0.27, 0.44, 0.38, 0.29) for sign in (1, -1)]
    # then u on a sampled sinusoid: the recurrence predicts it to its last bits
    us += [0.4 * math.sin(0.3 * n) for n in range(12)]
    codes, inputs, outputs = run_steps(s, sid, 1.0, us, inputs, outputs, 0.0)
    y_codes = [c[0] for c in codes]
    assert all(y_codes[n] == 4 for n in range(1, 10, 2)), y_codes  # y = u: the relation
    assert all(y_codes[n] != 4 for n in range(0, 10, 2)), y_codes  # y = u + H u: a residual
    assert any(5 <= c <= 11 for c in y_codes[10:]), y_codes


def test_an_output_equal_to_another_is_predicted_by_it(targets):  # noqa: F811
    """k = 0: y = x bit for bit, so x, which moves, is predicted by y in the same reply."""
    t = targets(glueprobe()["target"])
    s = udp_to(t, timeout=1.0)
    sid, inputs, outputs = session(s, 0.0, x0=0.25)
    us = [0.5 + 0.01 * n + 1e-4 * n * n for n in range(10)]
    codes, _, _ = run_steps(s, sid, 0.0, us, inputs, outputs, 0.25)
    # from the third exchange of history on, x goes as y's value in most replies (in the
    # others a polynomial had predicted its base value exactly, and is used instead)
    x_codes = [c[1] for c in codes[3:]]
    assert x_codes.count(4) >= len(x_codes) // 2, codes
    assert all(5 <= c[0] <= 11 for c in codes[3:]), codes  # y itself: a residual


def test_a_short_sequence_number_is_checked_whole_by_the_crc(targets):  # noqa: F811
    """A request that carries the low 8 bits of the number after its base's but
    was made with another whole number (256 on: an old frame of the same low bits)
    fails its CRC: the target drops it, answers nothing, and takes the proper one."""
    t = targets(glueprobe()["target"])
    s = udp_to(t, timeout=1.0)
    sid, inputs, outputs = session(s, 1.0)
    _, inputs, outputs = run_steps(s, sid, 1.0, [0.3, 0.31, 0.32], inputs, outputs, 0.0)
    old = v4_request(6, inputs.seq + 1 + 256, sid, (0.5, 0.0), 3 * H, H, base=inputs)
    proper = v4_request(6, inputs.seq + 1, sid, (0.5, 0.0), 3 * H, H, base=inputs)
    assert old[3] == proper[3] and old[:-4] == proper[:-4]  # the same bytes but the CRC
    s.send(old)
    s.settimeout(0.3)
    with pytest.raises(socket.timeout):
        s.recv(65536)
    s.settimeout(1.0)
    s.send(proper)
    r = v4_reply(s.recv(65536), base=outputs, relations={0: 0.5}, request=inputs.seq + 1)
    assert r["seq"] == inputs.seq + 1 and r["status"] == 0, r
