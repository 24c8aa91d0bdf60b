"""The HIL firmware in QEMU (used by test_hil_firmware.py and the bench): builds
build/firmware/<C>-qemu.elf and runs it on QEMU's mps2-an385 with the link UART
on a pseudo-terminal, which a proxy FMU opens as its serial device, and the
firmware's debug text in a file.

QEMU drops what the guest sends while nobody has the pty open, and a pty
echoes in its default (cooked) mode: so QEMU starts paused, this opens the pty
raw and keeps it open (never reading it: the proxy reads), then resumes the
guest over QMP."""
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import termios
import time
import tty
from pathlib import Path

from support.build_lock import build_lock

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "build" / "firmware"
BUILD = ROOT / "c_src" / "hil" / "firmware" / "build_firmware.py"
PACKAGES = "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm"
QEMU_HZ = 25_000_000  # mps2-an385's core clock, the unit of the firmware's ticks

_built = set()


def missing():
    """None, or why the firmware cannot be built and run here (naming the packages)."""
    sys.path.insert(0, str(BUILD.parent))
    import build_firmware
    why = build_firmware.toolchain_missing()
    if why is None and shutil.which("qemu-system-arm") is None:
        why = "qemu-system-arm not found"
    return None if why is None else f"{why} (Debian packages: {PACKAGES})"


def build(controller, board="qemu"):
    """build/firmware/<controller>-<board>.elf (and the Due's), built if out of date."""
    if (controller, board) not in _built:
        with build_lock():
            r = subprocess.run([sys.executable, str(BUILD), str(ROOT / "c_src" / "models" / controller),
                                "--out", str(FIRMWARE), "--werror", "--boards", f"{board},due"],
                               capture_output=True, text=True, cwd=ROOT)
        assert r.returncode == 0, r.stderr
        _built.add((controller, board))
    return FIRMWARE / f"{controller}-{board}.elf"


