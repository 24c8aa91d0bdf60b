"""HIL frames from a wire that lies: mutated and random frames fed to the
target's and the proxy's decoders (c_src/fuzz/hil_fuzz_*.c), plain and under
ASan+UBSan, the target in version 1 and version 2 sessions. Each driver checks on its own (c_src/fuzz/wire_model.c, the
protocol written again) that every bad frame is counted exactly once, that
each reply is the one the protocol asks for and that the session keeps
working. The test suite feeds a few ten thousand frames per side; `make fuzz`
feeds VSA_HIL_FUZZ_FRAMES (1,000,000)."""
import os
import re
import shutil
import subprocess

from pathlib import Path

import pytest
from fmpy import read_model_description

from support.build_lock import build_lock
from support.fmu_harness import REPO, extract

FRAMES = int(os.environ.get("VSA_HIL_FUZZ_FRAMES", "20000"))
FUZZ = REPO / "build" / "fuzz"
SANITIZER_ENV = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:exitcode=86",
                 "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1:exitcode=87"}


PROXY = {"": REPO / "build" / "hil" / "test-fmus" / "GlueProbeProxy.fmu",
         "-asan": REPO / "build" / "hil" / "asan-fmus" / "GlueProbeProxy.fmu"}


def run_fuzzer(binary, *args):
    path = FUZZ / binary
    assert path.is_file(), f"{path} is missing: run `make test-fmus` (make test does)"
    r = subprocess.run([str(path), "--frames", str(FRAMES), *args], capture_output=True, text=True,
                       env=dict(os.environ, **SANITIZER_ENV), timeout=1800)
    print(r.stdout.strip())
    for marker in ("AddressSanitizer", "runtime error:", "LeakSanitizer"):
        assert marker not in r.stderr, r.stderr[-6000:]
    findings = [line for line in r.stderr.splitlines() if "FINDING" in line]
    assert r.returncode == 0 and not findings, (r.returncode, findings, r.stderr[-3000:])
    injected = int(r.stdout.split(" frames injected")[0].split()[-1])
    assert injected >= FRAMES and "0 findings" in r.stdout, r.stdout
    return r.stdout


@pytest.mark.parametrize("version", [1, 2, 3, 4], ids=["v1", "v2", "v3", "v4"])
@pytest.mark.parametrize("keyed", [False, True], ids=["no-key", "key"])
@pytest.mark.parametrize("build", ["", "-asan"])
@pytest.mark.parametrize("transport", ["datagram", "serial"])
def test_target_survives_lying_wire(build, transport, keyed, version):
    """With a key the driver also sends frames without a MAC and with another
    key's; in both modes other proxies' HELLOs while the session runs, each of
    which must be refused as busy. Version 2 and 3 sessions: steps ahead kept and
    undone, whole-value requests, frames naming bases the target let go (3: the
    values predicted from the bases' history), and every reply equal to a
    reference target's that saw no injected frame."""
    out = run_fuzzer(f"hil_fuzz_target{build}", *(["--serial"] if transport == "serial" else []),
                     *(["--key"] if keyed else []), *([f"--v{version}"] if version >= 2 else []))
    assert "(exact" in out
    if version >= 2:
        assert f"hil_fuzz_target version {version}:" in out, out
        kept, undone, whole = (int(out.split(what)[0].split()[-1])
                               for what in (" steps ahead kept", " undone", " whole-value requests"))
        assert kept > 0 and undone > 0 and whole > 0 and "every reply the reference target's" in out
    busy = int(out.split(" HELLOs refused as busy")[0].split()[-1])
    no_mac = int(out.split(" without a valid MAC")[0].split()[-1])
    assert busy > 0 and no_mac > 0, out


