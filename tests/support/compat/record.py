"""What the interoperability tests measured, one JSON file per test and row, in
results/compat/ (git-ignored). `make compat-table` (tests/support/compat/table.py) turns
them into the compatibility table of docs/compatibility.md, so the table says what a test
run saw, not what someone wrote."""
import hashlib
import json
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
OUT = Path(os.environ.get("VSA_COMPAT_DIR", ROOT / "results" / "compat"))


def record(tool, fmu, fmi, works, what, limitation="", test=None):
    """One row: `tool` used on `fmu` (a name or a loop) as FMI `fmi`; `works`:
    True/False; `what` it did; `limitation` the tool's own, if any; `test`: the
    pytest node id (from PYTEST_CURRENT_TEST when not given)."""
    test = test or os.environ.get("PYTEST_CURRENT_TEST", "").split(" ")[0]
    row = {"tool": tool, "fmu": fmu, "fmi": str(fmi), "works": bool(works), "what": what,
           "limitation": limitation, "test": test}
    key = hashlib.sha1(f"{tool}|{fmu}|{fmi}".encode()).hexdigest()[:16]
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f"{key}.json").write_text(json.dumps(row, indent=1) + "\n", encoding="utf-8")
    return row
