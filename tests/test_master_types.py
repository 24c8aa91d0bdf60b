"""The master with every FMI 2/3 variable type, FMU termination and
structural parameters, on the hand-written test FMUs of
tests/fixture_fmus/typed/ (TypesProbe3: FMI 3, TermProbe2: FMI 2). Expected
values are written here from the FMUs' definitions; where fmpy's own
simulate_fmu supports the case, the master's recorded points must equal its
results bit for bit."""

import csv
import json
import textwrap

import fmpy
import numpy as np
import pytest

import orchestration as co
from support.cosim_helpers import cosim, typed_fmu, write_config

INT_TYPES = {"Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1), "Int16": (-2**15, 2**15 - 1),
             "UInt16": (0, 2**16 - 1), "Int32": (-2**31, 2**31 - 1), "UInt32": (0, 2**32 - 1),
             "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1)}


@pytest.fixture(scope="module")
def fmus():
    return {"TYPES": typed_fmu("TypesProbe3"), "TERM": typed_fmu("TermProbe2")}


def _rows(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[2:]


def _config(tmp_path, fmus, body="", stop=0.3, step=0.1, top="", simulation="", name="system.toml", **components):
    """A config of [simulation] stop/step (and the lines in simulation), one
    [components.X] per X = "TYPES" or "TERM", then body (more tables,
    dedented); top goes before the tables."""
    head = [top, "[simulation]", f"stop = {stop}", f"step = {step}", simulation]
    head += [f'[components.{c}]\nfmu = "{{{f}}}"' for c, f in components.items()]
    return write_config(tmp_path, "\n".join(head) + "\n" + textwrap.dedent(body).lstrip("\n"), name=name, **fmus)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("bound", [0, 1])
def test_every_integer_type_passes_its_limits_exactly(tmp_path, fmus, bound, algorithm):
    """Each type's minimum (and maximum) goes from a's start value through a
    connection into b and back out, unchanged, and is written exactly in the
    CSV and the Result."""
    starts = "\n".join(f"{t}_in = {r[bound]}" for t, r in INT_TYPES.items())
    conns = ",\n".join(f'  "a.{t}_out -> b.{t}_in"' for t in INT_TYPES)
    cfg = _config(tmp_path, fmus, f"""
        [components.a.start]
        {starts}
        [record]
        variables = ["a.*Int*_out", "b.*Int*_out"]
        """, top=f"connections = [\n{conns}\n]", simulation=f'algorithm = "{algorithm}"',
                  a="TYPES", b="TYPES")
    res = co.run(cfg, out=tmp_path / "out")
    header, rows = _rows(tmp_path / "out" / "results.csv")
    assert len(rows) == 4
    for t, r in INT_TYPES.items():
        for comp in "ab":
            name = f"{comp}.{t}_out"
            assert [int(row[header.index(name)]) for row in rows] == [r[bound]] * 4, name
            assert [int(x) for x in res[name]] == [r[bound]] * 4, name


@pytest.mark.parametrize("name, value, message", [
    ("Int8_in", 200, "outside the range of Int8 [-128, 127]"),
    ("UInt8_in", -1, "outside the range of UInt8 [0, 255]"),
    ("Int16_in", -32769, "outside the range of Int16 [-32768, 32767]"),
    ("UInt16_in", 65536, "outside the range of UInt16 [0, 65535]"),
    ("Int32_in", 2147483648, "outside the range of Int32 [-2147483648, 2147483647]"),
    ("UInt32_in", 4294967296, "outside the range of UInt32 [0, 4294967295]"),
    ("Int64_in", 2**63, "outside the range of Int64 [-9223372036854775808, 9223372036854775807]"),
    ("UInt64_in", 2**64, "outside the range of UInt64 [0, 18446744073709551615]"),
    ("Int64_in", 1.5, "needs a whole number"),
    ("n", 17, "outside its range [1, 16]"),
    ("blob", 1, "Binary variables cannot be set"),
])
def test_values_out_of_a_type_range_are_refused_by_check(tmp_path, fmus, name, value, message):
    cfg = _config(tmp_path, fmus, a="TYPES")
    r = cosim("check", cfg, "--set", f"a.{name}={value}")
    assert r.returncode == 2, r.stdout
    assert message in r.stderr and f"a.{name}" in r.stderr
    assert "Traceback" not in r.stderr


def test_64_bit_values_equal_fmpy_bit_for_bit(tmp_path, fmus):
    """2^53 + 1 and 2^64 - 1 do not fit a float64: the master sets, gets and
    records them exactly, as fmpy's simulate_fmu reads them; Float32 too."""
    start = {"Int64_in": 2**53 + 1, "UInt64_in": 2**64 - 1, "Int32_in": -2**31, "Float32_in": 0.1}
    cfg = _config(tmp_path, fmus, """
        [components.a.start]
        Int64_in = 9007199254740993
        UInt64_in = 18446744073709551615
        Int32_in = -2147483648
        Float32_in = 0.1
        [record]
        variables = ["a.Int64_out", "a.UInt64_out", "a.Int32_out", "a.Float32_out", "a.counter"]
        """, stop=0.5, a="TYPES")
    res = co.run(cfg, out=False)
    ref = fmpy.simulate_fmu(str(fmus["TYPES"]), start_time=0.0, stop_time=0.5, output_interval=0.1,
                            start_values=start, output=["Int64_out", "UInt64_out", "Int32_out", "Float32_out",
                                                        "counter"])
    assert len(ref) == len(res.time) == 6
    for name in ("Int64_out", "UInt64_out", "Int32_out"):
        assert res[f"a.{name}"].tolist() == ref[name].tolist(), name
    assert res["a.UInt64_out"].tolist() == [2**64 - 1] * 6
    assert res["a.Int64_out"].tolist() == [2**53 + 1] * 6
    np.testing.assert_array_equal(res["a.Float32_out"], ref["Float32_out"].astype(float))
    np.testing.assert_array_equal(res["a.counter"], ref["counter"])
    np.testing.assert_array_equal(res.time, np.arange(6) * 0.1)


def test_csv_reals_round_trip_the_run(tmp_path, fmus):
    cfg = _config(tmp_path, fmus, """
        [components.a.start]
        Float32_in = 0.1
        [record]
        variables = ["a.Float32_out"]
        """, a="TYPES")
    res = co.run(cfg, out=tmp_path / "out")
    header, rows = _rows(tmp_path / "out" / "results.csv")
    assert [float(r[1]) for r in rows] == res["a.Float32_out"].tolist()  # bit for bit
    assert rows[0][1] == "%.17g" % float(np.float32(0.2))
    assert [float(r[0]) for r in rows] == res.time.tolist()


def _conversion_config(tmp_path, fmus, value, convert=True):
    conv = ', convert = true' if convert else ''
    return _config(tmp_path, fmus, f"""
        [components.a.start]
        Int64_in = {value}
        [record]
        variables = ["a.Int64_out", "t.n_in", "t.n_out"]
        """, top=f'connections = [{{ connect = "a.Int64_out -> t.n_in"{conv} }}]', a="TYPES", t="TERM")


def test_integer_conversion_needs_convert_and_is_range_checked(tmp_path, fmus):
    r = cosim("check", _conversion_config(tmp_path, fmus, 5, convert=False))
    assert r.returncode == 2
    assert "a.Int64_out is Int64" in r.stderr and "t.n_in is Integer" in r.stderr and "convert = true" in r.stderr
    res = co.run(_conversion_config(tmp_path, fmus, -2**31), out=False)
    assert res["t.n_out"].tolist() == [-2**31] * 4
    assert res["t.n_in"].tolist() == [-2**31] * 4
    with pytest.raises(co.CosimError, match=r"4294967298.*outside the input's range \[-2147483648, 2147483647\]"):
        co.run(_conversion_config(tmp_path, fmus, 2**32 + 2), out=False)


def test_int64_conversion_outside_range_at_initialization_names_the_connection(tmp_path, fmus):
    """A start value outside the input's range (Int64 -> FMI 2 Integer) stops `cosim run`
    at initialization with the connection and the value named; the results file has its
    header and unit rows only, since no step was computed."""
    cfg = _conversion_config(tmp_path, fmus, 2**32 + 2)
    r = cosim("run", cfg, "--out", tmp_path / "out")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "connection a.Int64_out -> t.n_in: value 4294967298 at initialization" in r.stderr, r.stderr
    rows = list(csv.reader((tmp_path / "out" / "results.csv").open()))
    assert rows == [["time", "a.Int64_out", "t.n_in", "t.n_out"], ["s", "", "", ""]]


def _term_config(tmp_path, fmus, which, stop_at, interval=0.1):
    comp = {"fmi3": "TYPES", "fmi3-discard": "TYPES", "fmi2": "TERM", "fmi2-finish": "TERM"}[which]
    finish = "finish_step = 1" if which == "fmi2-finish" else ""
    param = "discard_at" if which == "fmi3-discard" else "stop_at"
    return _config(tmp_path, fmus, f"""
        [components.a.parameters]
        {param} = {stop_at}
        {finish}
        [record]
        variables = ["a.counter"]
        interval = {interval}
        """, stop=1.0, a=comp)


@pytest.mark.parametrize("which, at, t_end, why", [
    ("fmi3", 0.35, 0.4, "(terminateSimulation)"),
    ("fmi3-discard", 0.35, 0.3, "fmi3DoStep returned Discard in the step from t = 0.3 s and reports it terminated, "
                                "its last successful time 0.35 s"),
    ("fmi3-discard", 0.4, 0.4, "(terminateSimulation)"),
    ("fmi2", 0.35, 0.3, "its last successful time 0.35 s; the run ends at the last complete point"),
    ("fmi2-finish", 0.35, 0.4, "after completing the step to t = 0.4 s and fmi2Terminated is true")])
def test_fmu_termination_ends_the_run_as_terminated(tmp_path, fmus, which, at, t_end, why):
    """FMI 3: the step to t = 0.4 returns OK with terminateSimulation (its row
    is kept); with discard_at it returns Discard and terminateSimulation, and
    lastSuccessfulTime says whether the step stopped inside (0.35: the run
    ends at 0.3) or was done (0.4: its row is read and kept). FMI 2: the step
    from 0.3 would pass stop_at = 0.35 and returns Discard with fmi2Terminated
    true; fmi2LastSuccessfulTime says whether the FMU stopped at 0.35 (partial
    step: the run ends at 0.3 with that row) or completed the step
    (finish_step = 1: the row of 0.4 is read and kept)."""
    cfg = _term_config(tmp_path, fmus, which, at)
    r = cosim("run", cfg, "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    assert "terminated" in r.stdout and "component 'a' ended the simulation" in r.stdout
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["status"] == "terminated"
    assert "ended the simulation" in metrics["message"] and why in metrics["message"]
    assert metrics["t_end"] == pytest.approx(t_end)
    header, rows = _rows(tmp_path / "out" / "results.csv")
    counts = [float(r[1]) for r in rows]
    assert counts == list(range(round(t_end / 0.1) + 1))
    assert float(rows[-1][0]) == pytest.approx(t_end)


def test_terminated_last_point_recorded_between_record_points(tmp_path, fmus):
    res = co.run(_term_config(tmp_path, fmus, "fmi3", 0.35, interval=0.3), out=False)
    assert res.status == "terminated"
    np.testing.assert_allclose(res.time, [0.0, 0.3, 0.4])
    assert res["a.counter"].tolist() == [0.0, 3.0, 4.0]


def test_fmi3_termination_equals_fmpy(tmp_path, fmus):
    res = co.run(_term_config(tmp_path, fmus, "fmi3", 0.35), out=False)
    ref = fmpy.simulate_fmu(str(fmus["TYPES"]), stop_time=1.0, output_interval=0.1,
                            start_values={"stop_at": 0.35}, output=["counter"])
    np.testing.assert_array_equal(res["a.counter"], ref["counter"])
    np.testing.assert_allclose(res.time, ref["time"], rtol=0, atol=1e-12)


def test_structural_parameter_set_in_configuration_mode(tmp_path, fmus):
    cfg = _config(tmp_path, fmus, """
        [components.a.parameters]
        n = 5
        """, stop=0.2, a="TYPES")
    calls = []
    co.run(cfg, out=False, fmi_hook=lambda inst, fn, args, status, s: calls.append((fn, status)))
    names = [fn for fn, _ in calls]
    i = names.index("fmi3EnterConfigurationMode")
    assert names[i:i + 3] == ["fmi3EnterConfigurationMode", "fmi3SetUInt64", "fmi3ExitConfigurationMode"]
    assert all(status == 0 for _, status in calls[i:i + 3])
    assert names.index("fmi3EnterInitializationMode") > i


@pytest.mark.parametrize("what, text, message", [
    ("connect array", 'connections = ["a.y -> b.Float32_in"]', "cannot connect 'a.y': it is an FMI 3 array"),
    ("string to binary", 'connections = ["a.label -> b.blob_in"]', "type mismatch: a.label is String, b.blob_in is Binary"),
    ("string to real", 'connections = ["a.label -> b.Float32_in"]', "a.label is String, b.Float32_in is Float32"),
    ("real to string", 'connections = ["a.counter -> b.text_in"]', "a.counter is Float64, b.text_in is String"),
    ("gain on string", 'connections = [{ connect = "a.label -> b.text_in", gain = 2.0 }]',
     "gain/offset given on a String connection (a.label -> b.text_in)"),
    ("delay on binary", 'connections = [{ connect = "a.blob -> b.blob_in", delay = 1 }]',
     "delay = 1 given on a Binary connection (a.blob -> b.blob_in)"),
    ("convert on binary", 'connections = [{ connect = "a.blob -> b.blob_in", convert = true }]',
     "convert given on a Binary connection"),
])
def test_unsupported_cases_refused_by_check(tmp_path, fmus, what, text, message):
    conns, rest = (text, "") if text.startswith("connections") else ("", text)
    cfg = _config(tmp_path, fmus, rest, stop=0.2, top=conns, a="TYPES", b="TYPES")
    r = cosim("check", cfg)
    assert r.returncode == 2, (what, r.stdout)
    assert message in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def test_default_recording_skips_what_cannot_be_recorded_and_runs(tmp_path, fmus):
    """Every output of TypesProbe3 by default (the array too), the run does
    what check said."""
    cfg = _config(tmp_path, fmus, stop=0.2, a="TYPES")
    assert cosim("check", cfg).returncode == 0
    res = co.run(cfg, out=False)
    assert "a.counter" in res and "a.y[3]" in res and "a.label" in res and "a.blob" in res


def test_default_experiment_gives_what_the_config_does_not(tmp_path, fmus):
    """TypesProbe3 says start 0, stop 0.5, step 0.1: used when [simulation]
    is empty; a config value wins; cosim info and check show them."""
    cfg = write_config(tmp_path, """
        [simulation]
        [components.a]
        fmu = "{TYPES}"
        [record]
        variables = ["a.counter"]
        """, **fmus)
    r = cosim("check", cfg)
    assert r.returncode == 0, r.stderr
    assert "5 steps of 0.1 s from 0 to 0.5 s" in r.stdout
    res = co.run(cfg, out=False)
    assert res["a.counter"].tolist() == [0, 1, 2, 3, 4, 5]
    res = co.run(cfg, out=False, stop=0.2)
    assert res["a.counter"].tolist() == [0, 1, 2]
    info = cosim("info", fmus["TYPES"])
    assert "DefaultExperiment: start = 0 s, stop = 0.5 s, step = 0.1 s" in info.stdout


def test_no_stop_anywhere_is_refused(tmp_path, fmus):
    cfg = write_config(tmp_path, """
        [simulation]
        step = 0.1
        [components.a]
        fmu = "{TERM}"
        [components.b]
        fmu = "{TYPES}"
        """, **fmus)
    r = cosim("check", cfg)  # TermProbe2 says stop 1, TypesProbe3 0.5
    assert r.returncode == 2
    assert "has no 'stop' and the FMUs' DefaultExperiments disagree (a: 1 s, b: 0.5 s)" in r.stderr


def test_strings_and_binaries_recorded_in_csv_and_mat(tmp_path, fmus):
    """label = "step k", blob = {k, 0xAB, 0}, text_out = text_in (with a
    quote and a comma): the CSV quotes Strings as CSV does and writes Binaries
    in hex; the MAT file holds them as cell arrays; an FMI 3 termination
    keeps the last row, texts too."""
    import scipy.io

    cfg = _config(tmp_path, fmus, """
        [components.a.parameters]
        stop_at = 0.25
        [components.a.start]
        text_in = 'say "hi", then go'
        [record]
        variables = ["a.counter", "a.label", "a.blob", "a.text_out"]
        interval = 0.2
        """, stop=1.0, a="TYPES")
    res = co.run(cfg, out=tmp_path / "out")
    assert res.status == "terminated"
    assert res["a.label"] == ["step 0", "step 2", "step 3"]
    assert res["a.blob"] == [bytes([k, 0xAB, 0]) for k in (0, 2, 3)]
    assert res["a.text_out"] == ['say "hi", then go'] * 3
    header, rows = _rows(tmp_path / "out" / "results.csv")
    assert header == ["time", "a.counter", "a.label", "a.blob", "a.text_out"]
    assert [r[2:] for r in rows] == [[f"step {k}", f"{k:02x}ab00", 'say "hi", then go'] for k in (0, 2, 3)]
    raw = (tmp_path / "out" / "results.csv").read_text().splitlines()[2]
    assert raw.endswith('"step 0",00ab00,"say ""hi"", then go"')
    mat = scipy.io.loadmat(tmp_path / "out" / "results.mat")
    labels = [str(x[0]) for x in mat["a"]["label"][0, 0].ravel()]
    assert labels == ["step 0", "step 2", "step 3"]
    blobs = [x.ravel().tolist() for x in mat["a"]["blob"][0, 0].ravel()]
    assert blobs == [[0, 171, 0], [2, 171, 0], [3, 171, 0]]
    res2 = co.run(_config(tmp_path, fmus, """
        [record]
        variables = ["t.label"]
        """, stop=0.5, step=0.25, name="two.toml", t="TERM"), out=False)
    assert res2["t.label"] == ["k=0", "k=1", "k=2"]  # FMI 2 String (fmpy's simulate_fmu records no Strings)


def test_array_sized_by_structural_parameter_recorded_per_element(tmp_path, fmus):
    """n = 5 set in Configuration Mode: y has 5 elements, y[i] = i k,
    recorded as columns y[1] .. y[5] (fmpy's simulate_fmu sets structural
    parameters outside Configuration Mode, so it cannot run this case)."""
    cfg = _config(tmp_path, fmus, """
        [components.a.parameters]
        n = 5
        [record]
        variables = ["a.y", "a.counter"]
        """, a="TYPES")
    res = co.run(cfg, out=tmp_path / "out")
    header, rows = _rows(tmp_path / "out" / "results.csv")
    assert header == ["time"] + [f"a.y[{i}]" for i in range(1, 6)] + ["a.counter"]
    for i in range(1, 6):
        assert res[f"a.y[{i}]"].tolist() == [i * k for k in range(4)]


def test_array_with_default_size_equals_fmpy(tmp_path, fmus):
    cfg = _config(tmp_path, fmus, """
        [record]
        variables = ["a.y"]
        """, a="TYPES")
    res = co.run(cfg, out=False)  # n's start value: 3
    assert [n for n in res.names if n.startswith("a.y")] == ["a.y[1]", "a.y[2]", "a.y[3]"]
    ref = fmpy.simulate_fmu(str(fmus["TYPES"]), stop_time=0.3, output_interval=0.1, output=["y"])
    np.testing.assert_array_equal(np.array([res[f"a.y[{i}]"] for i in range(1, 4)]).T, ref["y"])


def test_wildcards_record_text_outputs_not_text_inputs_or_parameters(tmp_path, fmus):
    cfg = _config(tmp_path, fmus, """
        [record]
        variables = ["a.*"]
        """, stop=0.1, a="TYPES")
    res = co.run(cfg, out=False)
    assert "a.label" in res and "a.text_out" in res and "a.text_in" not in res
    assert "a.Int8_in" in res  # numeric inputs are recorded as before
