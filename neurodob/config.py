"""Strict loading of frozen dataclasses from YAML, and the one YAML reader.

Every configuration in the project (plant, driver, road, training, sweep) is a tree of frozen
dataclasses deriving from :class:`Checked`. Allowed ranges are metadata on the fields
(:func:`bounded`) and are checked in one place, :func:`check_fields`, from ``Checked.__post_init__``;
cross-field rules live in each class's ``_check``. :func:`from_dict` builds a tree from a mapping
and rejects unknown keys, wrong types and missing keys. Errors name the field by its dotted path
(``tyre.friction``, ``segments[1].length_m``): a class names only its own fields, and each level up
adds its part of the path (:meth:`neurodob.errors.NeurodobError.under`); the file loaders add the
file (:func:`load_config_file`).

YAML (:func:`load_yaml`): safe (plain data only, no tags beyond the core ones), YAML 1.2 core-schema
scalars (``1e3`` is a float; ``yes``/``on`` are strings, not booleans; no sexagesimal numbers or
dates), duplicate keys refused, no merge keys (``<<`` is an ordinary key). Limits checked before
anything is built: file size :data:`MAX_YAML_BYTES`, nesting depth :data:`MAX_YAML_DEPTH`, and the
number of nodes after alias expansion :data:`MAX_YAML_NODES` (so an alias bomb is refused while it
is read, in milliseconds). Bytes must be UTF-8.

Budgets of loaded data (the end of this module), checked before the data is decoded, and the one JSON
reader of loaded files. A file a command reads may declare more than it holds: an ``.npz`` member's header declares its
shape and its zip entry its uncompressed size (a few kB of deflate can declare gigabytes), a
checkpoint is a zip of tensor storages, a JSON text may nest a hundred thousand levels. Each is
checked against a budget *before* anything is decompressed, allocated or parsed, and refused in one
line naming the file and the budget:

=============================  ==============  =========================================
budget                         default         environment variable (value in MiB)
=============================  ==============  =========================================
a dataset's arrays (``.npz``)  1024 MiB        ``NEURODOB_MAX_DATASET_MB``
a checkpoint's data (``.pt``)  512 MiB         ``NEURODOB_MAX_CHECKPOINT_MB``
a road's tables                1024 MiB        ``NEURODOB_MAX_ROAD_MB``
=============================  ==============  =========================================

A road's tables (its 0.1 m grid, the compiled code's packed arrays, the tracker's, and an ISO roughness
field at the peak of its generation) are estimated from the road file alone
(:func:`neurodob.road.geometry.road_table_bytes`: 450 bytes a grid node, 64 a roughness node, an upper
bound of what they cost) and refused before anything is built: a flat road of the 200 km maximum takes
about 860 MiB and is read; one with roughness (66 million roughness nodes, about 4.9 GiB) is refused in one
line. Counts are bounded too: a road has at most 20 000 segments, a sweep at most 100 000 runs.

JSON metadata (a dataset's ``metadata``, a sweep's result lines) is read by :func:`parse_json`, with
the YAML reader's limits: at most :data:`MAX_YAML_BYTES` characters and
:data:`MAX_YAML_DEPTH` levels of nesting, checked before ``json`` recurses.
"""
from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import re
import types
import typing
from pathlib import Path
from typing import Any, Mapping

from neurodob.errors import ConfigError, InputError, show_value
from neurodob.io import check_input, os_cause

PACKAGE_DIR = Path(__file__).resolve().parent   # the installed ``neurodob`` package
DATA_DIR = PACKAGE_DIR / "data"                  # built-in plants, roads, drivers, logs

MAX_YAML_BYTES = 8 << 20         # a config file larger than this is refused unread [bytes]
MAX_YAML_DEPTH = 64              # nesting of sequences and mappings
MAX_YAML_NODES = 2_000_000       # nodes after alias expansion

__all__ = ["PACKAGE_DIR", "DATA_DIR", "MAX_YAML_BYTES", "MAX_YAML_DEPTH", "MAX_YAML_NODES", "Range",
           "Checked", "bounded", "check_fields", "check_range", "from_dict", "load_yaml", "parse_yaml",
           "load_config_file", "to_dict", "resolve_named_file", "read_text_file", "MiB", "DATASET_BUDGET",
           "CHECKPOINT_BUDGET", "budget_bytes", "budget_hint", "parse_json", "json_depth", "MAX_JSON_CHARS",
           "MAX_JSON_DEPTH"]


