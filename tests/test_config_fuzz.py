"""Property-based tests (Hypothesis) of what a user types: TOML configs and
`--set` values. Whatever the document, `cosim check` (and, for some, `cosim
run`) either succeeds or prints one paragraph that starts with "cosim:" and
exits non-zero; never a traceback. The documents are generated three ways:
a valid config with values replaced, keys dropped or added at any depth;
configs built from the format's own keys with arbitrary values; and text
damaged at the byte level. The test suite runs a few hundred; `make fuzz`
runs VSA_CONFIG_EXAMPLES (10,000). A run still going after RUN_LIMIT_S gets
what a user's Ctrl-C sends; that too must end in one paragraph (exit 130)."""
import math
import os
import string
import tomllib

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from support.cli_call import call_captured

from support.cosim_helpers import built_fmu
from orchestration import cli

EXAMPLES = int(os.environ.get("VSA_CONFIG_EXAMPLES", "300"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=True,
                    suppress_health_check=list(HealthCheck))
KEYS = ["include", "simulation", "components", "connections", "record", "outputs", "metrics",
        "plot", "start", "stop", "step", "algorithm", "realtime", "fmu", "parameters",
        "description", "connect", "gain", "offset", "interval", "variables", "csv", "mat",
        "rmse", "max_abs", "file", "title", "ylabel", "value", "unit", "f", "g", "T", "k", "u",
        "y", "x0", "n_in"]
NAMES = ["f", "g", "f.y", "g.u", "f.u", "g.y", "f.T", "g.k", "simulation.stop",
         "simulation.step", "simulation.algorithm", "simulation.realtime", "f.x0", "g.n_in",
         "nope.x", "f.nope", ".", "", "f.", "..y", "simulation.nope"]


def base_config():
    return {
        "connections": ["f.y -> g.u", "g.y -> f.u"],
        "simulation": {"step": 0.1, "stop": 0.3, "algorithm": "gauss-seidel"},
        "components": {
            "f": {"fmu": str(built_fmu("Filter")), "parameters": {"T": 0.5}},
            "g": {"fmu": str(built_fmu("Gain")), "parameters": {"k": 2.0}},
        },
    }


# ---- TOML text from Python values (tomllib reads only) ------------------------

def _key(k):
    bare = k and all(c in string.ascii_letters + string.digits + "_-" for c in k)
    return k if bare else _string(k)


def _string(s):
    out = []
    for c in s:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04x}")
        elif 0xD800 <= ord(c) <= 0xDFFF:
            out.append("?")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def _value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def to_toml(doc):
    lines = [f"{_key(k)} = {_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"[{_key(k)}]")
            lines += [f"{_key(kk)} = {_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


# ---- strategies -------------------------------------------------------------------

scalars = st.one_of(
    st.integers(min_value=-2**63, max_value=2**63 - 1), st.floats(), st.booleans(),
    st.text(max_size=30), st.sampled_from(["f.y -> g.u", "g.y -> f.u", "gauss-seidel", "jacobi",
                                           "deg", "rad", "N.m", "", "x.fmu", "../x.fmu", "/",
                                           "f.y", "1e999", "-0"]),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1.0, 0.012, 1e9, float("nan"), float("inf")]))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4),
    st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=8), inner, max_size=4)),
    max_leaves=12)


def _paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, prefix + (i,))


def mutate(draw, doc, values, keys, depth=1):
    """Replace, drop or add 1..4 entries of doc at depth >= depth (exactly
    depth when depth > 1); returns doc."""
    for _ in range(draw(st.integers(1, 4))):
        paths = [p for p in _paths(doc) if len(p) >= depth and (depth == 1 or len(p) == depth)]
        if not paths:  # everything dropped already
            break
        path = draw(st.sampled_from(paths))
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        action = draw(st.sampled_from(["replace", "replace", "drop", "add"]))
        if action == "replace":
            parent[path[-1]] = draw(values)
        elif action == "drop" and isinstance(parent, dict):
            del parent[path[-1]]
        elif action == "add" and isinstance(parent, dict):
            parent[draw(keys)] = draw(values)
    return doc


