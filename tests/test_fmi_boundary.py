"""The FMI call boundary as users see it: `cosim run --trace-fmi`, the call
hook, status labels, `cosim --version` and `cosim check`'s schedules."""

import re

import pytest

import orchestration as co
from orchestration.execution.fmi import FmiStatus
from support.cosim_helpers import cosim, filter_gain_config

LINE = re.compile(r"^(\d+\.\d{6}) (\w+) (fmi[23]\w+)\((.*)\) -> (\w+) (\d+\.\d) us$")


def chain(tmp_path, fail_at=None, fmi=2):
    return filter_gain_config(tmp_path, fail_at, fmi)


@pytest.mark.parametrize("fmi", [2, 3])
def test_trace_fmi_writes_every_call_with_arguments_status_and_time(tmp_path, fmi):
    cfg = chain(tmp_path, fmi=fmi)
    trace = tmp_path / "trace.txt"
    r = cosim("run", cfg, "--out", tmp_path / "out", "--trace-fmi", trace, "--no-progress")
    assert r.returncode == 0, r.stderr
    lines = trace.read_text().splitlines()
    parsed = [LINE.match(line) for line in lines]
    assert all(parsed), [line for line, m in zip(lines, parsed) if not m][:3]
    calls = [(m[2], m[3]) for m in parsed]
    p = f"fmi{fmi}"
    assert calls[0] == ("f", f"{p}Instantiate") and calls[-1] == ("g", f"{p}FreeInstance")
    for inst in ("f", "g"):
        steps = [m for m in parsed if m[2] == inst and m[3] == f"{p}DoStep"]
        assert len(steps) == 10 and all(m[5] == "OK" for m in steps)
        # the arguments as passed: instance, communication point, step size
        times = [float(m[4].split(", ")[1]) for m in steps]
        assert times == pytest.approx([0.1 * k for k in range(10)])
        assert all(m[4].split(", ")[2] == "0.10000000000000001" for m in steps)
        assert sum(1 for c in calls if c == (inst, f"{p}Terminate")) == 1
    # a get shows the values it read: the last g.y read is 2 (g's k) times the last f.y read
    # (y is value reference 2 in both FMUs)
    get = f"{p}Get{'Real' if fmi == 2 else 'Float64'}"
    last_y = {inst: [float(v) for v in re.findall(r"\[([^\]]*)\]", m[4])[1].split(", ")]
              for inst in ("f", "g") for m in parsed if m[2] == inst and m[3] == get and m[4].startswith("c, [2],")}
    assert last_y["g"] == [2.0 * last_y["f"][0]] and last_y["f"][0] != 0.0, last_y
    assert (tmp_path / "out" / "results.csv").read_bytes() == _untraced_csv(tmp_path, cfg)


def _untraced_csv(tmp_path, cfg):
    r = cosim("run", cfg, "--out", tmp_path / "plain", "--no-progress")
    assert r.returncode == 0, r.stderr
    return (tmp_path / "plain" / "results.csv").read_bytes()


def test_the_trace_shows_the_failing_call_and_the_hook_sees_it(tmp_path):
    cfg = chain(tmp_path, fail_at=0.35)
    seen = []
    with pytest.raises(co.StepError) as err:
        co.run(cfg, out=False, fmi_hook=lambda *call: seen.append(call), trace_fmi=tmp_path / "t.txt")
    assert err.value.status == FmiStatus.DISCARD
    failing = [c for c in seen if c[3] > FmiStatus.WARNING]
    assert [(c[0], c[1]) for c in failing] == [("f", "fmi2DoStep")]
    assert "f fmi2DoStep(c, 0.30000000000000004, 0.10000000000000001, 1) -> Discard" in (tmp_path / "t.txt").read_text()


def test_trace_fmi_into_a_folder_that_cannot_be_written_is_a_clear_error(tmp_path):
    r = cosim("run", chain(tmp_path), "--out", tmp_path / "out", "--trace-fmi", tmp_path / "no" / "such" / "t.txt")
    assert r.returncode == 2 and "--trace-fmi" in r.stderr and "Traceback" not in r.stderr


def test_status_labels_are_the_standard_names():
    assert [FmiStatus.label(s) for s in range(6)] == ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
    assert FmiStatus.label(17) == "17"
    assert "returned Fatal" in co.StepError("p", "fmi2DoStep", 4, 0.5, []).text()


def test_version_prints_the_environment_block():
    r = cosim("--version")
    assert r.returncode == 0
    for key in ("cosim (vsa-cosim) ", "python ", "fmpy ", "numpy ", "scipy ", "platform "):
        assert key in r.stdout, r.stdout


def test_check_prints_the_schedule_of_both_algorithms(tmp_path):
    r = cosim("check", chain(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "at each point (gauss-seidel): doStep all | get f[y]; set g[u]; get g[" in r.stdout
    assert 'with algorithm = "jacobi" it would be: set g[u] | doStep all | get f[y]; get g[' in r.stdout
