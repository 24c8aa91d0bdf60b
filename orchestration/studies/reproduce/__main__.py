import argparse
import importlib
import sys
from pathlib import Path

SECTIONS = ["orchestration.studies.reproduce.paper", "orchestration.studies.reproduce.robustness",
            "orchestration.studies.reproduce.thesis", "orchestration.studies.reproduce.envelope",
            "orchestration.studies.reproduce.trajectory_bound"]


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m orchestration.studies.reproduce")
    p.add_argument("--out", default="results/reproduce")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    parts = ["# Reproduction report\n"]
    for name in SECTIONS:
        parts.append(importlib.import_module(name).run(out))
    (out / "REPORT.md").write_text("\n".join(parts), encoding="utf-8")
    print(f"report in {out / 'REPORT.md'}")
    return 0


sys.exit(main())