@pytest.mark.parametrize("version", [1, 2, 3, 4])
@pytest.mark.parametrize("keyed", [False, True], ids=["no-key", "key"])
@pytest.mark.parametrize("build", ["", "-asan"])
def test_proxy_survives_lying_wire(build, keyed, version, tmp_path):
    """With a key the relay also forges the awaited reply itself (other values,
    no MAC or another key's): the proxy must drop and count every one. Versions 2
    and 3 (the target plays one that speaks up to that version): compact frames
    relative to bases (3: predicted from their history), the input changed and the
    output read before each step, so that steps are made ahead and kept; the
    counters read after each step cost no exchange."""
    fmu = PROXY[build]
    assert fmu.is_file(), f"{fmu} is missing: run `make test-fmus asan-fmus` (make test does)"
    unzipped = extract(fmu)
    md = read_model_description(str(Path(unzipped) / "modelDescription.xml"))
    vr = {v.name: str(v.valueReference) for v in md.modelVariables}
    out = run_fuzzer(f"hil_fuzz_proxy{build}", "--dir", unzipped,
                     "--id", md.coSimulation.modelIdentifier, "--token", md.guid,
                     "--vr-host", vr["host"], "--vr-port", vr["port"],
                     "--vr-deadline", vr["deadline"], "--vr-corrupt", vr["corrupt_total"],
                     "--vr-stale", vr["stale_total"], "--vr-version", vr["protocol_version"],
                     *([f"--v{version}", "--vr-input", vr["u"], "--vr-output", vr["y"]] if version >= 2 else []),
                     *(key_args(tmp_path, vr) if keyed else []))
    assert "counters exact" in out and f"version {version}:" in out
    ahead, kept, steps = (int(out.split(what)[0].split()[-1])
                          for what in (" steps asked ahead", " kept", " steps all OK"))
    assert (ahead > 0 and kept > 0) if version >= 2 else ahead == kept == 0, out
    # one exchange a step: reading the proxy's own counters (held outputs) after a step never makes one
    assert ahead <= steps, out


def key_args(tmp_path, vr):
    key = tmp_path / "link.key"
    key.write_text(bytes(range(32)).hex())
    key.chmod(0o600)
    return ["--key-file", str(key), "--vr-key-file", vr["key_file"], "--vr-auth",
            vr["auth_failed_total"]]


def test_decoders_agree_with_the_protocol_deterministic():
    """protocol.c's frame and COBS decoders against wire_model.c, over valid
    frames and their mutations (the corpus run that needs no clang)."""
    out = run_fuzzer_runs("hil_decode_fuzz", FRAMES)
    assert "decoders agree" in out


def run_fuzzer_runs(binary, runs):
    path = FUZZ / binary
    assert path.is_file(), f"{path} is missing: run `make test-fmus` (make test does)"
    r = subprocess.run([str(path), "--runs", str(runs)], capture_output=True, text=True,
                       env=dict(os.environ, **SANITIZER_ENV), timeout=1800)
    print(r.stdout.strip())
    assert r.returncode == 0 and "0 findings" in r.stdout, r.stderr[-3000:]
    return r.stdout


def test_decoders_under_libfuzzer(tmp_path):
    """Coverage-guided: libFuzzer (Debian's clang) mutates a corpus of valid
    frames and COBS encodings for FRAMES runs."""
    if shutil.which("clang") is None:
        pytest.skip("libFuzzer needs the Debian package clang (.ci/apt/fuzz.txt)")
    with build_lock():
        build = subprocess.run(["make", "--no-print-directory", "build/fuzz/hil_decode_libfuzzer"],
                               cwd=REPO, capture_output=True, text=True)
    if build.returncode != 0 and "fsanitize=fuzzer" in build.stderr:
        pytest.skip(f"this clang cannot build a libFuzzer target: {build.stderr[-300:]}")
    assert build.returncode == 0, build.stderr[-3000:]
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    subprocess.run([str(FUZZ / "hil_decode_fuzz"), "--write-corpus", str(corpus)], check=True)
    r = subprocess.run([str(FUZZ / "hil_decode_libfuzzer"), f"-runs={FRAMES}", "-seed=17",
                        "-max_len=4096", f"-artifact_prefix={tmp_path}/", str(corpus)],
                       capture_output=True, text=True, timeout=3600,
                       env=dict(os.environ, **SANITIZER_ENV))
    tail = r.stderr[-4000:]
    print(next((line for line in r.stderr.splitlines() if line.startswith("Done ")), tail))
    done = re.search(r"^Done (\d+) runs", r.stderr, re.M)  # libFuzzer may end a mutation batch past -runs
    assert r.returncode == 0 and done and int(done.group(1)) >= FRAMES, tail
    assert "FINDING" not in r.stderr and not list(tmp_path.glob("crash-*")), tail
