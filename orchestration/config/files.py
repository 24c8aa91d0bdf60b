"""Read a config file with its includes into one merged table, keeping the
file and line of every value so later checks can point at it."""

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..errors import CosimError
from .tomllines import key_lines


# "@configs/NAME.toml" is the project's orchestration/configs/NAME.toml: a config
# anywhere can run or include the shipped scenarios by name.
CONFIGS_PREFIX = "@configs/"
CONFIGS_DIR = Path(__file__).resolve().parents[1] / "configs"


def project_path(path):
    """A config path as a Path, "@configs/..." resolved to the shipped configs, "~" and
    "~user" to home directories."""
    text = str(path)
    if text.startswith(CONFIGS_PREFIX):
        return CONFIGS_DIR / text[len(CONFIGS_PREFIX):]
    return expand_home(Path(path))


def expand_home(p):
    """p with a leading "~" or "~user" expanded; a user without a home (pathlib raises) leaves
    it as written, so the file is then reported missing under the name the user wrote."""
    try:
        return p.expanduser()
    except RuntimeError:
        return p


@dataclass(frozen=True)
class Loc:
    """Where a value came from: a file and line, or e.g. the command line."""

    file: str
    line: int | None = None

    def __str__(self):
        return f"{self.file}:{self.line}" if self.line else str(self.file)


class Located:
    """A merged config table plus the location of each path in it."""

    def __init__(self, data, locs, default):
        self.data = data
        self.locs = locs  # {path tuple: Loc}
        self.default = default  # Loc used when nothing better is known

    def loc(self, *path):
        path = tuple(path)
        while path:
            if path in self.locs:
                return self.locs[path]
            path = path[:-1]
        return self.default


def _syntax_error(path, err):
    m = re.search(r"\(at line (\d+), column (\d+)\)", str(err))
    what = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(err))
    if m:
        return CosimError(f"{path}:{m.group(1)}", f"TOML syntax error at column {m.group(2)}: {what}",
                          "fix the TOML syntax on that line")
    return CosimError(str(path), f"TOML syntax error: {what}", "fix the TOML syntax")


def read_toml(path, kind):
    """(data, text) of a TOML file; kind ("config", "sweep") names it in the errors, which
    give the file (and the line of a syntax error) and what to do."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CosimError(str(path), f"{kind} file not found", "check the path") from None
    except (OSError, UnicodeDecodeError) as e:
        raise CosimError(str(path), f"cannot read {kind} file: {e}", "check the file") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as e:
        raise _syntax_error(path, e) from None


def _read_one(path):
    data, text = read_toml(path, "config")
    lines = key_lines(text)
    locs = {p: Loc(str(path), n) for p, n in lines.items()}
    return data, locs


def _absolute(text, base_dir):
    p = expand_home(Path(text))
    return str(p if p.is_absolute() else (base_dir / p))


def _absolute_fmu_paths(data, base_dir):
    """FMU paths (of components and of [swap]) are relative to the file that names them: fix that now."""
    comps = data.get("components")
    for comp in comps.values() if isinstance(comps, dict) else ():
        if isinstance(comp, dict) and isinstance(comp.get("fmu"), str):
            comp["fmu"] = _absolute(comp["fmu"], base_dir)
    swaps = data.get("swap")
    for comp, fmu in swaps.items() if isinstance(swaps, dict) else ():
        if isinstance(fmu, str):
            swaps[comp] = _absolute(fmu, base_dir)


def _prefixed(locs, prefix):
    n = len(prefix)
    return {p: l for p, l in locs.items() if p[:n] == prefix}


def _merge(base, over, path=()):
    """Deep-merge Located over into Located base (tables merge, the rest replaces)."""
    for key, value in _at(over.data, path).items():
        p = path + (key,)
        target = _at(base.data, path)
        if isinstance(value, dict) and isinstance(target.get(key), dict):
            base.locs.update({p: over.locs[p]} if p in over.locs else {})
            _merge(base, over, p)
            continue
        for old in _prefixed(base.locs, p):
            del base.locs[old]
        target[key] = value
        base.locs.update(_prefixed(over.locs, p))


def _at(data, path):
    for k in path:
        data = data[k]
    return data


def _merge_connections(merged, own):
    """Connections are keyed by their destination: an including file's
    connection into an input replaces the included one."""
    by_dst = {c.dst_name: c for c in merged}
    seen = {}
    for c in own:
        if c.dst_name in seen:
            first = seen[c.dst_name]
            raise CosimError(str(c.loc), f"second connection into input '{c.dst_name}' (the first is at {first.loc})",
                             "an input takes exactly one source: remove one of the two")
        seen[c.dst_name] = c
        by_dst[c.dst_name] = c
    return list(by_dst.values())


def load_located(path, parse_connections, _stack=()):
    """Read path and its includes; returns (Located, connections).

    parse_connections(located) turns that file's `connections` entries into
    objects with .dst_name and .loc; it is given by the schema module."""
    path = Path(path).resolve() if _stack else Path(path)
    key = Path(path).resolve()
    if key in _stack:
        chain = " -> ".join(str(p) for p in _stack + (key,))
        raise CosimError(str(path), f"include cycle: {chain}", "remove one of these includes")
    data, locs = _read_one(path)
    _absolute_fmu_paths(data, key.parent)
    own = Located(data, locs, Loc(str(path)))

    includes = data.pop("include", [])
    inc_loc = own.loc("include")
    if isinstance(includes, str):
        includes = [includes]
    if not isinstance(includes, list) or not all(isinstance(i, str) for i in includes):
        raise CosimError(str(inc_loc), "'include' must be a file name or a list of file names",
                         'write include = "base.toml" or include = ["a.toml", "b.toml"]')

    merged = Located({}, {}, own.default)
    connections = []
    for n, inc in enumerate(includes):
        inc_path = project_path(inc)
        inc_path = inc_path if inc_path.is_absolute() else key.parent / inc
        if not inc_path.is_file():
            where = own.locs.get(("include", n), inc_loc)
            raise CosimError(str(where), f"included file not found: {inc_path}", "check the include path")
        sub, sub_conns = load_located(inc_path, parse_connections, _stack + (key,))
        _merge(merged, sub)
        connections = _merge_connections(connections, sub_conns)
        merged.default = own.default

    own_conns = parse_connections(own)
    own.data.pop("connections", None)
    for p in _prefixed(own.locs, ("connections",)):
        del own.locs[p]
    _merge(merged, own)
    connections = _merge_connections(connections, own_conns)
    return merged, connections

