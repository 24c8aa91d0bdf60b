"""Real-time scheduling for the thread that steps a `--realtime` run
(simulation.realtime_priority, --rt-priority): SCHED_FIFO at the given
priority from the loop's start to its end, so that the host's other work does
not delay a step's exchange with a HIL target (measured: c_src/hil/README.md,
"Wire time"). Linux's real-time throttling (kernel.sched_rt_runtime_us) keeps
5 % of each second for the rest of the system."""

import os

from ..errors import CosimError

HOW = ("run as root, give the Python interpreter CAP_SYS_NICE (setcap cap_sys_nice+ep), or raise "
       "the user's rtprio limit (/etc/security/limits.conf: USER - rtprio 99); 0 keeps the default "
       "scheduling")


def fifo_permitted():
    """Whether this process may switch a thread to SCHED_FIFO (root, CAP_SYS_NICE or rtprio)."""
    if not hasattr(os, "sched_setscheduler"):
        return False
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    except PermissionError:
        return False
    os.sched_setscheduler(0, policy, param)
    return True


def fifo(priority, where):
    """The calling thread at SCHED_FIFO `priority`; returns what puts it back."""
    if not hasattr(os, "sched_setscheduler"):
        raise CosimError(where, f"realtime_priority = {priority}: this platform has no SCHED_FIFO",
                         "set realtime_priority = 0")
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        raise CosimError(where, f"realtime_priority = {priority}: this process may not use SCHED_FIFO",
                         HOW) from None
    return lambda: os.sched_setscheduler(0, policy, param)
