"""Helpers for the master/config/CLI tests: the test FMUs (tests/fixture_fmus/*,
built by `make test-fmus` into build/test-fmus/, or here on first use) and
config files written into a test's tmp_path."""

import subprocess
import sys
import textwrap
from pathlib import Path

from support.build_lock import build_lock

ROOT = Path(__file__).resolve().parents[2]
TEST_FMUS = ROOT / "build" / "test-fmus"
FMUS = ROOT / "fmus"
PYTHON = sys.executable


_built = set()


def built_fmu(name, fmi=2):
    """Path of a test FMU (Gain, Filter), built once per session if out of date."""
    path = TEST_FMUS / ("" if fmi == 2 else "fmi3") / f"{name}.fmu"
    if name in _built:
        return path
    _built.add(name)
    with build_lock():
        subprocess.run([PYTHON, str(ROOT / "c_src" / "tools" / "build_fmu.py"),
                        str(ROOT / "tests" / "fixture_fmus" / name), "--out", str(TEST_FMUS), "--werror",
                        "--build-dir", str(ROOT / "build" / "test-fmu")], check=True, capture_output=True, cwd=ROOT)
    return path


def project_fmu(name, fmi=2):
    """A project FMU built by `make fmus` (e.g. Signals)."""
    path = FMUS / ("" if fmi == 2 else "fmi3") / f"{name}.fmu"
    if not path.is_file():
        with build_lock():
            subprocess.run([PYTHON, str(ROOT / "c_src" / "tools" / "build_fmu.py"),
                            str(ROOT / "c_src" / "models" / name), "--out", str(FMUS)],
                           check=True, capture_output=True, cwd=ROOT)
    return path


def fmu_paths(fmi_gain=2, fmi_filter=2, fmi_signals=2):
    return {"GAIN": built_fmu("Gain", fmi_gain), "FILTER": built_fmu("Filter", fmi_filter),
            "SIGNALS": project_fmu("Signals", fmi_signals)}


def write_config(folder, text, name="system.toml", **paths):
    """Write a config; {GAIN}, {FILTER}, {SIGNALS} (or other given names) are
    replaced by FMU paths. Returns the file's path."""
    text = textwrap.dedent(text).lstrip("\n")
    for key, value in paths.items():
        text = text.replace("{" + key + "}", str(value))
    path = Path(folder) / name
    path.write_text(text, encoding="utf-8")
    return path


def cosim(*args, cwd=None, timeout=120):
    """Run the real CLI in a subprocess."""
    return subprocess.run([PYTHON, "-m", "orchestration.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or ROOT, timeout=timeout)


def typed_fmu(name):
    """A hand-written test FMU of tests/fixture_fmus/typed/ (TypesProbe3,
    TermProbe2), built here on first use like `make test-fmus` does."""
    path = TEST_FMUS / "typed" / f"{name}.fmu"  # apart: the glue's tests take every FMU of TEST_FMUS
    src = ROOT / "tests" / "fixture_fmus" / "typed" / name
    newest = max(p.stat().st_mtime for p in src.iterdir())
    with build_lock():
        if not path.is_file() or path.stat().st_mtime < newest:
            subprocess.run([PYTHON, str(ROOT / "tests" / "fixture_fmus" / "typed" / "build_typed_fmu.py"),
                            str(src), str(path)], check=True, capture_output=True, cwd=ROOT)
    return path


def filter_gain_config(folder, fail_at=None, fmi=2, record=None):
    """The Filter -> Gain chain of the test FMUs (T = 0.2, x0 = 1.5, k = 2, 1 s in
    0.1 s steps); fail_at: the Filter returns Discard in the step past that time;
    record: the [record] variables."""
    extra = f", fail_at = {fail_at}" if fail_at is not None else ""
    rec = f"[record]\nvariables = {list(record)!r}\n".replace("'", '"') if record else ""
    return write_config(folder, f"""
        connections = ["f.y -> g.u"]
        [simulation]
        step = 0.1
        stop = 1.0
        [components.f]
        fmu = "{{FILTER}}"
        parameters = {{ T = 0.2, x0 = 1.5{extra} }}
        [components.g]
        fmu = "{{GAIN}}"
        parameters = {{ k = 2.0 }}
        """ + rec, FILTER=built_fmu("Filter", fmi), GAIN=built_fmu("Gain", fmi))


def text_links_config(folder, fmus, algorithm):
    """String and Binary connections between the typed test FMUs (fmus: TYPES,
    TERM): FMI 3 String -> FMI 2 String -> FMI 3 String, FMI 2 String -> FMI 3
    String and FMI 3 Binary -> Binary, 0.4 s in 0.1 s steps."""
    return write_config(folder, f"""
        connections = [
          "a.label -> t.text_in",
          "t.text_out -> b.text_in",
          "a.blob -> b.blob_in",
          "t.label -> a.text_in",
        ]
        [simulation]
        stop = 0.4
        step = 0.1
        algorithm = "{algorithm}"
        [components.a]
        fmu = "{{TYPES}}"
        [components.b]
        fmu = "{{TYPES}}"
        [components.t]
        fmu = "{{TERM}}"
        [record]
        variables = ["a.counter", "t.text_out", "b.text_out", "b.blob_out", "a.text_out"]
        """, **fmus)
