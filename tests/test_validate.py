"""Every FMU, FMI 2 and 3, passes `fmpy validate` and `fmutool -check` with no finding."""
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

from support.compat.record import record
from support.fmu_harness import all_fmus

FMUS = all_fmus(test_models=True)
FMUTOOL = Path(sys.executable).parent / "fmutool"


def test_every_model_was_built():
    names = {p.stem for _, p in FMUS}
    models = {p.parent.name for p in (Path(__file__).parent.parent / "c_src/models").glob("*/model.toml")}
    assert models <= names, f"not built: {sorted(models - names)}"


@pytest.mark.parametrize("path", [p for _, p in FMUS], ids=[i for i, _ in FMUS])
def test_fmpy_validate(path):
    assert validate_fmu(str(path)) == []
    if "test-fmus" not in str(path):
        record("fmpy validate (XSD and rules)", path.stem, 3 if path.parent.name == "fmi3" else 2, True,
               "no finding")


@pytest.mark.parametrize("path", [p for _, p in FMUS], ids=[i for i, _ in FMUS])
def test_fmutool_check(path):
    r = subprocess.run([str(FMUTOOL), "-input", str(path), "-check"], capture_output=True, text=True)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    findings = [line for line in out.splitlines() if line.startswith(("ERROR", "WARNING"))]
    assert findings == [], out
    assert "No semantic error" in out, out
    if "test-fmus" not in str(path):
        record("fmutool -check", path.stem, 3 if path.parent.name == "fmi3" else 2, True, "no finding")


@pytest.mark.parametrize("path", [p for _, p in FMUS], ids=[i for i, _ in FMUS])
def test_binary_exports_only_fmi_functions(path):
    import zipfile
    with zipfile.ZipFile(path) as z:
        so = next(n for n in z.namelist() if n.startswith("binaries/") and n.endswith(".so"))
        prefix = "fmi2" if "linux64/" in so else "fmi3"
        target = Path(__file__).parent.parent / "build" / "exports" / path.parent.name / Path(so).name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(z.read(so))
    r = subprocess.run(["nm", "-D", "--defined-only", str(target)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    symbols = [line.split()[-1] for line in r.stdout.splitlines() if line.strip()]
    assert symbols and all(s.startswith(prefix) for s in symbols), symbols
