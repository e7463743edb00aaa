"""Strict TOML configuration: scenario files become frozen dataclasses (:func:`param`: each key's
range and unit) or a ConfigError naming file, key and range."""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

from cobot_drill.errors import ConfigError
from cobot_drill.resources import scenarios_dir

T = TypeVar("T")

#: The arm every command and function uses unless told otherwise (scenarios/robots/<name>.toml).
DEFAULT_ROBOT = "iiwa7"

_MISSING = dataclasses.MISSING


def param(
    default: Any = _MISSING,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A dataclass field with a validated range ``[lo, hi]`` (``lo_open``/``hi_open`` exclude ends),
    applied to every element of a sequence; ``choices`` restricts strings."""
    meta = dict(lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open, unit=unit, choices=choices)
    if isinstance(default, (list, dict)):
        frozen = tuple(default) if isinstance(default, list) else default
        return dataclasses.field(default_factory=lambda: frozen, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def range_text(meta: dict[str, Any]) -> str:
    """Human-readable allowed range of a :func:`param` field."""
    if meta.get("choices"):
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    lo, hi = meta.get("lo"), meta.get("hi")
    left = "(" if meta.get("lo_open") or lo is None else "["  # an unbounded side is open
    right = ")" if meta.get("hi_open") or hi is None else "]"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    return f"{left}{lo_s}, {hi_s}{right}{unit}"


def as_float(value: Any) -> float:
    """``float(value)``; an integer too large for a float is ±inf (outside every range)."""
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def within(value: float, meta: dict[str, Any]) -> bool:
    """Whether ``value`` is finite and inside the range of a :func:`param` field."""
    lo, hi = meta.get("lo"), meta.get("hi")
    return (
        math.isfinite(value)
        and (lo is None or value >= lo)
        and (hi is None or value <= hi)
        and not ((meta.get("lo_open") and value == lo) or (meta.get("hi_open") and value == hi))
    )


def check_range(value: float, meta: dict[str, Any], where: str) -> None:
    """Raise ConfigError if ``value`` is not finite or outside the field's range."""
    if not within(value, meta):
        raise ConfigError(f"{where} = {value!r} is outside the allowed range {range_text(meta)}")


def check_params(obj: Any) -> None:
    """Every :func:`param` range and choice of a dataclass instance (from ``__post_init__``: code
    is held to the ranges of TOML); ConfigError names class, field, value and range."""
    name = type(obj).__name__
    for f in dataclasses.fields(obj):
        meta = dict(f.metadata)
        if not any(meta.get(k) is not None for k in ("lo", "hi", "choices")):
            continue
        value = getattr(obj, f.name)
        seq = isinstance(value, (tuple, list))
        for i, v in enumerate(value if seq else (value,)):
            where = f"{name}.{f.name}" + (f"[{i}]" if seq else "")
            if isinstance(v, bool) or v is None:
                continue
            if isinstance(v, (int, float)):
                check_range(as_float(v), meta, where)
            elif isinstance(v, str) and meta.get("choices") and v not in meta["choices"]:
                raise ConfigError(f"{where} = {v!r} is not {range_text(meta)}")


class Checked:
    """Base of a parameter dataclass: its instances are held to their :func:`param` ranges."""

    def __post_init__(self) -> None:
        check_params(self)


def _convert(value: Any, tp: Any, meta: dict[str, Any], where: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        arg = next(a for a in typing.get_args(tp) if a is not type(None))
        return None if value is None else _convert(value, arg, meta, where)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list):
            raise ConfigError(f"{where} must be an array, got {type(value).__name__} {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            args = (args[0],) * len(value)
        if len(value) != len(args):
            raise ConfigError(f"{where} must have {len(args)} elements, got {len(value)}")
        return tuple(
            _convert(v, a, meta, f"{where}[{i}]")
            for i, (v, a) in enumerate(zip(value, args, strict=True))
        )
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, where)
    if tp is float or tp is int:
        if isinstance(value, bool) or not isinstance(value, (int, float) if tp is float else int):
            kind = "a number" if tp is float else "an integer"
            raise ConfigError(f"{where} must be {kind} {range_text(meta)}, got {value!r}")
        check_range(as_float(value), meta, where)
        return float(value) if tp is float else value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, got {value!r}")
        if meta.get("choices") and value not in meta["choices"]:
            raise ConfigError(f"{where} = {value!r} is not {range_text(meta)}")
        return value
    raise TypeError(f"unsupported configuration type {tp} at {where}")  # pragma: no cover


def _build(cls: type[T], table: dict[str, Any], where: str, complete: bool = False) -> T:
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table, got {type(table).__name__} {table!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(table) - set(fields))
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {unknown[0]!r}; valid keys: {', '.join(sorted(fields))}"
        )
    kwargs = {}
    for name, f in fields.items():
        key_where = f"{where}.{name}"
        if name not in table:
            if f.default is _MISSING and f.default_factory is _MISSING:
                raise ConfigError(f"{key_where} is missing ({range_text(dict(f.metadata))})")
            if complete:  # no silent default for a physical parameter
                raise ConfigError(
                    f"{key_where} is missing: every key of the table is required (give it, "
                    f"{range_text(dict(f.metadata))}; e.g. {name} = {f.default!r})"
                )
            continue
        kwargs[name] = _convert(table[name], hints[name], dict(f.metadata), key_where)
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def from_table(
    cls: type[T], table: dict[str, Any], *, source: str, section: str = "", complete: bool = False
) -> T:
    """``cls`` from a TOML table, every key validated (``complete``: each must be given)."""
    where = f"{source}: [{section}]" if section else f"{source}:"
    return _build(cls, table, where, complete)