# ----------------------------------------------------------------------------------------------
# Ranges
# ----------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Range:
    """An allowed interval ``[lo, hi]`` (open ends where asked; None = unbounded). ``lo``/``hi`` may
    name another field of the same dataclass, whose value is then the bound."""

    lo: float | str | None = None
    hi: float | str | None = None
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False

    def check(self, name: str, value, owner=None) -> None:
        """Raise :class:`ConfigError` (field ``name``) unless ``value`` is a finite number in range."""
        lo = getattr(owner, self.lo) if isinstance(self.lo, str) else self.lo
        hi = getattr(owner, self.hi) if isinstance(self.hi, str) else self.hi
        bad = isinstance(value, bool) or not isinstance(value, (int, float))
        if not bad and self.integer and not isinstance(value, int):
            raise ConfigError(f"expected an integer, got {type(value).__name__} {show_value(value)}", field=name)
        if not bad:
            bad = not math.isfinite(value)
        if not bad and lo is not None:
            bad = value <= lo if self.lo_open else value < lo
        if not bad and hi is not None:
            bad = value >= hi if self.hi_open else value > hi
        if bad:
            raise ConfigError(f"is out of range; allowed {self.text(lo, hi)}", field=name, value=value)

    def text(self, lo=None, hi=None) -> str:
        lo = self.lo if lo is None else lo
        hi = self.hi if hi is None else hi
        lo_s = "-inf" if lo is None else (lo if isinstance(lo, str) else f"{lo:g}")
        hi_s = "inf" if hi is None else (hi if isinstance(hi, str) else f"{hi:g}")
        return f"{'(' if self.lo_open else '['}{lo_s}, {hi_s}{')' if self.hi_open else ']'}"


def bounded(default=dataclasses.MISSING, lo=None, hi=None, *, lo_open: bool = False, hi_open: bool = False,
            default_factory=dataclasses.MISSING):
    """A dataclass field whose value (or, for a tuple, every item; None is let through for optional
    fields) must lie in ``[lo, hi]``; checked by :func:`check_fields`."""
    return dataclasses.field(default=default, default_factory=default_factory,
                             metadata={"range": Range(lo, hi, lo_open, hi_open)})


@functools.lru_cache(maxsize=None)
def _ranged_fields(cls: type) -> tuple:
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        rng = f.metadata.get("range")
        if rng is None:
            continue
        tp = hints[f.name]
        origin, args = typing.get_origin(tp), typing.get_args(tp)
        if origin in (tuple, list):
            tp = args[0]
        if typing.get_origin(tp) in (typing.Union, types.UnionType):
            tp = next((a for a in typing.get_args(tp) if a is not type(None)), tp)
        if tp is int:
            rng = dataclasses.replace(rng, integer=True)
        out.append((f.name, rng))
    return tuple(out)


def check_fields(obj) -> None:
    """Check every :func:`bounded` field of dataclass instance ``obj`` (field names relative to it)."""
    for name, rng in _ranged_fields(type(obj)):
        value = getattr(obj, name)
        if value is None:
            continue
        if isinstance(value, (tuple, list)):
            for i, v in enumerate(value):
                if v is not None:
                    rng.check(f"{name}[{i}]", v, obj)
        else:
            rng.check(name, value, obj)


class Checked:
    """Base of the config dataclasses: construction checks the field ranges, then ``_check()``."""

    def __post_init__(self):
        check_fields(self)
        self._check()

    def _check(self) -> None:
        """Cross-field rules (override); raise :class:`ConfigError` naming the field."""


def check_range(name: str, value: float, lo: float | None = None, hi: float | None = None,
                lo_open: bool = False, hi_open: bool = False) -> None:
    """Raise :class:`ConfigError` unless ``lo <= value <= hi`` (open ends where asked) and finite.

    For values that are not dataclass fields (command-line options, function arguments).
    """
    Range(lo, hi, lo_open, hi_open).check(name, value)