@st.composite
def mutated_configs(draw):
    return to_toml(mutate(draw, base_config(), values, st.sampled_from(KEYS) | st.text(max_size=8)))


@st.composite
def built_configs(draw):
    doc = draw(st.dictionaries(st.sampled_from(KEYS[:8]), values, max_size=6))
    return to_toml(doc)


@st.composite
def damaged_text(draw):
    text = to_toml(base_config())
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(text)))
        kind = draw(st.sampled_from(["cut", "insert", "delete"]))
        if kind == "cut":
            text = text[:i]
        elif kind == "insert":
            text = text[:i] + draw(st.text(alphabet=string.printable + "\x00\ufeff[]=\"'", max_size=6)) + text[i:]
        else:
            text = text[:i] + text[i + draw(st.integers(1, 20)):]
    return text


documents = st.one_of(mutated_configs(), built_configs(), damaged_text())
set_values = st.lists(
    st.builds(lambda t, eq, v: f"{t}{eq}{v}", st.sampled_from(NAMES) | st.text(max_size=10),
              st.sampled_from(["=", "=", "", "=="]),
              st.sampled_from(["1", "0.5", "-1", "nan", "inf", "1e400", "true", "yes", "[1, 2]",
                               '"text"', "{a = 1}", "0.2 s", "3 deg", "jacobi", ""])
              | st.text(max_size=12)),
    max_size=3)


# ---- the property -------------------------------------------------------------------

RUN_LIMIT_S = 3.0  # a generated stop time can ask for 1e10 steps: such runs get a Ctrl-C


def _cosim(argv, limit_s=RUN_LIMIT_S):
    return call_captured(cli.main, argv, limit_s)


def check_outcome(argv, text, limit_s=RUN_LIMIT_S):
    rc, out, err = _cosim(argv, limit_s)
    context = f"config:\n{text}\nargv: {argv[2:]}\nstderr:\n{err}"
    assert "Traceback" not in err + out, context
    assert isinstance(rc, int), context
    if rc == 0:
        assert argv[0] == "run" or ": ok" in out, context
        return rc
    message = err.strip()
    assert message, f"exit {rc} without a message\n{context}"
    assert "\n\n" not in message, f"more than one paragraph\n{context}"
    assert message.startswith("cosim:"), f"the message does not start with 'cosim:'\n{context}"
    return rc


def _write(tmp_path_factory, text):
    d = tmp_path_factory.mktemp("cfg")
    path = d / "system.toml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    return path


@SETTINGS
@given(text=documents, sets=set_values)
def test_generated_configs_check_or_explain(tmp_path_factory, text, sets):
    path = _write(tmp_path_factory, text)
    check_outcome(["check", str(path), *[f"--set={s}" for s in sets]], text)


@settings(SETTINGS, max_examples=max(20, EXAMPLES // 10))
@given(text=st.one_of(mutated_configs(), damaged_text()), sets=set_values)
def test_generated_configs_run_or_explain(tmp_path_factory, text, sets):
    path = _write(tmp_path_factory, text)
    out = path.parent / "out"
    check_outcome(["run", str(path), "--no-progress", "--out", str(out),
                   *[f"--set={s}" for s in sets]], text)


def test_the_base_config_runs(tmp_path_factory):
    """The generator starts from a config that works, so mutations are near it."""
    text = to_toml(base_config())
    tomllib.loads(text)
    path = _write(tmp_path_factory, text)
    assert check_outcome(["check", str(path)], text) == 0
    # the base config's stop time is short and must be reached: no Ctrl-C at RUN_LIMIT_S, which
    # a loaded host can pass before this run's end (exit 130)
    assert check_outcome(["run", str(path), "--no-progress", "--out", str(path.parent / "o")],
                         text, limit_s=120.0) == 0
