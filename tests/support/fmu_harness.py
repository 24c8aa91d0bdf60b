"""Drive one FMU (FMI 2 or 3) through fmpy with the same calls for both
versions, returning FMI statuses instead of raising, and capturing the log."""
import os
import shutil
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from orchestration.execution.fmi import FmiStatus, instantiate

REPO = Path(__file__).resolve().parents[2]
FMU_DIR = Path(os.environ.get("VSA_FMU_DIR", REPO / "fmus"))
TEST_FMU_DIR = Path(os.environ.get("VSA_TEST_FMU_DIR", REPO / "build" / "test-fmus"))

OK, WARNING, DISCARD, ERROR, FATAL = (int(s) for s in list(FmiStatus)[:5])
_EXTRACTED = {}


def refused(f, status, *words):
    """The call returned Error and its last log line is an error naming each of words
    (f: an Fmu here or a RawFmu, both log (status, category, message))."""
    assert status == ERROR, f"expected an error, got {status}; log: {[m for _, _, m in f.log]}"
    assert f.log, "an error must come with a log message"
    last = f.log[-1]
    assert last[0] == ERROR
    for w in words:
        assert w in last[2], f"{w!r} not in {last[2]!r}"


def fmu_path(name, version=2, test_model=False):
    base = TEST_FMU_DIR if test_model else FMU_DIR
    path = base / (f"{name}.fmu" if version == 2 else f"fmi3/{name}.fmu")
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run `make fmus` (or `make test`) first")
    return path


def all_fmus(test_models=False):
    """(id, path) of every built FMU, both versions."""
    out = []
    bases = [FMU_DIR] + ([TEST_FMU_DIR] if test_models and TEST_FMU_DIR != FMU_DIR else [])
    for base in bases:
        for version, pattern in ((2, "*.fmu"), (3, "fmi3/*.fmu")):
            for p in sorted(base.glob(pattern)):
                out.append((f"{p.stem}-fmi{version}", p))
    return out


def extract(path):
    path = Path(path)
    key = (path, path.stat().st_mtime)
    if key not in _EXTRACTED:
        d = tempfile.mkdtemp(prefix=f"{path.stem}-")
        with zipfile.ZipFile(path) as z:
            z.extractall(d)
        _EXTRACTED[key] = d
    return _EXTRACTED[key]