# ----------------------------------------------------------------------------------------------
# Mapping -> dataclass
# ----------------------------------------------------------------------------------------------
def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _got(value) -> str:
    return f"got {type(value).__name__} {show_value(value)}"


def _convert(value: Any, tp: Any, path: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        first = None
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, path)
            except ConfigError as exc:  # try the next alternative
                first = first or exc
        raise first or ConfigError(f"invalid value {show_value(value)}", field=path)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(f"expected a mapping, got {type(value).__name__}", field=path)
        return from_dict(tp, value, path)
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"expected a list, {_got(value)}", field=path)
        if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{path}[{i}]") for i, v in enumerate(value))
        if origin is tuple:
            if len(args) != len(value):
                raise ConfigError(f"expected {len(args)} items, got {len(value)}", field=path)
            return tuple(_convert(v, a, f"{path}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
        return [_convert(v, args[0], f"{path}[{i}]") for i, v in enumerate(value)]
    if origin is typing.Literal:
        if not isinstance(value, (str, int, float, bool, type(None))) or value not in args:
            raise ConfigError(f"; allowed one of {', '.join(map(str, args))}", field=path, value=value)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"expected a number, {_got(value)}", field=path)
        if not math.isfinite(value):
            raise ConfigError("; expected a finite number", field=path, value=value)
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"expected an integer, {_got(value)}", field=path)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"expected true or false, got {show_value(value)}", field=path)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"expected a string, {_got(value)}", field=path)
        return value
    if tp is Any:
        return value
    raise ConfigError(f"unsupported field type {_type_name(tp)}", field=path)


@functools.lru_cache(maxsize=None)
def _init_fields(cls: type) -> tuple[dict, dict]:
    """The type hints and the init fields of dataclass ``cls``, once per class (``get_type_hints`` took 1 ms
    a call: a road of 100 000 segments took 100 s to read)."""
    return typing.get_type_hints(cls), {f.name: f for f in dataclasses.fields(cls) if f.init}


def from_dict(cls: type, data: Mapping[str, Any], path: str = "") -> Any:
    """Build dataclass ``cls`` from ``data``; unknown keys, wrong types and missing required keys fail.

    Errors name the field by its dotted path below ``path``.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"expected a mapping, got {type(data).__name__}", field=path or None)
    hints, fields = _init_fields(cls)
    prefix = f"{path}." if path else ""
    for key in data:
        if not isinstance(key, str):
            raise ConfigError(f"keys must be names (strings), got {type(key).__name__} {show_value(key)}",
                              field=path or None)
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"unknown key; allowed keys: {', '.join(sorted(fields))}", field=f"{prefix}{unknown[0]}")
    kwargs = {}
    for name, f in fields.items():
        if name in data:
            kwargs[name] = _convert(data[name], hints[name], f"{prefix}{name}")
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError("missing required key", field=f"{prefix}{name}")
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise exc.under(path) from None


def to_dict(obj: Any) -> Any:
    """Inverse of :func:`from_dict`: plain dicts/lists/scalars (tuples become lists)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    return obj


# ----------------------------------------------------------------------------------------------
# YAML
# ----------------------------------------------------------------------------------------------
_Y12_INT = re.compile(r"[-+]?[0-9]+\Z")
_Y12_OCT = re.compile(r"0o[0-7]+\Z")
_Y12_HEX = re.compile(r"0x[0-9a-fA-F]+\Z")
_Y12_FLOAT = re.compile(r"[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?\Z")
_Y12_INF = re.compile(r"[-+]?\.(inf|Inf|INF)\Z")
_Y12_NAN = re.compile(r"\.(nan|NaN|NAN)\Z")
_NULLS = ("", "~", "null", "Null", "NULL")
_TRUES = ("true", "True", "TRUE")
_FALSES = ("false", "False", "FALSE")
_TAG = "tag:yaml.org,2002:"


class _YamlRefused(Exception):
    def __init__(self, message: str, mark=None):
        super().__init__(message)
        self.mark = mark


def _int(text: str, base: int, mark):
    digits = text.lstrip("+-")
    if len(digits) > 400:
        raise _YamlRefused(f"integer with {len(digits)} digits", mark)
    return int(text if base == 10 else text[2:], base)


