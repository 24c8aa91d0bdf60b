"""The Dask backend of sweeps and of the tuning: a LocalCluster of worker
processes on this machine by default, or an existing cluster by address."""

import contextlib
import logging
import os
import warnings

from ..errors import CosimError
from .held_ctrl_c import held_ctrl_c

CONNECT_TIMEOUT_S = 10.0
WORKERS_TIMEOUT_S = 30.0


def default_workers():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _check_workers(workers, where):
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise CosimError(where, f"--workers {workers!r} must be a whole number >= 1", "e.g. --workers 2")


def local_cluster(n):
    """A LocalCluster of n single-threaded worker processes, no dashboard."""
    import dask
    from distributed import LocalCluster

    # Each run is a root task: let a worker hold its next runs (no scheduler round trip between two).
    # No sampling profiler in the workers: its thread reads the running task's stack every 10 ms under
    # the GIL, a few ms of each run.
    with dask.config.set({"distributed.scheduler.worker-saturation": float("inf"),
                          "distributed.worker.profile.enabled": False}), warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Port .* is already in use")  # it takes another one
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                            dashboard_address=None, silence_logs=logging.CRITICAL, memory_limit=0)


@contextlib.contextmanager
def open_client(workers=None, scheduler=None, timeout=CONNECT_TIMEOUT_S):
    """Yield (client, remote). workers: LocalCluster size (default: the cores);
    scheduler: "tcp://HOST:PORT" of a running `dask scheduler` (then workers
    is not used). An unreachable scheduler is a CosimError after timeout s."""
    try:
        from distributed import Client
    except ImportError:
        raise CosimError("sweep", "the Dask backend needs the package distributed",
                         "install the project's requirements (make venv)") from None
    _check_workers(workers, "--workers")
    for name in ("distributed", "distributed.nanny", "distributed.scheduler", "distributed.worker"):
        logging.getLogger(name).setLevel(logging.ERROR)
    if scheduler:
        try:
            client = Client(scheduler, timeout=timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as e:
            raise CosimError(f"--scheduler {scheduler}",
                             f"no Dask scheduler answered within {timeout:g} s ({type(e).__name__}: {e})",
                             "start one with `dask scheduler` and workers with `dask worker ADDRESS`, "
                             "or leave out --scheduler to run on this machine") from None
        try:
            try:
                client.wait_for_workers(1, timeout=WORKERS_TIMEOUT_S)
            except (TimeoutError, OSError):
                raise CosimError(f"--scheduler {scheduler}",
                                 f"the scheduler has no worker after {WORKERS_TIMEOUT_S:g} s",
                                 "start workers with `dask worker ADDRESS` in this project's environment") from None
            yield client, True
        finally:
            with held_ctrl_c():
                client.close()
        return
    cluster = local_cluster(workers or default_workers())
    client = None
    try:
        client = Client(cluster, set_as_default=False)
        yield client, False
    finally:
        with held_ctrl_c():
            try:
                if client is not None:
                    client.close()
            finally:
                cluster.close()
