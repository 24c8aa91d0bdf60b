"""How few bytes a lossless step can take when each value is predicted from its
own past by a polynomial (`make bench`): that floor beside the wire time goal (a
step's exchanges <= 8 ms at 115200 baud 8N1: 92 bytes), for each controller's
loop, computed in numpy from the values its proxy would carry, not from the C
encoder; and the values' bytes under protocol version 4's predictions, which go
below that floor by what it leaves out (values that depend on each other, a
sinusoid's recurrence), modelled here from PROTOCOL.md, "Version 4".

The values: the controller's inputs the loop connects and the outputs the run
reads (connected or recorded), each step, from the in-process run (5,000 steps, as the wire bench), in
Gauss-Seidel and in Jacobi order. Each value
is sent as the residual of its 64 bits (as an integer) against a prediction
from the values of the steps before; it costs the bytes of that residual as a
signed integer, 0 when the prediction is exact. Predictions: polynomial
extrapolation of order 0 to 5 (order 2 is protocol version 3's), and the
hindsight-best of them for each value and step, which no coder reaches, since
its choice is not sent (beside it, each value at the one order that suits it
best over the run, a choice a coder could send once).

The bound adds what every frame needs whatever else it leaves out: the
delimiter, the COBS byte, the CRC-32 that catches a frame the line damaged, a
byte of type and sequence number (two frames a step: request and reply), and
each value's length at the entropy of its lengths over the run. Figures in
the bench summary; results/bench/hil_wire_bound.json."""
import itertools
import json
import tomllib
from math import comb, isfinite

import numpy as np

import orchestration as co
from test_hil_support import ROOT

CONFIGS = ROOT / "orchestration" / "configs"
BAUD = 115200
GOAL_MS = 8.0  # 92.16 bytes at 115200 8N1, 10 bits a byte
ORDERS = range(6)
FRAMING = 2 * (1 + 1 + 4 + 1)  # request and reply: delimiter, COBS byte, CRC-32, type/sequence
STEPS = 5000  # as the wire bench (bench_hil_wire.py) runs each loop
ALGORITHMS = ("gauss-seidel", "jacobi")  # the values differ with the master's order
LOOPS = [("AdaptiveController", "thesis_scalar_12ms.toml", "controller"),
         ("PIDScheduler", "paper_5_1_gaham.toml", "pid")]


def wire_values(cfg, comp):
    """The component's variables a proxy carries: connected inputs, then outputs read."""
    inputs = [c.dst_var for c in cfg.connections if c.dst_comp == comp]
    outputs = [c.src_var for c in cfg.connections if c.src_comp == comp]
    for v in cfg.record.variables or []:
        name = v.split(".", 1)[1]
        if v.startswith(comp + ".") and name not in inputs + outputs:
            outputs.append(name)
    return inputs, list(dict.fromkeys(outputs))


def residual_bytes(bits, order):
    """Bytes of each step's residual (signed) against the order's extrapolation;
    the first steps, without enough history, are left out (NaN)."""
    out = np.full(len(bits), np.nan)
    for k in range(max(ORDERS) + 1, len(bits)):
        p = sum((-1) ** j * comb(order + 1, j + 1) * bits[k - 1 - j] for j in range(order + 1))
        r = bits[k] - p
        n = 1
        while not -(1 << (8 * n - 1)) <= r < (1 << (8 * n - 1)):
            n += 1
        out[k] = min(n, 8) if r else 0
    return out


M64 = (1 << 64) - 1


def signed_bytes(r):
    r &= M64
    r = r - (1 << 64) if r >> 63 else r
    if r == 0:
        return 0
    return next((k for k in range(1, 8) if -(1 << (8 * k - 1)) <= r < (1 << (8 * k - 1))), 8)


def candidates(h, u):
    """Version 4's candidates after h (floats, newest first; u: their bits), in its order."""
    sine = None
    if h[1] != 0.0:
        p = (h[0] + h[2]) / h[1] * h[0] - h[1]
        sine = int(np.float64(p).view(np.uint64)) if isfinite(p) else None
    return [(3 * u[0] - 3 * u[1] + u[2]) & M64, (2 * u[0] - u[1]) & M64, u[0], sine,
            (4 * u[0] - 6 * u[1] + 4 * u[2] - u[3]) & M64 if len(u) >= 4 else None]


def v4_value_bytes(columns, n_inputs, relations, lag):
    """Mean bytes a step of the values' residuals under version 4 (code 0 or 4: none),
    from the steps' values (lists, in the frames' order: n_inputs inputs, then the
    outputs; an equal value is looked for in the same frame). relations:
    {place: (a, b or None)} of input places; lag: how many rows before an output's the
    request it answers (Jacobi 1: the reply carries the outputs after the step)."""
    f = [[float(x) for x in c] for c in columns]
    u = [[int(b) for b in np.asarray(c, dtype=np.float64).view(np.uint64)] for c in columns]
    total, steps = 0, range(max(ORDERS) + 2, len(f[0]))
    for k in steps:
        for i in range(len(f)):
            if u[i][k] == u[i][k - 1]:
                continue
            if i in relations:
                a, b = relations[i]
                x = f[a][k - lag] - (f[b][k - lag] if b is not None else 0.0)
                p = int(np.float64(x).view(np.uint64))
            else:
                past = [f[i][k - 1 - j] for j in range(1, 5)]
                costs = [signed_bytes(u[i][k - 1] - c) if c is not None else 9
                         for c in candidates(past, [u[i][k - 1 - j] for j in range(1, 5)])]
                p = None
                if min(costs) > 0:
                    first = 0 if i < n_inputs else n_inputs
                    p = next((u[j][k] for j in range(first, i) if u[j][k - 1] == u[i][k - 1] and
                              u[j][k - 2] == u[i][k - 2]), None)
                if p is None:
                    p = candidates([f[i][k - 1 - j] for j in range(4)],
                                   [u[i][k - 1 - j] for j in range(4)])[costs.index(min(costs))]
            total += signed_bytes(u[i][k] - p)
    return total / len(steps)


