"""FMU instances kept alive between runs in one process (a sweep worker), so a
run resets them (fmi2Reset / fmi3Reset) instead of loading, instantiating
and freeing each FMU again: about half of what a 40 s scenario costs besides
its step loop.

A reset instance is, by the FMI standard, in the state right after
instantiation: every variable at its start value, no internal state. The run
then sets its parameters and start values and initializes exactly as on a
fresh instance (execution.py, algorithms.py), so a run on a reset instance is
the run on a fresh one, bit for bit (tests/test_instance_reuse.py checks it
for every shipped FMU, FMI 2 and 3, in both step orders).

What is reused, keyed by everything instantiation was given: the FMU file (its
absolute path, size and modification time), FMI version, GUID / instantiation
token, model identifier and instance name. Only FMUs whose reset this project
has checked: those its own generator builds (generationTool "vsa-cosim ...").
Never a HIL proxy: its instance stands for a live link to a target and the
hardware behind it, and a reset cannot bring the rig (its position, its
controller's session) back to where it was; each HIL run starts a fresh
session, as a single `cosim run` does. An FMU from another tool is not reused
either: resets are the least tested function of many exporters.

An instance goes back to the pool only after its run completed; after any
error, Discard, termination by the FMU, interruption or refused value the
run's instances are freed, and the next run starts on fresh ones. A reset that
fails frees the instance too, and a fresh one is made in its place."""

import itertools
import os
import shutil
import tempfile
import threading

import fmpy

from ..system.fmu_info import HIL_MARKER
from .me_slave import new_slave

GENERATOR = "vsa-cosim"  # generationTool prefix of the FMUs this project builds


def reusable(info):
    """Whether instances of this FMU (a system.fmu_info.FmuInfo) may be kept
    and reset between runs."""
    tool = getattr(info.md, "generationTool", None) or ""
    return tool.startswith(GENERATOR) and HIL_MARKER not in info.variables


def _file_key(path):
    path = os.path.abspath(path)  # (a symbolic link is its own key: at worst instances not shared)
    st = os.stat(path)
    return path, st.st_size, st.st_mtime_ns


class InstancePool:
    """Idle instances of this process, by key. acquire() gives a Slave ready
    for a run (reset or new); release() takes it back after a completed run,
    discard() frees it. stats: instantiated, reused, freed, reset_failed."""

    def __init__(self, reusable=reusable):
        self.reusable = reusable
        self._idle = {}  # key -> [Slave]
        self._dirs = {}  # file key -> unzip dir
        self._root = None
        self._count = itertools.count()  # names of the extraction folders
        self._lock = threading.Lock()
        self.stats = {"instantiated": 0, "reused": 0, "freed": 0, "reset_failed": 0}

    def _key(self, comp):
        file_key = _file_key(comp.info.path)
        info = comp.info
        return file_key + (info.fmi, info.guid, info.model_identifier, comp.name, info.interface)

    def _unzip_dir(self, file_key):
        """One extraction per FMU file, kept as long as the pool (an instance
        reads its resources folder again whenever it initializes)."""
        hit = self._dirs.get(file_key)
        if hit is None:
            for old in [k for k in self._dirs if k[0] == file_key[0]]:  # the file changed: drop the old one
                self._drop_file(old)
            if self._root is None:
                self._root = tempfile.mkdtemp(prefix="cosim-instances-")
            target = os.path.join(self._root, f"fmu{next(self._count)}")
            hit = self._dirs[file_key] = str(fmpy.extract(file_key[0], unzipdir=target))
        return hit

    def _drop_file(self, file_key):
        for key in [k for k in self._idle if k[:3] == file_key]:
            for slave in self._idle.pop(key):
                self._free(slave)
        self._dirs.pop(file_key, None)

    def _free(self, slave):
        slave.close()
        self.stats["freed"] += 1

    def acquire(self, comp, hook=None):
        """A Slave of comp for a new run: an idle instance reset to its state
        after instantiation, else a new one."""
        key = self._key(comp)
        with self._lock:
            idle = self._idle.get(key)
            slave = idle.pop() if idle else None
            unzip_dir = self._unzip_dir(key[:3])
        if slave is not None:
            ok = slave.reset(comp, hook)
            with self._lock:
                if ok:
                    self.stats["reused"] += 1
                    return slave
                self.stats["reset_failed"] += 1
                self._free(slave)
        slave = new_slave(comp, unzip_dir, hook)
        slave.pool_key = key
        with self._lock:
            self.stats["instantiated"] += 1
        return slave

    def owns(self, slave):
        return getattr(slave, "pool_key", None) is not None

    def release(self, slave):
        """Back to the pool after a completed run (terminated first); freed
        when it cannot terminate."""
        if not slave.alive or not slave.terminate():
            with self._lock:
                self._free(slave)
            return
        with self._lock:
            if slave.pool_key[:3] in self._dirs:
                self._idle.setdefault(slave.pool_key, []).append(slave)
            else:  # its file changed during the run
                self._free(slave)

    def discard(self, slave):
        """Free an instance after a run that did not complete."""
        with self._lock:
            self._free(slave)

    def idle(self):
        """How many instances wait, by key."""
        with self._lock:
            return {k: len(v) for k, v in self._idle.items() if v}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Free every idle instance and remove the extractions."""
        with self._lock:
            for slaves in self._idle.values():
                for slave in slaves:
                    self._free(slave)
            self._idle.clear()
            self._dirs.clear()
            root, self._root = self._root, None
        if root is not None:
            shutil.rmtree(root, ignore_errors=True)