def _plain_scalar(text: str, mark):
    """A plain (unquoted) scalar by the YAML 1.2 core schema."""
    if text in _NULLS:
        return None
    if text in _TRUES:
        return True
    if text in _FALSES:
        return False
    if _Y12_INT.match(text):
        return _int(text, 10, mark)
    if _Y12_OCT.match(text):
        return _int(text, 8, mark)
    if _Y12_HEX.match(text):
        return _int(text, 16, mark)
    if _Y12_FLOAT.match(text):
        return float(text)
    if _Y12_INF.match(text):
        return -math.inf if text.startswith("-") else math.inf
    if _Y12_NAN.match(text):
        return math.nan
    return text


def _tagged_scalar(tag: str, text: str, mark):
    if tag in ("!", _TAG + "str"):
        return text
    if tag == _TAG + "null":
        return None
    if tag == _TAG + "bool":
        if text in _TRUES or text in _FALSES:
            return text in _TRUES
    elif tag == _TAG + "int":
        for rx, base in ((_Y12_INT, 10), (_Y12_OCT, 8), (_Y12_HEX, 16)):
            if rx.match(text):
                return _int(text, base, mark)
    elif tag == _TAG + "float":
        value = _plain_scalar(text, mark)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    else:
        raise _YamlRefused(f"tag {show_value(tag)} is not allowed (plain data only)", mark)
    raise _YamlRefused(f"{show_value(text)} is not a valid {tag[len(_TAG):]}", mark)


def _events(text: str):
    import yaml

    try:
        from yaml._yaml import CParser
    except ImportError:  # pragma: no cover - PyYAML without libyaml
        from yaml.parser import Parser
        from yaml.reader import Reader
        from yaml.scanner import Scanner

        class CParser(Reader, Scanner, Parser):
            def __init__(self, stream):
                Reader.__init__(self, stream)
                Scanner.__init__(self)
                Parser.__init__(self)
    parser = CParser(text)
    try:
        while parser.check_event():
            yield parser.get_event()
    finally:
        dispose = getattr(parser, "dispose", None)
        if dispose:
            dispose()
    del yaml