class Fmu:
    """One instance. Methods return the FMI status (0 OK .. 4 fatal)."""

    def __init__(self, path, instance_name="inst", logging=False, unzip_dir=None):
        self.path = Path(path)
        self.dir = unzip_dir or extract(path)
        self.md = read_model_description(str(Path(self.dir) / "modelDescription.xml"))
        self.version = int(self.md.fmiVersion[0])
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.log = []
        # the master's one way of making fmpy instances; the log gets text
        self.slave = instantiate(self.version, self.md.guid, self.dir, self.md.coSimulation.modelIdentifier,
                                 instance_name, lambda status, category, message:
                                 self.log.append((status, category, message)), logging_on=logging)

    def messages(self):
        return [m for _, _, m in self.log]

    # -- calling
    def call(self, fn, *args):
        try:
            result = getattr(self.slave, fn)(*args)
        except FMICallException as exc:
            return exc.status, None
        return OK, result

    def vr(self, name):
        return self.vars[name].valueReference

    def enter_init(self, start=0.0, stop=None):
        if self.version == 2:
            s, _ = self.call("setupExperiment", None, start, stop)
            if s > WARNING:
                return s
            return self.call("enterInitializationMode")[0]
        return self.call("enterInitializationMode", None, start, stop)[0]

    def exit_init(self):
        return self.call("exitInitializationMode")[0]

    def initialize(self, start=0.0, stop=None, **values):
        for name, value in values.items():
            s = self.set(name, value)
            assert s == OK, f"setting {name}={value!r}: status {s}, log {self.messages()}"
        s = self.enter_init(start, stop)
        assert s == OK, self.messages()
        s = self.exit_init()
        assert s == OK, self.messages()

    def do_step(self, t, h):
        return self.call("doStep", t, h)[0]

    def _typed(self, kind, name_or_vr):
        if name_or_vr == "time" and "time" not in self.vars:  # FMI 2 FMUs do not declare it
            name_or_vr = 0
        v = self.vars[name_or_vr] if isinstance(name_or_vr, str) else None
        vr = v.valueReference if v else name_or_vr
        t = kind or (v.type if v else "Real")
        if self.version == 2:
            fn = {"Real": "Real", "Float64": "Real", "Integer": "Integer",
                  "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}[t]
        else:
            fn = {"Real": "Float64", "Float64": "Float64", "Integer": "Int32", "Int32": "Int32",
                  "Enumeration": "Int64", "Boolean": "Boolean", "String": "String"}[t]
        return fn, vr

    def get(self, name_or_vr, kind=None):
        fn, vr = self._typed(kind, name_or_vr)
        s, r = self.call("get" + fn, [vr])
        value = r[0] if r is not None else None
        if isinstance(value, bytes):
            value = value.decode()
        return s, value

    def value(self, name):
        s, v = self.get(name)
        assert s <= WARNING, f"get {name}: status {s}: {self.messages()}"
        return v

    def set(self, name_or_vr, value, kind=None):
        v = self.vars.get(name_or_vr) if isinstance(name_or_vr, str) else None
        if v is not None and v.type == "Enumeration" and isinstance(value, str):
            value = next(int(i.value) for i in v.declaredType.items if i.name == value)
        fn, vr = self._typed(kind, name_or_vr)
        return self.call("set" + fn, [vr], [value])[0]

    def get_state(self):
        return self.call("getFMUstate" if self.version == 2 else "getFMUState")

    def set_state(self, state):
        return self.call("setFMUstate" if self.version == 2 else "setFMUState", state)[0]

    def serialize(self, state):
        return self.call("serializeFMUstate" if self.version == 2 else "serializeFMUState", state)

    def deserialize(self, data):
        return self.call("deSerializeFMUstate" if self.version == 2 else "deserializeFMUState",
                         data)

    def reset(self):
        return self.call("reset")[0]

    def terminate(self):
        return self.call("terminate")[0]

    def free(self):
        """Free the instance and unload the library, once (a second call is a no-op:
        fmpy would free a dangling instance and unload a library others still use)."""
        if not getattr(self, "_freed", False):
            self._freed = True
            self.slave.freeInstance()


def copy_fmu_dir(path):
    """A private unzipped copy (for tests that replace the binary)."""
    d = tempfile.mkdtemp(prefix=f"{Path(path).stem}-copy-")
    shutil.copytree(extract(path), d, dirs_exist_ok=True)
    return d


def _sanitizer_runtime(name):
    import subprocess
    path = subprocess.run(["cc", f"-print-file-name={name}"], capture_output=True,
                          text=True).stdout.strip()
    assert Path(path).is_file(), f"{name} not found: install gcc's sanitizer runtimes"
    return path


def run_sanitized(suites, pytest_args=(), **env):
    """Run test files in a pytest subprocess with ASan and UBSan preloaded (for the
    sanitizer builds of the FMUs and targets); assert no report and a pass."""
    import subprocess
    import sys
    env = dict(os.environ, **env,
               LD_PRELOAD=f"{_sanitizer_runtime('libasan.so')} {_sanitizer_runtime('libubsan.so')}",
               ASAN_OPTIONS="detect_leaks=0:abort_on_error=0:exitcode=86",
               UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:exitcode=87")
    paths = [str(REPO / "tests" / s) for s in suites]
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        *pytest_args, *paths], env=env, capture_output=True, text=True, cwd=REPO)
    out = r.stdout + r.stderr
    for marker in ("AddressSanitizer", "runtime error:", "LeakSanitizer"):
        assert marker not in out, out[-6000:]
    assert r.returncode == 0, out[-6000:]
    assert " passed" in out
