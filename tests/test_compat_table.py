"""The compatibility table of docs/compatibility.md is the one `make compat-table`
generates: it cites exactly the tests that record interoperability results, each of
which exists, and it has the shape tests/support/compat/table.py writes; README.md's
summary line is the one that table gives."""
import ast
import re
from pathlib import Path

from support.compat import table

ROOT = Path(__file__).resolve().parent.parent


def _section():
    text = (ROOT / "docs" / "compatibility.md").read_text(encoding="utf-8")
    assert table.START in text and table.END in text, "docs/compatibility.md lost its compat-table markers"
    return text.split(table.START, 1)[1].split(table.END, 1)[0]


def _recording_tests():
    found = set()
    for path in sorted((ROOT / "tests").glob("test_*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for fn in tree.body:
            if isinstance(fn, ast.FunctionDef) and fn.name.startswith("test_"):
                calls = [n for n in ast.walk(fn) if isinstance(n, ast.Call)
                         and getattr(n.func, "id", None) == "record"]
                if calls:
                    found.add(f"tests/{path.name}::{fn.name}")
    return found


def test_readme_table_cites_exactly_the_recording_tests():
    rows = [line for line in _section().splitlines() if line.startswith("| ") and not line.startswith("| tool ")]
    assert rows, "the table is empty: run make compat-table"
    cited = {m.group(1) for line in rows for m in [re.search(r"`(tests/[^`]+)`\s*\|\s*$", line)] if m}
    assert len(cited) and all(line.rstrip().endswith("` |") for line in rows)
    assert cited == _recording_tests(), "docs/compatibility.md's table is out of date: run make compat-table"


def test_readme_summary_line_is_the_tables():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert table.summary(table.START + _section() + table.END) in readme, "run make compat-table"
    assert table.START not in readme, "the table itself lives in docs/compatibility.md"


def test_table_rendering_groups_rows_that_say_the_same():
    rows = [{"tool": "t", "fmu": f, "fmi": v, "works": True, "what": "ok", "limitation": "", "test": "tests/x.py::f[a]"}
            for f in ("A", "B") for v in ("2.0", "3")]
    rows.append({"tool": "t", "fmu": "C", "fmi": "2", "works": False, "what": "bad", "limitation": "why",
                 "test": "tests/x.py::f[c]"})
    text = table.render(rows)
    assert "| t | A, B | 2, 3 | yes | ok | - | `tests/x.py::f` |" in text
    assert "| t | C | 2 | **no** | bad | why | `tests/x.py::f` |" in text