class QemuTarget:
    """QEMU running one firmware. .device: the pty a proxy opens (transport
    serial); .debug(): the firmware's debug text so far. icount: QEMU counts
    instructions (1 per ns of virtual time), so the firmware's ticks measure
    instructions, not the host's speed."""

    def __init__(self, elf, workdir, icount=True, machine="mps2-an385", serial=None):
        """serial: a serial device for the link UART (e.g. one end of a paced
        line, tests/support/paced_line.py) instead of a pty of QEMU's own."""
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.debug_path = self.workdir / "firmware-debug.txt"
        self.qmp_path = self.workdir / "qmp.sock"
        for p in (self.debug_path, self.qmp_path):
            p.unlink(missing_ok=True)
        cmd = ["qemu-system-arm", "-M", machine, "-nodefaults", "-display", "none",
               "-S", "-qmp", f"unix:{self.qmp_path},server=on,wait=off",
               "-serial", serial or "pty", "-serial", f"file:{self.debug_path}",
               "-kernel", str(elf)]
        if icount:
            cmd += ["-icount", "shift=0"]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True)
        self.fd = None
        try:
            if serial:
                self.device = None
            else:
                self.device = self._pty()
                self.fd = os.open(self.device, os.O_RDWR | os.O_NOCTTY)
                tty.setraw(self.fd, termios.TCSANOW)
            self._qmp("cont")
        except Exception:
            self.stop()
            raise

    def _pty(self):
        lines = []
        for line in self.proc.stdout:
            lines.append(line)
            m = re.search(r"(/dev/pts/\d+)", line)
            if m:
                return m.group(1)
        raise RuntimeError("qemu-system-arm did not start: " + "".join(lines))

    def _qmp(self, command):
        deadline = time.monotonic() + 10
        while not self.qmp_path.exists():
            if time.monotonic() > deadline or self.proc.poll() is not None:
                raise RuntimeError("QEMU's QMP socket did not appear")
            time.sleep(0.01)
        with socket.socket(socket.AF_UNIX) as s:
            s.connect(str(self.qmp_path))
            f = s.makefile("rw")
            json.loads(f.readline())  # greeting
            for cmd in ("qmp_capabilities", command):
                f.write(json.dumps({"execute": cmd}) + "\n")
                f.flush()
                while True:  # skip events until the command's answer
                    answer = json.loads(f.readline())
                    if "return" in answer or "error" in answer:
                        break
                assert "return" in answer, answer

    def debug(self):
        return self.debug_path.read_text(errors="replace") if self.debug_path.exists() else ""

    def wait_debug(self, pattern, timeout=10.0):
        """The first match of pattern in the debug text, waiting for it."""
        deadline = time.monotonic() + timeout
        while True:
            m = re.search(pattern, self.debug())
            if m or time.monotonic() > deadline:
                return m
            time.sleep(0.02)

    def stats(self):
        """The last 'hil-fw stats' line as a dict of ints."""
        lines = [ln for ln in self.debug().splitlines() if ln.startswith("hil-fw stats")]
        if not lines:
            return None
        out = {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", lines[-1])}
        # the controller's work of a whole step (its OUTPUTS requests and the STEP), if printed
        period = [ln for ln in self.debug().splitlines() if ln.startswith("hil-fw period")]
        if period:
            out.update({f"period_{k}": int(v) for k, v in re.findall(r"(\w+)=(\d+)", period[-1])})
        return out

    def stop(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        if self.proc.stdout:
            self.proc.stdout.close()
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def proxy_config(tmp_path, config, component, controller, device, **parameters):
    """A config that includes `config` and swaps `component` for its proxy FMU
    on the serial device (None: UDP, its port among the parameters): one line (its
    fmu) plus the link parameters."""
    import textwrap
    params = dict(deadline=2.0, setup_timeout=5.0)
    if device is not None:
        params.update(transport="serial", device=device)
    params.update(parameters)
    lines = "\n".join(f"{k} = {json.dumps(v)}" for k, v in params.items())
    text = textwrap.dedent(f"""\
        include = "{Path(config).resolve()}"
        [components.{component}]
        fmu = "{ROOT / 'fmus' / 'hil' / f'{controller}Proxy.fmu'}"
        [components.{component}.parameters]
        """) + lines + "\n"
    path = Path(tmp_path) / f"firmware_{controller}.toml"
    path.write_text(text)
    return path


def differences(reference, swapped):
    """{column: (samples that differ in any bit, max |difference|)}."""
    import numpy as np
    out = {}
    for name in reference.names:
        a, b = np.asarray(reference[name], float), np.asarray(swapped[name], float)
        assert a.shape == b.shape, name
        out[name] = (int(np.sum(a.view(np.uint64) != b.view(np.uint64))),
                     float(np.max(np.abs(a - b))) if a.size else 0.0)
    return out


def instructions(ticks):
    """Firmware ticks (mps2-an385's 25 MHz SysTick) under -icount shift=0
    (1 instruction = 1 ns) as instructions."""
    return ticks * 1e9 / QEMU_HZ


def libm_probe(workdir, vsa_math=False):
    """newlib's (exp | sin | cos | pow) values from tests/firmware/libm_probe.c
    run in QEMU (vsa_math: c_src/common/vsa_math.c's instead): a list of
    (function, x, y) as float64s."""
    sys.path.insert(0, str(BUILD.parent))
    import build_firmware as bf
    fw = BUILD.parent
    name = "vsa_math_probe" if vsa_math else "libm_probe"
    elf = Path(workdir) / f"{name}.elf"
    common = ROOT / "c_src" / "common"
    extra = ["-DPROBE_VSA_MATH", f"-I{common}", str(common / "vsa_math.c")] if vsa_math else []
    cmd = [bf.CC, *bf.CPU, *bf.CFLAGS, "-Werror", f"-I{fw}", *extra,
           str(ROOT / "tests" / "firmware" / "libm_probe.c"), str(fw / "fw_sys.c"), str(fw / "cortexm.c"), str(fw / "board_qemu.c"), f"-L{fw}",
           f"-T{fw / 'board_qemu.ld'}", "--specs=nano.specs", "-nostartfiles", "-Wl,--gc-sections",
           "-o", str(elf), "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = Path(workdir) / f"{name}.txt"
    proc = subprocess.Popen(["qemu-system-arm", "-M", "mps2-an385", "-nodefaults", "-display", "none",
                             "-serial", "null", "-serial", f"file:{out}", "-kernel", str(elf)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not (out.exists() and out.read_text().endswith("end\n")):
            assert time.monotonic() < deadline and proc.poll() is None, "the libm probe did not finish"
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.wait()
    import struct
    as_float = lambda h: struct.unpack("<d", bytes.fromhex(h)[::-1])[0]  # noqa: E731
    return [(f, as_float(x), as_float(y)) for f, x, y in
            (line.split() for line in out.read_text().splitlines()[:-1])]
