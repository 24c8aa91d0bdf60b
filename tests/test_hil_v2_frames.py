"""Protocol version 2 (c_src/hil/PROTOCOL.md) read and written by an
independent Python implementation of that page, against the Linux
hil-target: the negotiation at HELLO, a version range the target does not
speak refused naming both, and the compact frames of INIT, OUTPUTS with a
step ahead, KEEP and STEP, every value decoded to the bits the model gives."""
import math

import pytest
import struct
import tomllib
import zlib

from test_hil_support import (ROOT, H, build_hil, frame, glueprobe, glueprobe_hash, parse, talk,  # noqa: F401
                              targets, udp_to)

PLANT = ROOT / "c_src" / "models" / "AVSAPlant"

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


def v2_parse(data, base_values=None, quanta=None):
    """A version 2 reply: its fields and values (base_values: the outputs it refers to;
    quanta: {place: quantum} of the quantized outputs)."""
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
    out["codes"] = tuple(codes)
    p += (n + 1) // 2
    values = []
    for i, c in enumerate(codes):
        ref = struct.unpack("<Q", struct.pack("<d", base_values[i]))[0] if base_values else None
        size = {0: 0, 1: 1, 2: 2, 3: 4, 4: 4, 12: 2, 13: 3, 14: 1, 15: 8}.get(c, c - 4)
        raw = data[p:p + size]
        p += size
        if c in (12, 13):  # a whole number of quanta
            x = int.from_bytes(raw, "little", signed=True) * quanta[i]
        elif c == 14:  # the base value's number of quanta, and a step of int8
            x = (math.floor(base_values[i] / quanta[i] + 0.5) + int.from_bytes(raw, "little", signed=True)) * quanta[i]
        elif c == 0:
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
    s = udp_to(t)
    w = talk(s, frame(1, 7, arg=glueprobe_hash(), text=b"GlueProbe", values=(5.0, 5.0)))
    assert w["type"] == 2 and w["status"] == 3 and w["session"] == 0
    assert b"the proxy speaks 5 to 5, this target 1 to 4" in w["text"], w["text"]


def test_version_2_frames_against_the_target(targets):
    t = targets(glueprobe()["target"])
    s = udp_to(t, timeout=1.0)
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


def link_variables(folder):
    """The parameters, inputs and outputs that cross the link, in value-reference order."""
    d = tomllib.loads((folder / "model.toml").read_text())
    vs = sorted((v for v in d["var"] if v.get("variability") != "constant"), key=lambda v: v["vr"])
    return d, {c: [v for v in vs if v["causality"] == c] for c in ("parameter", "input", "output")}


@pytest.mark.parametrize("chosen", [None, ("theta", "stiffness", "theta_measured", "motor_encoder2")],
                         ids=["all-outputs", "read-outputs"])
def test_quantized_outputs_go_as_counts_and_arrive_bit_for_bit(targets, open_fmu, chosen):  # noqa: F811
    """AVSAPlant (physical) on hil-target-AVSAPlant: its encoder readings go as numbers of
    counts of 2 pi / ppr (whole: codes 12 or 13; beside a base: code 14), decoded here with
    the quantum computed here; every output equals the in-process FMU's, bit for bit. With
    a choice of outputs in the CONFIG (one flag per output after the safe values), the
    replies carry those alone, in interface order, and the quanta's places follow."""
    paths = build_hil(PLANT)
    t = targets(paths["target"])
    d, link = link_variables(PLANT)
    enums = d["enum"]
    by_name = {v["name"]: v for v in d["var"]}
    params, text = [], b""
    for v in link["parameter"]:
        start = "physical" if v["name"] == "model" else v["start"]
        if v["type"] == "String":
            text += start.encode() + b"\0"
            continue
        params.append(enums[v["enum"]]["items"].index(start) + 1 if v["type"] == "Enumeration"
                      else float(start))
    outputs = link["output"]
    flags = [] if chosen is None else [1.0 if v["name"] in chosen else 0.0 for v in outputs]
    sent = [v for v in outputs if chosen is None or v["name"] in chosen]
    names = [v["name"] for v in sent]
    quanta = {}
    for i, v in enumerate(sent):
        if "quantum" in v:  # 2*pi / the ppr parameter's value, as PROTOCOL.md says
            num, per = v["quantum"].split("/")
            assert num == "2*pi"
            quanta[i] = 2 * math.pi / by_name[per]["start"]
    assert sorted(names[i] for i in quanta) == sorted(
        {"motor_encoder1", "motor_encoder2", "theta_measured"} & set(names))

    ref = open_fmu(ROOT / "fmus" / "AVSAPlant.fmu")
    ref.initialize(model="physical", V1=6.0, V2=2.0)
    s = udp_to(t, timeout=2.0)
    w = talk(s, frame(1, 7, arg=glueprobe_hash(PLANT), text=b"AVSAPlant", values=(1.0, 2.0),
                      flags=FLAG_V2))
    assert w["status"] == 0 and w["flags"] & FLAG_V2, w  # the hash covers the quanta as written
    sid = w["session"]
    s.send(frame(3, 8, sid, values=params + [0.0] * len(outputs) + flags, text=text))  # CONFIG
    assert v2_parse(s.recv(65536))["status"] == 0
    inputs = (6.0, 2.0, 0.0, 0.0, 0.0)  # V1, V2, F_dist, drive1, drive2
    s.send(v2_frame(4, 9, sid, values=inputs, time_=0.0))
    r = v2_parse(s.recv(65536), quanta=quanta)
    assert r["status"] == 0 and len(r["values"]) == len(names), r
    for i in quanta:  # whole values: a count, or -0.0 (no count) as a float32
        assert r["codes"][i] in (1, 12, 13) or (r["codes"][i] == 4 and r["values"][i] == 0.0)
    seen = set()
    for k in range(40):
        expected = tuple(float(ref.value(n)) for n in names)
        got = r["values"]
        bad = [(n, a, b) for n, a, b in zip(names, got, expected)
               if struct.pack("<d", a) != struct.pack("<d", b)]
        assert not bad, (k, bad)
        seen.update(r["codes"][i] for i in quanta)
        assert ref.do_step(k * 0.012, 0.012) == 0
        whole = k == 30  # a request without a base: the reply's values whole
        s.send(v2_frame(6, 10 + k, sid, values=inputs, time_=k * 0.012, h=0.012,
                        base=None if whole else 9 + k))
        r = v2_parse(s.recv(65536), None if whole else got, quanta)
        assert r["status"] == 0 and r.get("base") == (None if whole else (9 + k) & 0xFF), r
        if whole:
            codes = [r["codes"][i] for i in quanta]  # 1: a reading of 0.0, an int8
            assert set(codes) <= {1, 12, 13} and 12 in codes, list(zip(names, r["codes"]))
    assert 14 in seen, seen  # the encoders moved by a few counts a step: one byte each
