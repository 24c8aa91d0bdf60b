"""`cosim sweep CONFIG SWEEP.toml [--out DIR] [--workers N] [--scheduler ADDRESS] [--resume]`."""

import argparse
import sys

from ..errors import CosimError
from .cluster import CONNECT_TIMEOUT_S
from .run import sweep

EXIT_CONFIG, EXIT_INTERRUPTED = 2, 130


def _parser():
    p = argparse.ArgumentParser(prog="cosim sweep", description="Run a parameter sweep or Monte Carlo study "
                                "of a config on Dask (see orchestration/README.md).")
    p.add_argument("config", nargs="?", metavar="CONFIG",
                   help="the config (default: the one the sweep file names with config = ...)")
    p.add_argument("spec", metavar="SWEEP.toml", help="the sweep file: what varies, what is kept")
    p.add_argument("--out", metavar="DIR", help="output folder (default: results/sweeps/<sweep file name>/)")
    p.add_argument("--workers", metavar="N", type=int, help="LocalCluster worker processes (default: the cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--chunk", metavar="N", type=int,
                   help="runs per Dask task (default: 4 tasks per worker, at most 64 runs each)")
    p.add_argument("--resume", action="store_true", help="run only the runs missing from --out")
    p.add_argument("--new-instances", action="store_true",
                   help="instantiate the FMUs for every run instead of resetting the instances a worker keeps")
    p.add_argument("--timeout", type=float, default=CONNECT_TIMEOUT_S, metavar="S",
                   help=f"seconds to wait for the scheduler (default {CONNECT_TIMEOUT_S:g})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plots", action="store_true", help="no figures")
    return p


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        res = sweep(args.config, args.spec, out=args.out, workers=args.workers, scheduler=args.scheduler,
                    resume=args.resume, progress=False if args.no_progress else None, timeout=args.timeout,
                    plots=not args.no_plots, chunk=args.chunk,
                    reuse=not args.new_instances)
    except CosimError as e:
        print(f"cosim: error: {e.text()}", file=sys.stderr)
        return EXIT_CONFIG
    except KeyboardInterrupt:
        print("cosim: sweep interrupted; the finished runs are kept (--resume runs the rest)", file=sys.stderr)
        return EXIT_INTERRUPTED
    counts = ", ".join(f"{n} {s}" for s, n in sorted(res.counts.items()))
    print(f"{res.table.num_rows} runs ({counts}); {res.computed} computed now")
    print(f"results in {res.out_dir}/ (sweep.parquet, sweep.csv)")
    return 0 if res.counts.get("completed", 0) == res.table.num_rows else 1


if __name__ == "__main__":
    sys.exit(main())
