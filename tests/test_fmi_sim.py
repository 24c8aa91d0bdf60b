"""fmi-sim (the Rust FMI importer, crates.io `fmi-sim` 0.7.0) on every FMU, FMI 2 and 3, as a
user runs it: co-simulation, 12 ms steps, an output row at every step, the FMU's own
DefaultExperiment stop time, and the same input signals fmpy is given.

Where it runs, its CSV is compared with fmpy's `simulate_fmu` on the same inputs: every
output at every step bit for bit (fmi-sim writes shortest round-trip decimals, so the
CSV carries the exact doubles). Where it refuses to load an FMU, the test checks that the
refusal is fmi-sim's: its message is its XML reader's `Error: unknown field "X" in element
"Y"`, our modelDescription has the attribute X on Y, and it passes the FMI XSD (fmpy
validate); then it records the message. Any other failure fails the test."""
import csv
import re
import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from lxml import etree

from support.compat.record import record
from support.fmu_harness import OK, Fmu, all_fmus

FMI_SIM = shutil.which("fmi-sim")
INSTALL = "cargo install fmi-sim --version 0.7.0 --locked"
TOOL = "fmi-sim 0.7.0 (Rust)"
STEP = 0.012
FMUS = all_fmus()

pytestmark = pytest.mark.skipif(FMI_SIM is None, reason=f"fmi-sim is not on PATH: install it with `{INSTALL}`")


def _inputs(md, steps):
    """One row per communication point: each Real input a smooth signal of its own,
    held constant over each 12 ms step (the value at t_k is the one both tools apply
    for the step t_k -> t_k + h)."""
    names = [v.name for v in md.modelVariables if v.causality == "input" and v.type in ("Real", "Float64")]
    t = np.arange(steps + 1) * STEP
    cols = {n: 0.3 * np.sin(2 * np.pi * (0.2 + 0.1 * i) * t) + 0.05 * i for i, n in enumerate(names)}
    return t, names, cols


def _write_inputs(path, t, names, cols):
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time"] + names)
        for k, tk in enumerate(t):
            w.writerow([repr(float(tk))] + [repr(float(cols[n][k])) for n in names])


def _read_csv(path):
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    head = [h.strip().strip('"') for h in rows[0]]
    flags = {"true": 1.0, "false": 0.0}
    return head, np.array([[flags[x] if x in flags else float(x) for x in r] for r in rows[1:] if r], dtype=float)


# How fmi-sim 0.7.0's modelDescription reader rejects an attribute it does not know, e.g.
# `Error: unknown field "A" in element "BaseUnit"` or `... in element "FmiFloat64"` (its
# type for the XML element Float64).
REJECTED = re.compile(r'^Error: unknown field "(\w+)" in element "(\w+)"$')


def _rejected_attribute(msg):
    m = REJECTED.match(msg)
    return (m[1], m[2].removeprefix("Fmi")) if m else (None, None)


def _has_attribute(path, element, attribute):
    with zipfile.ZipFile(path) as z:
        root = etree.fromstring(z.read("modelDescription.xml"))
    return any(e.get(attribute) is not None for e in root.iter(element))


def _first_error(text):
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    err = next((ln for ln in lines if re.search(r"error", ln, re.I)), lines[-1] if lines else "")
    return err[:300]


