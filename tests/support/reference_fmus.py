"""The Modelica Reference FMUs the project builds from its pinned copy of their
sources (c_src/thirdparty/reference.mk): build/reference-fmus/<kind>/fmi<V>/<Model>.fmu
with kind both | me (model exchange only) | cs (co-simulation only)."""

import subprocess
from pathlib import Path

import pytest

from .cosim_helpers import ROOT

OUT = ROOT / "build" / "reference-fmus"
_built = []


def reference_fmu(version, name, kind="me"):
    """The path of a built Reference FMU (built by make once per session)."""
    if not _built:
        r = subprocess.run(["make", "--no-print-directory", "-s", "reference-fmus"], cwd=ROOT,
                           capture_output=True, text=True)
        _built.append(r.returncode == 0)
        if r.returncode:
            pytest.fail(f"make reference-fmus failed: {r.stderr[-2000:]}")
    path = OUT / kind / f"fmi{version}" / f"{name}.fmu"
    if not path.is_file():
        pytest.skip(f"the Reference FMUs have no FMI {version} {name}")
    return Path(path)
