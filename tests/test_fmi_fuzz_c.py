"""Random FMI call sequences at scale: the C driver build/fuzz/fmi_fuzz loads
each FMU binary (FMI 2 and 3) with dlopen and checks every call against its
own model of the co-simulation state machine (c_src/fuzz/fmi_fuzz.c). This
file reads each modelDescription.xml with fmpy and hands the driver the
variables. The test suite runs a few thousand sequences per FMU; `make fuzz`
runs VSA_FUZZ_C_SEQUENCES (100,000) per FMU, also against the ASan+UBSan
builds, and prints the time each took."""
import os
import subprocess
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from fmpy import read_model_description

from support.fmu_harness import REPO, all_fmus, extract

SEQUENCES = int(os.environ.get("VSA_FUZZ_C_SEQUENCES", "1000"))
SEED = int(os.environ.get("VSA_FUZZ_SEED", "17"))
DRIVER = REPO / "build" / "fuzz" / "fmi_fuzz"
ASAN_DRIVER = REPO / "build" / "fuzz" / "fmi_fuzz-asan"
ASAN_DIR = REPO / "build" / "asan-fmus"
SANITIZER_ENV = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:exitcode=86",
                 "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1:exitcode=87"}
TYPES = {"Real": "R", "Float64": "R", "Integer": "I", "Int32": "I", "Enumeration": "E",
         "Boolean": "B", "String": "S"}
CAUSALITY = {"parameter": "p", "calculatedParameter": "c", "input": "i", "output": "o",
             "local": "l", "independent": "l", "structuralParameter": "p"}
VARIABILITY = {"constant": "C", "fixed": "F", "tunable": "T", "discrete": "D", "continuous": "X"}


def _field(x, numeric=True):
    if x is None:
        return "-"
    if not numeric:
        return str(x).replace(" ", "_") or '""'
    if isinstance(x, str):
        return {"true": "1", "false": "0"}.get(x, x)
    return repr(float(x))


def _var_lines(md):
    lines = []
    for v in md.modelVariables:
        if v.name == "time" or v.type not in TYPES:
            continue
        start = v.start
        if v.type == "Enumeration" and start is not None and not str(start).lstrip("-").isdigit():
            start = None
        if v.type == "Boolean" and start is not None:
            start = "1" if start in (True, "true", "1") else "0"
        lines.append(" ".join([
            str(v.valueReference), TYPES[v.type], CAUSALITY[v.causality],
            VARIABILITY[v.variability or "continuous"],
            _field(start, numeric=v.type != "String"), _field(v.min), _field(v.max),
            v.name]))
    return lines


def run_driver(path, driver, sequences, seed=SEED, env=None, first=0):
    """(returncode, stdout, stderr) of the driver on one FMU."""
    unzipped = extract(path)
    md = read_model_description(str(Path(unzipped) / "modelDescription.xml"))
    version = int(md.fmiVersion[0])
    token = md.guid if version == 2 else md.instantiationToken
    with tempfile.NamedTemporaryFile("w", suffix=".vars", delete=False) as f:
        f.write("\n".join(_var_lines(md)) + "\n")
        vars_file = f.name
    try:
        cmd = [str(driver), "--dir", unzipped, "--id", md.coSimulation.modelIdentifier,
               "--token", token, "--fmi", str(version), "--vars", vars_file,
               "--seed", str(seed), "--first", str(first), "--sequences", str(sequences)]
        r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=3600)
    finally:
        os.unlink(vars_file)
    return r.returncode, r.stdout, r.stderr


def _pairs():
    """(label, fmu, driver, env) of every FMU, plain and with ASan+UBSan."""
    out = [(f"{i}", p, DRIVER, None) for i, p in all_fmus(test_models=True)]
    asan_env = dict(os.environ, **SANITIZER_ENV)
    for p in sorted(ASAN_DIR.glob("*.fmu")) + sorted(ASAN_DIR.glob("fmi3/*.fmu")):
        out.append((f"{p.stem}-fmi{3 if p.parent.name == 'fmi3' else 2}-asan", p, ASAN_DRIVER,
                    asan_env))
    return out


CHUNK = 10000  # sequences per driver run: long runs are split to keep both cores busy


def _one(job):
    (label, path, driver, env), first, count = job
    t0 = time.monotonic()
    rc, out, err = run_driver(path, driver, count, env=env, first=first)
    problems = []
    if rc != 0 or "0 findings" not in out or f"{count} sequences" not in out:
        problems.append(f"{label}: fmi_fuzz exited {rc}:\n{out}\n{err[-6000:]}")
    for marker in ("AddressSanitizer", "runtime error:", "LeakSanitizer"):
        if marker in err:
            problems.append(f"{label}: sanitizer report:\n{err[-6000:]}")
    cpu = float(out.split("cpu ")[1].split(" s")[0]) if "cpu " in out else 0.0
    return label, (time.monotonic() - t0, cpu), problems


def test_c_driver_call_sequences_every_fmu():
    for driver in (DRIVER, ASAN_DRIVER):
        assert driver.is_file(), f"{driver} is missing: run `make test-fmus` (make test does)"
    assert (ASAN_DIR / "Signals.fmu").is_file(), "run `make asan-fmus` (make test does)"
    pairs = _pairs()
    t0 = time.monotonic()
    jobs = [(pair, first, min(CHUNK, SEQUENCES - first))
            for first in range(0, SEQUENCES, CHUNK) for pair in pairs]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        results = list(pool.map(_one, jobs))
    wall = time.monotonic() - t0
    per = {}
    for label, (secs, cpu), _ in results:
        w, c = per.get(label, (0.0, 0.0))
        per[label] = (w + secs, c + cpu)
    total_cpu = sum(c for _, c in per.values())
    print(f"\nFMI call sequences, C driver, seed {SEED}: {SEQUENCES} sequences per FMU")
    for label, (secs, cpu) in per.items():
        print(f"  {label:32s} {secs:8.1f} s wall {cpu:8.1f} s cpu")
    print(f"  {len(pairs)} FMU builds, {len(pairs) * SEQUENCES} sequences in {wall:.1f} s wall "
          f"on {os.cpu_count()} cores ({total_cpu:.1f} s cpu: {total_cpu / 2:.0f} s on 2 idle cores)")
    problems = [p for _, _, ps in results for p in ps]
    assert not problems, "\n\n".join(problems)
