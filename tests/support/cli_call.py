"""A command's main(argv) called in this process, its output captured, and a
Ctrl-C after limit_s seconds (a generated stop time can ask for 1e10 steps)."""

import contextlib
import io
import signal


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def call_captured(main, argv, limit_s):
    """(exit code, stdout, stderr); argparse's SystemExit becomes its code."""
    out, err = io.StringIO(), io.StringIO()
    previous = signal.signal(signal.SIGALRM, _interrupt)
    signal.setitimer(signal.ITIMER_REAL, limit_s)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main(argv)
            except SystemExit as e:
                rc = e.code if isinstance(e.code, int) else 2
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    return rc, out.getvalue(), err.getvalue()