def resolve_toml(path: str | Path) -> Path:
    """The file a scenario argument names: ``*.toml`` as given, else NAME.toml: of ``scenarios/``
    (never replaced by a file in the working directory) or else relative to the working directory
    (``my/heavy_human``); an absolute path's own. ConfigError: not a name or path, other suffix."""
    if not isinstance(path, (str, os.PathLike)):
        given = f"{type(path).__name__} {path!r}"[:200]
        raise ConfigError(f"a scenario file is given by its name or path, not {given}")
    p = Path(path)
    if not p.name:
        raise ConfigError(f"a scenario file needs a name or path, not {str(path)!r}")
    if p.suffix == ".toml":
        return p
    if p.suffix:
        raise ConfigError(
            f"{p}: a scenario file ends in .toml (or is named without the suffix), not {p.suffix!r}"
        )
    own = p.with_suffix(".toml")
    if p.is_absolute():
        return own
    packaged = scenarios_dir() / own
    if not packaged.is_file() and own.is_file():
        return own
    return packaged


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file (:func:`resolve_toml`); ConfigError naming the path: missing or invalid."""
    p = resolve_toml(path)
    if not p.is_file():
        raise ConfigError(f"{p}: scenario file not found")
    try:
        with p.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a text file (TOML is UTF-8)") from None


def load_sectioned(cls: type[T], path: str | Path, main: str, nested: tuple[str, ...] = ()) -> T:
    """``cls`` from the table ``[main]``, its fields named in ``nested`` from optional tables of
    those names; unknown tables and keys: ConfigError."""
    data = load_toml(path)
    src = toml_source(path)
    require_tables(data, source=src, allowed=(main, *nested), required=(main,))
    obj = from_table(cls, data[main], source=src, section=main)
    hints = typing.get_type_hints(cls)
    subs = {n: from_table(hints[n], data.get(n, {}), source=src, section=n) for n in nested}
    return dataclasses.replace(obj, **subs)


def defaults_taken(cls: type, path: str | Path, section: str) -> dict[str, Any]:
    """``{name: default}`` of the scalar fields of ``cls`` the file's ``[section]`` leaves out."""
    table = load_toml(path).get(section, {})
    return {
        f.name: f.default
        for f in dataclasses.fields(cls)
        if f.init and f.name not in table and isinstance(f.default, (int, float, str, bool))
    }


def toml_source(path: str | Path) -> str:
    """The file named in error messages for a scenario path or bare name: the resolved path."""
    return str(resolve_toml(path))


def require_tables(
    data: dict[str, Any], *, source: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()
) -> None:
    """Check a file's top-level tables: unknown tables are errors, required ones must exist."""
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ConfigError(
            f"{source}: unknown table {unknown[0]!r}; valid tables: {', '.join(allowed)}"
        )
    for name in required:
        if name not in data:
            raise ConfigError(f"{source}: missing table [{name}]")
