"""Property-based tests (Hypothesis) of sweep files (`cosim sweep`). Whatever
the document, reading it (load_spec), checking it against a config (prepare)
and making its runs (points.runs) either succeed or raise a CosimError whose
text is one line naming the file (with a line number inside the file where
one is given); no other exception, and nothing that hangs or fills memory
(sweeps of more than MAX_RUNS runs are refused before any point is built).
Documents are generated four ways: a working sweep with values replaced,
keys dropped or added at any depth; the same with values a user would
plausibly write (most stay valid: these are the ones run); sweeps built from the format's own keys
with arbitrary values; and text damaged at the byte level (non-UTF-8 bytes,
NULs, control characters). A few are run for real with `cosim sweep
--workers 1` on a 0.2 s config. The test suite runs a few hundred; `make
fuzz` runs VSA_CONFIG_EXAMPLES (10,000)."""
import time
import tomllib

import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from support.cli_call import call_captured

import orchestration as co
from orchestration.errors import CosimError
from orchestration.sweep import main as sweep_main
from orchestration.sweep.points import runs
from orchestration.sweep.run import prepare
from orchestration.sweep.spec import MAX_RUNS, load_spec
from test_config_fuzz import EXAMPLES, SETTINGS, base_config, mutate, to_toml

TARGETS = ["f.T", "g.k", "f.x0", "simulation.stop", "simulation.step", "simulation.algorithm",
           "g.u", "f.y", "nope.x", "f.nope", "f", ".", "", "f.", "simulation.nope", "g.n_in"]
KEYS = ["config", "set", "grid", "random", "results", "values", "start", "stop", "step", "num",
        "unit", "distribution", "low", "high", "mean", "std", "seed", "samples", "metrics",
        "keep_csv", "value", *TARGETS]
SPECIAL = [0, -1, 1, 2**63 - 1, -2**63, 10**12, 10**30, 0.0, -0.0, 1e-300, 1e300, -1e308, 1e308,
           float("nan"), float("inf"), -float("inf"), "uniform", "normal", "log-uniform", "gauss",
           "deg", "rad", "N.m/rad", "s", "furlong", "jacobi", "gauss-seidel", "system.toml",
           "~nosuchuser/x.toml", "../x.toml", "/", "", "rmse.f.y", "max_abs.g.y", "\x00", "\ufeff"]
scalars = st.one_of(
    st.integers(), st.floats(), st.booleans(), st.text(max_size=20), st.sampled_from(SPECIAL))
grid_tables = st.fixed_dictionaries({}, optional={
    "start": scalars, "stop": scalars, "step": scalars, "num": scalars, "unit": scalars,
    "values": st.lists(scalars, max_size=4)})
dist_tables = st.fixed_dictionaries({"distribution": st.sampled_from(SPECIAL[16:20]) | scalars}, optional={
    "low": scalars, "high": scalars, "mean": scalars, "std": scalars, "unit": scalars})
values = st.recursive(scalars | grid_tables | dist_tables, lambda inner: st.one_of(
    st.lists(inner, max_size=4),
    st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=8), inner, max_size=4)),
    max_leaves=10)

# values a user would plausibly write, so that many mutated sweeps stay valid and are planned and run
tenths = st.sampled_from([0.1, 0.2, 0.3, 0.5, 1.0, 2.0])
plausible = st.one_of(
    tenths, st.integers(1, 3), st.sampled_from(["deg", "s", "ms", "rad", "jacobi", "gauss-seidel"]),
    st.lists(tenths, min_size=1, max_size=3, unique=True),
    st.builds(lambda a, n, u: {"start": a, "stop": a + 1.0, "num": n, **({"unit": u} if u else {})},
              st.floats(0.05, 1.0), st.integers(1, 3), st.sampled_from([None, "s", "ms", "deg"])),
    st.builds(lambda a, step: {"start": a, "stop": a + 0.5, "step": step}, st.floats(0.05, 1.0),
              st.sampled_from([0.25, 0.5, -0.25])),
    st.builds(lambda d, lo: {"distribution": d, **({"mean": lo, "std": lo / 10} if d == "normal"
                                                    else {"low": lo, "high": 2 * lo})},
              st.sampled_from(["uniform", "normal", "log-uniform"]), st.floats(0.05, 1.0)))


def base_sweep():
    """8 runs of the fixture config (Filter and Gain in a loop): 2 x 2 grid x 2 samples."""
    return {
        "set": {"simulation.stop": 0.2},
        "grid": {"f.T": [0.2, 0.5], "g.k": {"start": 1, "stop": 2, "step": 1}},
        "random": {"seed": 1, "samples": 2, "f.x0": {"distribution": "uniform", "low": 0.0, "high": 1.0}},
    }


