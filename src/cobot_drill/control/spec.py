"""The one specification of the admittance controller (``scenarios/controller.toml``): rates,
force filter, discretisation, read by the trials, the episodes and the analysis (docs/episodes.md).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from cobot_drill.config import (
    check_params,
    from_table,
    load_toml,
    param,
    require_tables,
    toml_source,
)
from cobot_drill.errors import ConfigError
from cobot_drill.run.quantities import JPC_RATE_HZ  # FRI's joint position controller [Hz]

#: Discretisations of Y = 1/(m s + b).
ADMITTANCE_METHODS = ("backward_euler", "tustin")

#: How the JPC receives the references between two admittance samples.
REFERENCE_MODES = ("interpolate", "hold")

#: Default file (bare name: looked up in ``scenarios/``).
CONTROLLER_FILE = "controller"


@dataclasses.dataclass(frozen=True)
class ControllerSpec:
    """The admittance controller as every experiment and the sampled analysis run it (paper:
    500 Hz, H of order 2 at 5 Hz); the rate must divide the JPC's, the cut-off be below half it."""

    admittance_rate_hz: float = param(500.0, lo=10.0, hi=JPC_RATE_HZ, unit="Hz")  # F/T to IK
    filter_cutoff_hz: float = param(5.0, lo=0.0, lo_open=True, hi=200.0, unit="Hz")  # of H
    filter_order: int = param(2, lo=1, hi=8)
    admittance_method: str = param("backward_euler", choices=ADMITTANCE_METHODS)
    reference_mode: str = param("interpolate", choices=REFERENCE_MODES)

    def __post_init__(self) -> None:
        check_params(self)
        ratio = round(JPC_RATE_HZ / self.admittance_rate_hz)
        if abs(ratio * self.admittance_rate_hz - JPC_RATE_HZ) > 1e-9:
            valid = ", ".join(f"{JPC_RATE_HZ / k:g}" for k in (1, 2, 4, 5, 10, 20))
            raise ConfigError(
                f"admittance_rate_hz = {self.admittance_rate_hz:g} Hz must divide the "
                f"{JPC_RATE_HZ} Hz JPC rate (e.g. {valid} Hz)"
            )
        if self.filter_cutoff_hz >= self.admittance_rate_hz / 2:
            raise ConfigError(
                f"filter_cutoff_hz = {self.filter_cutoff_hz:g} Hz must be below half the "
                f"admittance rate ({self.admittance_rate_hz / 2:g} Hz)"
            )

    @property
    def dt_s(self) -> float:
        """Admittance sample period T [s]."""
        return 1.0 / self.admittance_rate_hz

    @property
    def jpc_dt_s(self) -> float:
        """JPC tick [s]."""
        return 1.0 / JPC_RATE_HZ

    @property
    def ticks_per_sample(self) -> int:
        """JPC ticks per admittance sample."""
        return round(JPC_RATE_HZ / self.admittance_rate_hz)


def load_controller_spec(path: str | Path | None = None) -> ControllerSpec:
    """Read ``[controller]`` of ``scenarios/controller.toml`` (or of ``path``); ConfigError."""
    if path is not None and not isinstance(path, (str, os.PathLike)):
        given = f"{type(path).__name__} {path!r}"[:200]
        raise ConfigError(
            "controller: give the name or path of a controller file, or a ControllerSpec "
            f"(e.g. ControllerSpec(admittance_rate_hz=250.0)), not {given}"
        )
    name = CONTROLLER_FILE if path is None else path
    data = load_toml(name)
    src = toml_source(name)
    require_tables(data, source=src, allowed=("controller",), required=("controller",))
    return from_table(ControllerSpec, data["controller"], source=src, section="controller")