def _build(text: str):
    """Plain Python data from YAML ``text``, built from the event stream with an explicit stack
    (no recursion), counting nodes after alias expansion."""
    import yaml

    stack: list[list] = []      # [container, anchor, size, pending key, key mark, key lines]
    anchors: dict[str, tuple] = {}   # name -> (value, expanded size); open containers have size None
    total = 0
    aliased = [0, 0]            # aliases met, the values they expanded to
    docs = 0
    result = None

    def add(value, size, mark, new=None):
        # ``size``: the nodes under ``value`` (itself included) for its parent's count; ``new``: those not yet
        # counted in ``total`` (a closed list or mapping adds only itself: its items were counted as they came)
        nonlocal total, result
        total += size if new is None else new
        if total > MAX_YAML_NODES:
            how = f", {aliased[1]} of them from {aliased[0]} aliases" if aliased[0] else ""
            raise _YamlRefused(f"more than {MAX_YAML_NODES} nodes (keys, values, lists{how}); a configuration file "
                               f"holds at most {MAX_YAML_NODES} nodes after alias expansion", mark)
        if not stack:
            result = value
            return
        top = stack[-1]
        top[2] += size
        c = top[0]
        if isinstance(c, list):
            c.append(value)
        elif top[3] is _NOKEY:
            if isinstance(value, (list, dict)):
                raise _YamlRefused("a list or mapping as a mapping key is not supported", mark)
            top[3], top[4] = value, mark
        else:
            key = top[3]
            if key in c:
                first = top[5].get(key)
                where = f" (first at line {first + 1})" if first is not None else ""
                raise _YamlRefused(f"duplicate key {show_value(key)}{where}", top[4])
            c[key] = value
            top[5][key] = top[4].line if top[4] is not None else None
            top[3] = _NOKEY

    for ev in _events(text):
        mark = ev.start_mark
        if isinstance(ev, yaml.DocumentStartEvent):
            docs += 1
            if docs > 1:
                raise _YamlRefused("more than one YAML document in the file", mark)
        elif isinstance(ev, yaml.ScalarEvent):
            if ev.tag is None:
                value = _plain_scalar(ev.value, mark) if ev.implicit[0] else ev.value
            else:
                value = _tagged_scalar(ev.tag, ev.value, mark)
            if ev.anchor is not None:
                anchors[ev.anchor] = (value, 1)
            add(value, 1, mark)
        elif isinstance(ev, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            is_seq = isinstance(ev, yaml.SequenceStartEvent)
            if ev.tag not in (None, "!", _TAG + ("seq" if is_seq else "map")):
                raise _YamlRefused(f"tag {show_value(ev.tag)} is not allowed (plain data only)", mark)
            if len(stack) >= MAX_YAML_DEPTH:
                raise _YamlRefused(f"nested deeper than {MAX_YAML_DEPTH} levels", mark)
            container = [] if is_seq else {}
            if ev.anchor is not None:
                anchors[ev.anchor] = (container, None)
            stack.append([container, ev.anchor, 1, _NOKEY, None, {}])
        elif isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            container, anchor, size, *_ = stack.pop()
            if anchor is not None:
                anchors[anchor] = (container, size)
            add(container, size, mark, new=1)
        elif isinstance(ev, yaml.AliasEvent):
            if ev.anchor not in anchors:
                raise _YamlRefused(f"alias *{ev.anchor[:40]} refers to no anchor", mark)
            value, size = anchors[ev.anchor]
            if size is None:
                raise _YamlRefused(f"alias *{ev.anchor[:40]} refers to a list or mapping that contains it", mark)
            aliased[0] += 1
            aliased[1] += size
            add(value, size, mark)
    return result


_NOKEY = object()


def parse_yaml(text: str, source: str = "<string>") -> Any:
    """Plain data from YAML ``text`` (rules in the module docstring); errors name ``source``."""
    import yaml

    try:
        return _build(text)
    except _YamlRefused as exc:
        raise ConfigError(f"{_where(exc.mark)}{exc}", file=source) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or (str(exc).strip().splitlines() or ["unreadable"])[0]
        raise ConfigError(f"invalid YAML {_where(mark, 'at ')}{problem}" if mark is not None
                          else f"invalid YAML: {problem}", file=source) from None


def _where(mark, lead: str = "") -> str:
    return "" if mark is None else f"{lead}line {mark.line + 1}, column {mark.column + 1}: "


def read_text_file(path: str | os.PathLike, kind: str = "", max_bytes: int = MAX_YAML_BYTES,
                   error=ConfigError) -> str:
    """The UTF-8 text of file ``path`` (at most ``max_bytes``, checked before reading); any problem
    (missing, a folder, unreadable, too large, not UTF-8) raises ``error`` naming the file."""
    what = f"{kind} file" if kind else "file"
    p = check_input(path, kind or "", error)
    size = p.stat().st_size
    if size > max_bytes:
        raise error(f"{size} bytes; a {what} may have at most {max_bytes}", file=p)
    try:
        with open(p, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise error(f"cannot read ({os_cause(exc)})", file=p) from None
    if len(data) > max_bytes:
        raise error(f"more than {max_bytes} bytes; a {what} may have at most {max_bytes}", file=p)
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise error("is UTF-16 text; save it as UTF-8", file=p)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})", file=p) from None


def load_yaml(path: str | os.PathLike, kind: str = "") -> Any:
    """Read a YAML file (:func:`read_text_file`, :func:`parse_yaml`); errors name the file."""
    return parse_yaml(read_text_file(path, kind), str(path))


def load_config_file(cls: type, path: str | os.PathLike, kind: str, data: Any = None, prepare=None,
                     empty_hint: str = "") -> Any:
    """A ``cls`` from YAML file ``path`` (or from ``data`` already read from it): an empty file, a
    top level that is not a mapping, and every field error name the file.

    ``prepare(mapping) -> mapping`` may fill defaults (e.g. the name from the file stem) first;
    ``empty_hint`` is added to the message for an empty file.
    """
    if data is None:
        data = load_yaml(path, kind)
    if data is None:
        raise ConfigError(f"empty {kind} file{empty_hint}", file=path)
    if not isinstance(data, Mapping):
        raise ConfigError(f"expected a mapping of {kind} settings at the top level, got {type(data).__name__}",
                          file=path)
    try:
        return from_dict(cls, prepare(dict(data)) if prepare else data)
    except ConfigError as exc:
        raise exc.in_file(path) from None


