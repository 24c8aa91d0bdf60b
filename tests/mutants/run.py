"""make mutants: apply each deliberate fault of faults.toml to a scratch copy of the
work tree, rebuild what it touches, run the tests that guard it, and report the test
that caught it. Exit 0 only when every fault was caught (a failing or erroring test, a
collection error: never a skip or a pass) and the unmutated copy passed the same tests.

  python tests/mutants/run.py [--only ID ...] [--repeat N] [--keep] [--report PATH]
"""
import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FAULTS = Path(__file__).with_name("faults.toml")
# built FMUs and targets (a fault in Python needs no rebuild), and the live page's npm package
COPIED_BUILDS = ("build", "fmus", "orchestration/live/web/node_modules")


def load(path=FAULTS):
    faults = tomllib.loads(path.read_text())["fault"]
    ids = [f["id"] for f in faults]
    dup = {i for i in ids if ids.count(i) > 1}
    if dup:
        sys.exit(f"{path}: fault ids used twice: {sorted(dup)}")
    return faults


def scratch_copy(dest):
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                           capture_output=True, check=True).stdout.decode().split("\0")
    for rel in filter(None, files):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    for d in COPIED_BUILDS:
        if (ROOT / d).is_dir():
            shutil.copytree(ROOT / d, dest / d, symlinks=True, dirs_exist_ok=True)
    (dest / ".venv").symlink_to(ROOT / ".venv")


def apply(fault, dest):
    """The edits of one fault; each `old` must occur exactly once, so that a list gone
    out of date with the code fails loudly instead of testing nothing."""
    for edit in fault.get("edit", []):
        path = dest / edit["file"]
        text = path.read_text()
        n = text.count(edit["old"])
        if n != 1:
            raise RuntimeError(f"fault {fault['id']}: {edit['file']} has {n} copies of {edit['old']!r}, not 1")
        path.write_text(text.replace(edit["old"], edit["new"]))
    for rel in fault.get("remove", []):
        shutil.rmtree(dest / rel)
    for rel, content in fault.get("add", {}).items():
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        (dest / rel).write_text(content)
        if rel.split("/")[0] == "_mutant_bin":
            (dest / rel).chmod(0o755)


def environment(fault, dest):
    env = dict(os.environ, PYTHONPATH=str(dest), PYTHONDONTWRITEBYTECODE="1")
    if (dest / "_mutant_site").is_dir():
        env["PYTHONPATH"] = f"{dest / '_mutant_site'}{os.pathsep}{dest}"
    if (dest / "_mutant_bin").is_dir():
        env["PATH"] = f"{dest / '_mutant_bin'}{os.pathsep}{env['PATH']}"
    env.update(fault.get("env", {}))
    return env


def first_failure(junit):
    """The node id of the first failed or erroring test case, or None."""
    if not junit.is_file():
        return None
    for case in ET.parse(junit).iter("testcase"):
        if case.find("failure") is not None or case.find("error") is not None:
            cls, name = case.get("classname", ""), case.get("name", "")
            return f"{cls.replace('.', '/')}.py::{name}" if cls else name
    return None


def run_tests(dest, tests, env, log, junit):
    cmd = [str(ROOT / ".venv" / "bin" / "python"), "-m", "pytest", *tests, "-x", "-q", "-p", "no:cacheprovider",
           "-m", "not slow", f"--junitxml={junit}"]
    with log.open("a") as f:
        f.write(f"$ {' '.join(cmd)}\n")
        f.flush()
        return subprocess.run(cmd, cwd=dest, env=env, stdout=f, stderr=subprocess.STDOUT).returncode


def build(fault, dest, env, log):
    """The fault's build commands, in the scratch copy ($PY: the project's Python)."""
    env = dict(env, PY=str(ROOT / ".venv" / "bin" / "python"))
    for command in fault.get("build", []):
        with log.open("a") as f:
            f.write(f"$ {command}\n")
            f.flush()
            rc = subprocess.run(["bash", "-c", command], cwd=dest, env=env, stdout=f,
                                stderr=subprocess.STDOUT).returncode
        if rc != 0:
            return f"`{command}` failed (exit {rc})"
    return None


def one(fault, workdir, logs, baseline=False):
    """(outcome, detail): outcome 'caught' | 'survived' | 'broken'; for the baseline,
    'passed' | 'failed'."""
    name = "baseline" if baseline else fault["id"]
    dest = Path(tempfile.mkdtemp(prefix=f"{name}-", dir=workdir))
    log, junit = logs / f"{name}.log", dest / "junit.xml"
    log.write_text("")
    try:
        scratch_copy(dest)
        if not baseline:
            apply(fault, dest)
        env = environment(fault if not baseline else {}, dest)
        why = None if baseline else build(fault, dest, env, log)
        if why:
            return "broken", why
        rc = run_tests(dest, fault["tests"], env, log, junit)
        failed = first_failure(junit)
        if baseline:
            return ("passed", "") if rc == 0 else ("failed", failed or f"pytest exit {rc}")
        if rc in (1, 2) and failed:
            return "caught", failed
        return "survived", f"pytest exit {rc}" + (" (only skips or passes)" if rc in (0, 5) else "")
    finally:
        shutil.rmtree(dest, ignore_errors=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="fault ids to run (default: all)")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each fault (each must be caught)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the run of the unmutated copy")
    ap.add_argument("--report", type=Path, default=ROOT / "results" / "mutants" / "REPORT.md")
    args = ap.parse_args(argv)
    faults = load()
    if args.only:
        unknown = set(args.only) - {f["id"] for f in faults}
        if unknown:
            sys.exit(f"unknown fault ids: {sorted(unknown)}; see {FAULTS}")
        faults = [f for f in faults if f["id"] in args.only]
    logs = args.report.parent / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    rows, ok = [], True
    with tempfile.TemporaryDirectory(prefix="mutants-") as work:
        work = Path(work)
        if not args.no_baseline:
            tests = sorted({t for f in faults for t in f["tests"]})
            outcome, detail = one({"id": "baseline", "tests": tests}, work, logs, baseline=True)
            print(f"baseline (unmutated, {len(tests)} test files): {outcome} {detail}", flush=True)
            if outcome != "passed":
                sys.exit(f"the unmutated copy does not pass its guard tests ({detail}); see {logs}/baseline.log")
        for fault in faults:
            for k in range(args.repeat):
                t0 = time.monotonic()
                outcome, detail = one(fault, work, logs)
                dt = time.monotonic() - t0
                ok &= outcome == "caught"
                rows.append((fault["id"], fault["what"], outcome, detail, dt))
                print(f"{fault['id']}{f' #{k + 1}' if args.repeat > 1 else ''}: {outcome} by {detail} "
                      f"({dt:.0f} s)", flush=True)
    lines = ["# Deliberate faults and the tests that caught them", "",
             f"{sum(r[2] == 'caught' for r in rows)} of {len(rows)} caught (tests/mutants/faults.toml; "
             f"load average at the end {os.getloadavg()[0]:.1f}).", "",
             "| fault | what | outcome | caught by (first failing test) | s |", "|---|---|---|---|---|"]
    lines += [f"| `{i}` | {w} | {o} | `{d}` | {dt:.0f} |" for i, w, o, d, dt in rows]
    args.report.write_text("\n".join(lines) + "\n")
    print(f"report: {args.report}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
