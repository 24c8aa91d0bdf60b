"""The compatibility table of docs/compatibility.md, from what the tests measured
(results/compat/*.json, written by tests/support/compat/record.py).

    python tests/support/compat/table.py [--write docs/compatibility.md | --check docs/compatibility.md]
                                         [--summary README.md]

prints the table; --write replaces the part of the file between the
compat-table markers with it; --check exits 1 when that part differs (or when
no test has recorded anything); --summary writes the table's one-line summary
between the compat-summary markers of README.md."""
import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # tests/, for support.compat
from support.compat.record import OUT  # noqa: E402

START, END = "<!-- compat-table:start -->", "<!-- compat-table:end -->"
SUMMARY_START, SUMMARY_END = "<!-- compat-summary:start -->", "<!-- compat-summary:end -->"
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


def summary(table):
    """One line for the README, counted from the rendered table."""
    rows = [line for line in table.splitlines() if line.startswith("| ") and not line.startswith("| tool ")]
    works = sum(1 for line in rows if line.split(" | ")[3] == "yes")
    return (f"{SUMMARY_START}\n{works} of the {len(rows)} interoperability checks work; the other {len(rows) - works} "
            "are limits of the tools, each named, in [docs/compatibility.md](docs/compatibility.md) (written "
            f"by `make compat-table`).\n{SUMMARY_END}")


def replaced(text, table, start=START, end=END):
    if start not in text or end not in text:
        raise SystemExit(f"the file has no {start} ... {end} section")
    head, rest = text.split(start, 1)
    return head + table + rest.split(end, 1)[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", metavar="README")
    ap.add_argument("--check", metavar="README")
    ap.add_argument("--summary", metavar="README", help="write the table's one-line summary into this file")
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
    if args.summary:
        path = Path(args.summary)
        path.write_text(replaced(path.read_text(encoding="utf-8"), summary(table), SUMMARY_START, SUMMARY_END),
                        encoding="utf-8")
        print(f"wrote the summary line into {path}")
    if args.check:
        path = Path(args.check)
        if replaced(path.read_text(encoding="utf-8"), table) != path.read_text(encoding="utf-8"):
            print(f"{path}: the compatibility table differs from {OUT}: run make compat-table", file=sys.stderr)
            return 1
    if not (args.write or args.check or args.summary):
        print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