@st.composite
def mutated_sweeps(draw, values=values | plausible, keys=st.sampled_from(KEYS) | st.text(max_size=8), depth=1):
    doc = mutate(draw, base_sweep(), values, keys, depth)
    return to_toml(doc).encode("utf-8", "surrogatepass")


near_valid = mutated_sweeps(values=plausible, keys=st.sampled_from(TARGETS), depth=2)


@st.composite
def built_sweeps(draw):
    doc = draw(st.dictionaries(st.sampled_from(KEYS[:5]), values, max_size=5))
    return to_toml(doc).encode("utf-8", "surrogatepass")


@st.composite
def damaged_bytes(draw):
    data = to_toml(base_sweep()).encode()
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(data)))
        kind = draw(st.sampled_from(["cut", "insert", "insert", "delete"]))
        if kind == "cut":
            data = data[:i]
        elif kind == "insert":
            junk = draw(st.binary(max_size=4) | st.sampled_from(
                [b"\xff", b"\xc3", b"\x00", b"\x1b[2J", b"\r", b"\n[grid]\n", b"=", b'"', b"'''", b"{", b"]",
                 b"\xef\xbb\xbf", b"\xed\xa0\x80", b"9" * 30]))
            data = data[:i] + junk + data[i:]
        else:
            data = data[:i] + data[i + draw(st.integers(1, 20)):]
    return data


documents = st.one_of(near_valid, mutated_sweeps(), near_valid, built_sweeps(), damaged_bytes())


# ---- the property -------------------------------------------------------------------

GENERATE_LIMIT = 20_000  # points beyond this are counted, not built, in the test (MAX_RUNS is the product's cap)


def _files(tmp_path_factory, data):
    d = tmp_path_factory.mktemp("sweep")
    config = d / "system.toml"
    config.write_text(to_toml({**base_config(), "simulation": {"step": 0.1, "stop": 0.2}}), encoding="utf-8")
    sweep = d / "sweep.toml"
    sweep.write_bytes(data)
    return config, sweep


def check_error(err, files, data):
    text = err.text()
    context = f"document:\n{data!r}\nerror: {text}"
    assert "\n" not in text and "\r" not in text, f"more than one line\n{context}"
    where = next((f for f in files if text.startswith(str(f))), None)
    assert where is not None, f"the error does not name the file\n{context}"
    rest = text[len(str(where)):]
    if rest[:1] == ":" and rest[1:2].isdigit():
        line = int(rest[1:].partition(":")[0])
        n_lines = where.read_bytes().count(b"\n") + 1
        assert 1 <= line <= n_lines, f"line {line} is not in the file ({n_lines} lines)\n{context}"
    assert rest.startswith(": ") or rest[:1] == ":", context


def plan_or_explain(config, sweep, data):
    """Returns the spec when the sweep is valid, None when refused in one line."""
    t0 = time.monotonic()
    try:
        spec = load_spec(sweep)
        assert spec.n_runs <= MAX_RUNS
        points = runs(spec) if spec.n_runs <= GENERATE_LIMIT else None
        assert points is None or len(points) == spec.n_runs
        spec = prepare(None if spec.config is not None else config, sweep)[0]
    except CosimError as e:
        check_error(e, (sweep, config, sweep.parent / "system.toml"), data)
        return None
    finally:
        assert time.monotonic() - t0 < 30, f"took {time.monotonic() - t0:.0f} s\n{data!r}"
    return spec


@SETTINGS
@given(data=documents)
def test_generated_sweeps_plan_or_explain(tmp_path_factory, data):
    config, sweep = _files(tmp_path_factory, data)
    event("valid plan" if plan_or_explain(config, sweep, data) else "refused in one line")


RUN_LIMIT_S = 60.0  # a generated stop time may ask for 1e10 steps: such sweeps get a Ctrl-C


def _cosim_sweep(argv):
    return call_captured(sweep_main.main, argv, RUN_LIMIT_S)


def run_or_explain(config, sweep, data):
    rc, out, err = _cosim_sweep([str(config), str(sweep), "--out", str(sweep.parent / "out"), "--workers", "1",
                                 "--no-progress", "--no-plots"])
    context = f"document:\n{data!r}\nexit {rc}\nstdout:\n{out}\nstderr:\n{err}"
    assert "Traceback" not in out + err, context
    if rc in (0, 1):  # 1: the sweep ran, some runs failed or were invalid (rows in the table)
        assert "results in" in out, context
        return rc
    assert rc in (2, 130), context
    message = err.strip()
    assert message.startswith("cosim:") and "\n" not in message, context
    return rc