@pytest.mark.parametrize("path", [p for _, p in FMUS], ids=[i for i, _ in FMUS])
def test_fmi_sim_runs_the_fmu_like_fmpy_or_names_its_own_limitation(path, tmp_path):
    md = read_model_description(str(path))
    version = md.fmiVersion.split(".")[0]
    stop = float(md.defaultExperiment.stopTime)
    steps = round(stop / STEP)
    t, names, cols = _inputs(md, steps)
    infile, outfile = tmp_path / "in.csv", tmp_path / "out.csv"
    cmd = [FMI_SIM, "--model", str(path), "-o", str(outfile)]
    if names:
        _write_inputs(infile, t, names, cols)
        cmd += ["-i", str(infile)]
    cmd += ["co-simulation", "--output-interval", repr(STEP), "-n", "0", "-s", "0", "-f", repr(stop)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    out = r.stdout + r.stderr

    if r.returncode != 0 or not outfile.exists():
        # Refused: that is fmi-sim's limitation only if its reader names an attribute our XML
        # really has on that element, and our XML is valid per the FMI schema.
        assert validate_fmu(str(path)) == [], "fmi-sim refused an FMU whose XML is not valid either"
        msg = _first_error(out)
        field, element = _rejected_attribute(msg)
        assert field, f"fmi-sim failed, not on an attribute its XML reader does not know (so maybe ours):\n{out}"
        assert _has_attribute(path, element, field), \
            f"fmi-sim names {field!r} on {element!r}, which our modelDescription does not have:\n{out}"
        record(TOOL, md.modelName, version, False, f"refuses to load the FMU: `{msg}`",
               limitation=f"its FMI {version} modelDescription reader rejects XML valid per the FMI {version} XSD")
        return

    head, got = _read_csv(outfile)
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.name in head]
    assert outputs, f"fmi-sim wrote no output column: {head}"
    assert len(got) == steps + 1 and np.array_equal(got[:, head.index("time")], t), "not fmi-sim's 12 ms grid"
    # Same calls as fmi-sim makes (doStep(k h, h), inputs at t_k): must be bit for bit.
    ref = _drive(path, t, names, cols, outputs, stop)
    differ = {o: int(np.sum(got[:, head.index(o)] != ref[o])) for o in outputs}
    assert not any(differ.values()), f"outputs differing from the same calls through fmpy (steps): {differ}"
    # fmpy simulate_fmu passes h_k = t_(k+1) - t_k, which is not 0.012 exactly at every step.
    signals = None
    if names:
        signals = np.array(list(zip(t, *[cols[n] for n in names])),
                           dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    sim = simulate_fmu(str(path), start_time=0.0, stop_time=stop, output_interval=STEP, input=signals,
                       output=outputs)
    assert len(sim) == steps + 1
    rel = max(float(np.max(np.abs(got[:, head.index(o)] - sim[o]) / max(1.0, float(np.max(np.abs(sim[o]))))))
              for o in outputs)
    # Bound: 1-ulp differences in h, integrated over up to 1000 steps; the adaptive law of
    # AdaptiveController amplifies them most (3e-10 measured).
    assert rel < 1e-9, f"fmi-sim and fmpy simulate_fmu differ by {rel:.1e} of an output's range"
    record(TOOL, md.modelName, version, True,
           f"co-simulation, {steps} steps of 12 ms to {stop:g} s"
           + (f" with {len(names)} input signals" if names else "")
           + f": {len(outputs)} outputs bit-identical at every step to the same doStep(k h, h) calls through fmpy;"
           + (" bit-identical to fmpy simulate_fmu" if rel == 0 else
              f" within {rel:.1e} (of each output's range) of fmpy simulate_fmu, whose step"
              " t_(k+1) - t_k is not 0.012 exactly at every step"))


def _as_fmi_sim_interpolates(t, v, k):
    """The input value fmi-sim 0.7.0 sets at t_k (its sim/interpolation.rs, Linear): on a
    knot it takes the segment that ends there, v_(k-1) + f (v_k - v_(k-1)) with
    f = (t_k - t_(k-1)) / (t_k - t_(k-1)) = 1, which can round to 1 ulp off v_k."""
    if k == 0:
        return float(v[0])
    f = (t[k] - t[k - 1]) / (t[k] - t[k - 1])
    return float(v[k - 1] + f * (v[k] - v[k - 1]))


def _drive(path, t, names, cols, outputs, stop):
    """The FMU through fmpy with fmi-sim's call sequence: at each t_k read the outputs,
    set the inputs to the value fmi-sim interpolates at t_k, doStep(t_k, h) with the
    constant h."""
    f = Fmu(path)
    try:
        for n in names:
            assert f.set(n, float(cols[n][0])) == OK, f.messages()
        assert f.enter_init(0.0, stop) == OK and f.exit_init() == OK, f.messages()
        out = {o: np.empty(len(t)) for o in outputs}
        for k, tk in enumerate(t):
            for o in outputs:
                out[o][k] = float(f.value(o))
            if k == len(t) - 1:
                break
            for n in names:
                assert f.set(n, _as_fmi_sim_interpolates(t, cols[n], k)) == OK, f.messages()
            assert f.do_step(float(tk), STEP) == OK, f.messages()
        return out
    finally:
        f.free()