def resolve_named_file(spec: str, folder: Path, kind: str) -> Path:
    """Map a built-in profile name (``folder/<name>.yaml``) or a path to a file path.

    Raises :class:`ConfigError` listing the built-in names when neither exists.
    """
    spec = str(spec)
    p = Path(spec)
    if p.suffix in (".yaml", ".yml") or os.sep in spec or _is_file(p):
        return check_input(p, kind, ConfigError)
    builtin = folder / f"{spec}.yaml"
    if spec and "\x00" not in spec and _is_file(builtin):
        return builtin
    names = sorted(q.stem for q in folder.glob("*.yaml"))
    raise ConfigError(f"unknown {kind} {show_value(spec)}; built-in {kind}s: {', '.join(names)} "
                      f"(or give a path to a YAML file)")


def _is_file(p: Path) -> bool:
    try:
        return p.is_file()
    except (OSError, ValueError):  # a name too long, a NUL byte, no permission
        return False


# ----------------------------------------------------------------------------------------------
# Budgets of loaded data, and the JSON reader of loaded files (module docstring)
# ----------------------------------------------------------------------------------------------
MiB = 1 << 20
MAX_JSON_CHARS = MAX_YAML_BYTES
MAX_JSON_DEPTH = MAX_YAML_DEPTH

# name -> (default in MiB, environment variable)
DATASET_BUDGET = (1024, "NEURODOB_MAX_DATASET_MB")
CHECKPOINT_BUDGET = (512, "NEURODOB_MAX_CHECKPOINT_MB")


def budget_bytes(budget: tuple[float, str]) -> int:
    """The budget in bytes: its environment variable (MiB, a positive number) or its default.

    A value that is not a positive finite number is one :class:`ConfigError` line naming the variable."""
    default_mb, env = budget
    text = os.environ.get(env)
    if text is None or not text.strip():
        return int(default_mb * MiB)
    try:
        mb = float(text.strip())
    except ValueError:
        mb = math.nan
    if not (math.isfinite(mb) and 0 < mb <= 1 << 30):
        raise ConfigError(f"environment variable {env} = {text.strip()[:40]!r} must be a number of MiB in (0, {1 << 30}]")
    return int(mb * MiB)


def budget_hint(budget: tuple[float, str]) -> str:
    """``'budget 1024 MiB; raise it with NEURODOB_MAX_DATASET_MB'`` for a refusal's message."""
    return f"the budget is {budget_bytes(budget) / MiB:g} MiB (raise it with the environment variable {budget[1]})"


# a JSON string, a bracket, or a quote that opens a string never closed (then the text is not JSON)
_JSON_TOKENS = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]|"', re.S)


def json_depth(text: str, limit: int) -> int:
    """The nesting depth of JSON ``text`` (brackets outside strings), scanned up to ``limit + 1``."""
    depth = deepest = 0
    for m in _JSON_TOKENS.finditer(text):
        tok = m.group()
        if len(tok) > 1:      # a string
            continue
        if tok in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > limit:
                    return deepest
        elif tok in "]}":
            depth -= 1
        else:                 # an unterminated string: json.loads says where
            break
    return deepest


def parse_json(text, where, what: str = "metadata", error=InputError, max_chars: int = MAX_JSON_CHARS,
               max_depth: int = MAX_JSON_DEPTH):
    """``json.loads(text)`` after checking its size and nesting; any failure is one ``error`` line
    naming ``where`` (the file) and ``what``."""
    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise error(f"{what} is not UTF-8 (byte at offset {exc.start})", file=where) from None
    if not isinstance(text, str):
        raise error(f"{what} is not JSON text", file=where)
    if len(text) > max_chars:
        raise error(f"{what} has {len(text)} characters; at most {max_chars} are read", file=where)
    if json_depth(text, max_depth) > max_depth:
        raise error(f"{what} nests deeper than {max_depth} levels; refused unread", file=where)
    try:
        return json.loads(text)
    except (ValueError, TypeError, RecursionError) as exc:
        detail = f" ({exc.msg} at line {exc.lineno} column {exc.colno})" if isinstance(exc, json.JSONDecodeError) else ""
        raise error(f"{what} is not valid JSON{detail}", file=where) from None