def model_relations(controller, inputs, outputs):
    """The outputs' wire_relation of the controller's model.toml, as input places."""
    d = tomllib.loads((ROOT / "c_src" / "models" / controller / "model.toml").read_text())
    rel = {}
    for v in d["var"]:
        if "wire_relation" in v and v["name"] in outputs:
            ops = [n.strip() for n in v["wire_relation"].split("-")]
            if all(o in inputs for o in ops):
                rel[len(inputs) + outputs.index(v["name"])] = (
                    inputs.index(ops[0]), inputs.index(ops[1]) if len(ops) > 1 else None)
    return rel


def entropy_bytes(lengths):
    _, counts = np.unique(lengths, return_counts=True)
    p = counts / counts.sum()
    return float(-(p * np.log2(p)).sum() / 8)


def bound(controller, config, comp, algorithm):
    cfg = co.load_config(CONFIGS / config)
    inputs, outputs = wire_values(cfg, comp)
    names = [f"{comp}.{v}" for v in inputs + outputs]
    cfg.record.variables = list(dict.fromkeys((cfg.record.variables or []) + names))
    cfg.record.variable_locs = [cfg.record.loc] * len(cfg.record.variables)
    res = co.run(cfg, out=False, stop=STEPS * 0.012, overrides={"simulation.algorithm": algorithm})
    per_order = {o: 0.0 for o in ORDERS}
    oracle, lengths_entropy, fixed = 0.0, 0.0, 0.0
    for n in names:
        bits = [int(b) for b in np.asarray(res[n], dtype=np.float64).view(np.int64)]
        table = np.array([residual_bytes(bits, o) for o in ORDERS])[:, max(ORDERS) + 1:]
        for o in ORDERS:
            per_order[o] += float(table[o].mean())
        fixed += float(table.mean(axis=1).min())  # the value's best order, chosen once
        best = table.min(axis=0)
        oracle += float(best.mean())
        lengths_entropy += entropy_bytes(best)
    v4 = v4_value_bytes([res[n] for n in names], len(inputs),
                        model_relations(controller, inputs, outputs),
                        1 if algorithm == "jacobi" else 0)
    return {"inputs": inputs, "outputs": outputs, "steps": len(res[names[0]]),
            "values_bytes_version_4": v4,
            "values_bytes_by_order": per_order, "values_bytes_hindsight_best": oracle,
            "values_bytes_best_order_per_value": fixed,
            "length_entropy_bytes": lengths_entropy, "framing_bytes": FRAMING,
            "bound_bytes": oracle + lengths_entropy + FRAMING,
            "bound_best_order_once_bytes": fixed + lengths_entropy + FRAMING}


def test_lossless_lower_bound_of_a_step(goal):
    report = {}
    for (controller, config, comp), algorithm in itertools.product(LOOPS, ALGORITHMS):
        name = f"{controller} {algorithm}"
        r = report[name] = bound(controller, config, comp, algorithm)
        order2 = r["values_bytes_by_order"][2]
        print(f"HIL wire bound {name}: {json.dumps(r)}")
        goal(f"HIL wire bound {name}: lossless step, lower bound ({len(r['inputs'])} inputs, "
             f"{len(r['outputs'])} outputs; values alone, order 2: {order2:.1f} B)",
             r["bound_bytes"] * 10 / (BAUD / 1000), GOAL_MS, "ms",
             note=f"{r['bound_bytes']:.1f} B: hindsight-best values {r['values_bytes_hindsight_best']:.1f}"
                  f" + lengths {r['length_entropy_bytes']:.1f} + framing {FRAMING}")
        goal(f"HIL wire bound {name}: the same, each value at its best order chosen once",
             r["bound_best_order_once_bytes"] * 10 / (BAUD / 1000), GOAL_MS, "ms",
             note=f"{r['bound_best_order_once_bytes']:.1f} B: values "
                  f"{r['values_bytes_best_order_per_value']:.1f}")
        v4 = r["values_bytes_version_4"] + r["length_entropy_bytes"] + FRAMING
        goal(f"HIL wire bound {name}: version 4's predictions, values and the same framing",
             v4 * 10 / (BAUD / 1000), GOAL_MS, "ms",
             note=f"{v4:.1f} B: values {r['values_bytes_version_4']:.1f} (numpy, not the coder)")
    out = ROOT / "results" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    (out / "hil_wire_bound.json").write_text(json.dumps(report, indent=2))
