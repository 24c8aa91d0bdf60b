"""One build at a time across pytest workers (make test runs the suite on several
processes): artifacts built on first use are shared, so two workers must not write
the same files at once. The builders check what is up to date, so whoever waits
finds the work done."""
import fcntl
from contextlib import contextmanager
from pathlib import Path

LOCK = Path(__file__).resolve().parents[2] / "build" / ".test-build.lock"


@contextmanager
def build_lock():
    LOCK.parent.mkdir(parents=True, exist_ok=True)
    with open(LOCK, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
