"""The compatibility table of README.md, from what the tests measured
(results/compat/*.json, written by tests/support/compat/record.py).

    python tests/support/compat/table.py [--write README.md | --check README.md]

prints the table; --write replaces the part of README.md between the
compat-table markers with it; --check exits 1 when that part differs (or when
no test has recorded anything)."""
import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # tests/, for support.compat
from support.compat.record import OUT  # noqa: E402

START, END = "<!-- compat-table:start -->", "<!-- compat-table:end -->"
TOOL_ORDER = ("fmpy validate", "fmutool -check", "fmpy simulate (", "fmi-sim", "libcosim", "fmutool fmucontainer",
              "fmpy simulate_ssp", "cosim run", "x86_64-windows", "aarch64-linux")


def rows():
    out = [json.loads(p.read_text(encoding="utf-8")) for p in sorted(OUT.glob("*.json"))]

    def key(r):
        rank = next((i for i, t in enumerate(TOOL_ORDER) if r["tool"].startswith(t)), len(TOOL_ORDER))
        return rank, r["tool"], r["fmu"], r["fmi"]
    return sorted(out, key=key)


def grouped(found):
    """Rows that say the same for several FMUs or FMI versions, as one row."""
    groups = {}
    for r in found:
        r = dict(r, fmi=r["fmi"].split(".")[0])
        key = (r["tool"], r["works"], r["what"], r["limitation"], r["test"].split("[")[0])
        groups.setdefault(key, []).append(r)
    out = []
    for rs in groups.values():
        first = dict(rs[0])
        first["fmu"] = ", ".join(dict.fromkeys(r["fmu"] for r in rs))
        first["fmi"] = ", ".join(sorted(set(r["fmi"] for r in rs)))
        out.append(first)
    return out


def _cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def render(found):
    lines = [START,
             "| tool | FMU or system | FMI | works | measured | tool's limitation | test |",
             "|---|---|---|---|---|---|---|"]
    for r in grouped(found):
        test = r["test"].split("::")
        where = f"`{test[0]}::{test[1].split('[')[0]}`" if len(test) > 1 else f"`{r['test']}`"
        lines.append("| " + " | ".join(_cell(x) for x in (
            r["tool"], r["fmu"], r["fmi"], "yes" if r["works"] else "**no**", r["what"], r["limitation"] or "-",
            where)) + " |")
    lines.append(END)
    return "\n".join(lines)


def replaced(text, table):
    if START not in text or END not in text:
        raise SystemExit(f"README has no {START} ... {END} section")
    head, rest = text.split(START, 1)
    return head + table + rest.split(END, 1)[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", metavar="README")
    ap.add_argument("--check", metavar="README")
    args = ap.parse_args(argv)
    found = rows()
    if not found:
        print(f"no results in {OUT}: run the interoperability tests first (make compat-table)", file=sys.stderr)
        return 1
    table = render(found)
    if args.write:
        path = Path(args.write)
        path.write_text(replaced(path.read_text(encoding="utf-8"), table), encoding="utf-8")
        print(f"wrote {len(found)} rows into {path}")
    elif args.check:
        path = Path(args.check)
        if replaced(path.read_text(encoding="utf-8"), table) != path.read_text(encoding="utf-8"):
            print(f"{path}: the compatibility table differs from {OUT}: run make compat-table", file=sys.stderr)
            return 1
    else:
        print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
