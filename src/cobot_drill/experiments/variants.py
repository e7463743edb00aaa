"""Operator variants (``scenarios/operator_variants.toml``): named changes of ``human.toml`` and
``trial.toml``, applied on the caller's defaults and validated strictly (docs/operator.md)."""

from __future__ import annotations

import dataclasses
import typing
from typing import Any

from cobot_drill.config import load_toml, toml_source
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.trial import TrialConfig
from cobot_drill.world.human import HumanParams

_KEYS = ("description", "source", "human", "trial")


@dataclasses.dataclass(frozen=True)
class OperatorVariant:
    """One variant: overrides of the operator's and the trial's scalar parameters."""

    name: str
    description: str
    source: str = ""
    human: tuple[tuple[str, Any], ...] = ()
    trial: tuple[tuple[str, Any], ...] = ()

    def apply(self, human: HumanParams, trial: TrialConfig) -> tuple[HumanParams, TrialConfig]:
        """``(human, trial)`` with this variant's overrides (ranges checked by the classes)."""
        return dataclasses.replace(human, **dict(self.human)), dataclasses.replace(
            trial, **dict(self.trial)
        )


def _overrides(cls: type, table: Any, where: str) -> tuple[tuple[str, Any], ...]:
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be an inline table of {cls.__name__} keys")
    hints = typing.get_type_hints(cls)
    scalar = {f.name for f in dataclasses.fields(cls) if hints[f.name] in (float, int, str, bool)}
    out = []
    for key, value in table.items():
        if key not in scalar:
            raise ConfigError(f"{where}: unknown key {key!r}; valid: {', '.join(sorted(scalar))}")
        tp = hints[key]
        if tp is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, tp) or (tp is not bool and isinstance(value, bool)):
            raise ConfigError(f"{where}.{key} = {value!r} must be of type {tp.__name__}")
        out.append((key, value))
    return tuple(out)


def load_variants(
    path: str = "operator_variants",
    human: HumanParams | None = None,
    trial: TrialConfig | None = None,
) -> tuple[OperatorVariant, ...]:
    """The variants of ``scenarios/<path>.toml``, in file order, each checked by applying it to
    ``human`` and ``trial`` (default: the dataclasses' defaults); ConfigError naming the file,
    the variant and the key."""
    data = load_toml(path)
    src = toml_source(path)
    if not data:
        raise ConfigError(f"{src}: no variants")
    human = human or HumanParams()
    trial = trial or TrialConfig()
    out = []
    for name, table in data.items():
        where = f"{src}: [{name}]"
        if not isinstance(table, dict):
            raise ConfigError(f"{where} must be a table")
        unknown = sorted(set(table) - set(_KEYS))
        if unknown:
            raise ConfigError(f"{where}: unknown key {unknown[0]!r}; valid: {', '.join(_KEYS)}")
        if not isinstance(table.get("description"), str) or not table["description"]:
            raise ConfigError(f"{where}: a variant needs a description")
        v = OperatorVariant(
            name=name,
            description=table["description"],
            source=str(table.get("source", "")),
            human=_overrides(HumanParams, table.get("human", {}), f"{where}.human"),
            trial=_overrides(TrialConfig, table.get("trial", {}), f"{where}.trial"),
        )
        try:
            v.apply(human, trial)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None
        out.append(v)
    return tuple(out)
