"""The paper's admittance parameter sets (Table 1: I, II, III), read from
``scenarios/paper_sets.toml``."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

from cobot_drill.config import from_table, load_toml, param, require_tables, toml_source
from cobot_drill.errors import ConfigError

#: The file holding the paper's Table 1 (bare name: looked up in ``scenarios/``).
SETS_FILE = "paper_sets"


@dataclasses.dataclass(frozen=True)
class AdmittanceSet:
    """A named pair of Y(s) = 1/(m s + b) (e.g. ``"II"``): m [kg], b [N*s/m], finite and > 0."""

    name: str
    m: float
    b: float

    def __post_init__(self) -> None:
        for key in ("m", "b"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"set {self.name!r}: {key} must be a number, got {value!r}")
            if not (math.isfinite(value) and value > 0.0):
                unit = "kg" if key == "m" else "N*s/m"
                raise ConfigError(
                    f"set {self.name!r}: {key} = {value!r} must be finite and > 0 [{unit}]"
                )


@dataclasses.dataclass(frozen=True)
class _SetTable:
    m: float = param(lo=0.0, lo_open=True, unit="kg")
    b: float = param(lo=0.0, lo_open=True, unit="N*s/m")


def load_sets(path: str | Path | None = None) -> dict[str, AdmittanceSet]:
    """The ``[sets.NAME]`` tables of ``path`` (default ``scenarios/paper_sets.toml``) by name, in
    file order; ConfigError: a missing file, unknown tables or keys, a name other than letters,
    digits, _ and -, bad m or b, no set."""
    source = toml_source(path if path is not None else SETS_FILE)
    data = load_toml(path if path is not None else SETS_FILE)
    require_tables(data, source=source, allowed=("sets",), required=("sets",))
    tables = data["sets"]
    if not isinstance(tables, dict) or not tables:
        raise ConfigError(f"{source}: [sets] must hold at least one [sets.NAME] table")
    sets: dict[str, AdmittanceSet] = {}
    for name, table in tables.items():
        if not re.fullmatch(r"[A-Za-z0-9_-]+", name):
            raise ConfigError(
                f"{source}: set name {name!r}: letters, digits, _ and - only (e.g. II)"
            )
        if not isinstance(table, dict):
            raise ConfigError(f"{source}: sets.{name} must be a table with keys m, b")
        row = from_table(_SetTable, table, source=source, section=f"sets.{name}")
        sets[name] = AdmittanceSet(name=name, m=row.m, b=row.b)
    return sets


def get_set(name: str, path: str | Path | None = None) -> AdmittanceSet:
    """One set by name, e.g. ``get_set("II")`` (ConfigError listing the valid names)."""
    sets = load_sets(path)
    if name not in sets:
        raise ConfigError(f"unknown parameter set {name!r}; valid sets: {', '.join(sets)}")
    return sets[name]
