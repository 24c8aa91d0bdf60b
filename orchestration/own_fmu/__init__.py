"""Bring your own controller: `cosim new-fmu` writes a model folder from the template
beside this file, `cosim build-fmu` builds any model folder into FMI 2 and FMI 3 FMUs
with the project's tools (docs/own-controller.md)."""

from pathlib import Path

PROJECT = Path(__file__).resolve().parents[2]  # the vsa-cosim checkout (installed editable)
TOOLS = PROJECT / "c_src" / "tools"