REAL_RUNS = max(5, EXAMPLES // 250)


@settings(SETTINGS, max_examples=REAL_RUNS)
@given(data=near_valid)
def test_generated_sweeps_run_or_explain(tmp_path_factory, data):
    config, sweep = _files(tmp_path_factory, data)
    try:
        spec = load_spec(sweep)
    except CosimError:
        spec = None
    if spec is not None and spec.n_runs > 8:  # runs are for small sweeps; the plan was judged above
        return
    event(f"cosim sweep exit {run_or_explain(config, sweep, data)}")


def test_the_base_sweep_runs(tmp_path_factory):
    """The generator starts from a sweep that works, so mutations are near it."""
    data = to_toml(base_sweep()).encode()
    tomllib.loads(data.decode())
    config, sweep = _files(tmp_path_factory, data)
    assert plan_or_explain(config, sweep, data).n_runs == 8
    assert run_or_explain(config, sweep, data) == 0


# ---- what the fuzzing found, kept -----------------------------------------------------

@pytest.mark.parametrize("body, words", [
    # a num or a step that would build 10^12 values: refused at once, not built
    ('[grid]\n"f.T" = { start = 0, stop = 1, num = 1000000000000 }\n', "more than 1000000 values"),
    ('[grid]\n"f.T" = { start = 0, stop = 1e12, step = 1e-6 }\n', "more than 1000000 values"),
    # bounds whose difference overflows: OverflowError from floor(inf), nan grid values, numpy's OverflowError
    ('[grid]\n"f.T" = { start = -1e308, stop = 1e308, step = 1 }\n', "more than 1000000 values"),
    ('[grid]\n"f.T" = { start = -1e308, stop = 1e308, num = 3 }\n', "too wide"),
    ('[random]\nseed = 1\nsamples = 2\n"f.T" = { distribution = "uniform", low = -1e308, high = 1e308 }\n',
     "too far apart"),
    # integers past 64 bits: OverflowError in math.isfinite, and in the table's int64 column
    ('[grid]\n"f.T" = { start = 0, stop = 100000000000000000000000, step = 1 }\n', "64-bit"),
    ('[grid]\n"g.k" = [1, 100000000000000000000000]\n', "64-bit"),
])
def test_found_sweeps_are_refused_in_one_line(tmp_path_factory, body, words):
    config, sweep = _files(tmp_path_factory, body.encode())
    with pytest.raises(CosimError) as err:
        prepare(config, sweep)
    assert words in err.value.text()
    check_error(err.value, (sweep,), body)
    assert err.value.text().startswith(f"{sweep}:2: ") or err.value.text().startswith(f"{sweep}:4: ")


def test_a_normal_that_draws_past_the_floats_is_refused(tmp_path_factory):
    body = '[random]\nseed = 1\nsamples = 50\n"f.T" = { distribution = "normal", mean = 1e308, std = 1e308 }\n'
    config, sweep = _files(tmp_path_factory, body.encode())
    with pytest.raises(CosimError) as err:
        runs(load_spec(sweep))
    assert err.value.text().startswith(f"{sweep}:4: ") and "not a finite number" in err.value.text()


def test_a_missing_config_named_by_the_sweep_file_names_its_line(tmp_path_factory):
    """Found at 10,000 examples: config = "deg" was reported as ".../deg: config file not found"."""
    body = '# a sweep\nconfig = "deg"\n[grid]\n"f.T" = [0.2]\n'
    config, sweep = _files(tmp_path_factory, body.encode())
    with pytest.raises(CosimError) as err:
        prepare(None, sweep)
    assert err.value.text().startswith(f"{sweep}:2: the config {sweep.parent / 'deg'} is not a file")


def test_a_config_named_after_a_user_without_a_home_is_reported_missing(tmp_path_factory):
    """Found at 10,000 examples: config = "~0" made pathlib raise RuntimeError (no home
    directory for a user "0") instead of naming the sweep file's line."""
    body = '# a sweep\nconfig = "~0"\n[grid]\n"f.T" = [0.2]\n'
    config, sweep = _files(tmp_path_factory, body.encode())
    with pytest.raises(CosimError) as err:
        prepare(None, sweep)
    assert err.value.text().startswith(f"{sweep}:2: the config {sweep.parent / '~0'} is not a file")


def test_an_fmu_under_a_user_without_a_home_is_reported_missing(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[simulation]\nstep = 0.012\nstop = 0.12\n[components.a]\nfmu = "~0/x.fmu"\n')
    with pytest.raises(CosimError) as err:
        co.check(cfg)
    assert err.value.text().startswith(f"{cfg}:5: FMU file not found: {tmp_path / '~0' / 'x.fmu'}")
