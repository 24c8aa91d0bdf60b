"""Ctrl-C held back while a Dask cluster closes.

A KeyboardInterrupt that lands inside distributed's close leaves the cluster
half closed; the interpreter's exit then waits about 10 s for it (distributed's
atexit handler) and the worker processes outlive the sweep meanwhile. So the
closing code runs with SIGINT recorded, and the interrupt is raised once it is
done. A second Ctrl-C during the close is not held: it interrupts at once."""

import contextlib
import signal
import threading


@contextlib.contextmanager
def held_ctrl_c():
    """Run the body with the first SIGINT deferred to its end (then KeyboardInterrupt).
    Outside the main thread, or when SIGINT has a handler of its own, the body runs as it is."""
    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    pressed = []

    def later(signum, frame):
        if pressed:
            raise KeyboardInterrupt
        pressed.append(signum)

    signal.signal(signal.SIGINT, later)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if pressed:
        raise KeyboardInterrupt
