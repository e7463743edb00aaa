"""Settings of the LTI analysis from ``scenarios/analysis.toml`` (``[bounds]``, ``[cost]``,
``[sampled]``); H and the sampled loop are views of the one controller spec (controller.toml).
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

from cobot_drill.config import (
    check_params,
    from_table,
    load_toml,
    param,
    require_tables,
    toml_source,
)
from cobot_drill.control.spec import ADMITTANCE_METHODS, ControllerSpec, load_controller_spec
from cobot_drill.errors import ConfigError

#: Default settings file (bare name: looked up in ``scenarios/``).
ANALYSIS_FILE = "analysis"


@dataclasses.dataclass(frozen=True)
class Bounds:
    """Bounds of the equivalent impedance Z_eq (paper section "Equivalent Impedance").

    m_eq = m_h, b_eq = b_h (the environment is a pure stiffness), k_eq = k_h + k_e.

    Attributes:
        m_h_max: upper bound of the human-arm mass m_h [kg] (paper: 5).
        b_h_max: upper bound of the human-arm damping b_h [N*s/m] (paper: 41).
        k_h_max: upper bound of the human-arm stiffness k_h [N/m] (paper: 401).
        k_eq_min: lower bound of k_eq [N/m] (paper: 401 = k_h_max, i.e. k_e = 0).
        k_eq_max: upper bound of k_eq [N/m] (paper: 17000).
    """

    m_h_max: float = param(5.0, lo=0.0, unit="kg")
    b_h_max: float = param(41.0, lo=0.0, unit="N*s/m")
    k_h_max: float = param(401.0, lo=0.0, unit="N/m")
    k_eq_min: float = param(401.0, lo=0.0, lo_open=True, unit="N/m")
    k_eq_max: float = param(17000.0, lo=0.0, lo_open=True, unit="N/m")

    def __post_init__(self) -> None:
        check_params(self)
        if self.k_eq_max < self.k_eq_min:
            raise ConfigError(
                f"k_eq_max = {self.k_eq_max!r} must be >= k_eq_min = {self.k_eq_min!r} [N/m]"
            )

    def outside(
        self, m_h: float, b_h: float, k_eq: float, k_h: float | None = None
    ) -> tuple[str, ...]:
        """How an operator (m_h [kg], b_h [N*s/m]; its k_h [N/m] if known) and the equivalent
        stiffness k_eq [N/m] lie outside these bounds: one phrase per bound exceeded, e.g.
        ``"k_eq = 40401 N/m > k_eq_max = 17000 N/m"``; empty when inside. (The bounds are the
        operator's: a workpiece's own b_e adds to b_eq = b_h + b_e without leaving them.)"""
        out = []
        checks = [("m_h", m_h, "m_h_max", self.m_h_max, "kg"),
                  ("b_h", b_h, "b_h_max", self.b_h_max, "N*s/m"),
                  ("k_eq", k_eq, "k_eq_max", self.k_eq_max, "N/m")]  # fmt: skip
        if k_h is not None:
            checks.insert(2, ("k_h", k_h, "k_h_max", self.k_h_max, "N/m"))
        for name, value, bound, limit, unit in checks:
            if value > limit:
                out.append(f"{name} = {value:g} {unit} > {bound} = {limit:g} {unit}")
        if k_eq < self.k_eq_min:
            out.append(f"k_eq = {k_eq:g} N/m < k_eq_min = {self.k_eq_min:g} N/m")
        return tuple(out)


class BoundsWarning(UserWarning):
    """A value beyond the bounds of the paper or of the analysis: allowed, but the analysis'
    robust-stability statements do not cover it."""


def warn_beyond(what: str, phrases: tuple[str, ...], bounds_source: str) -> None:
    """Warn (:class:`BoundsWarning`) that ``what`` lies beyond the bounds of ``bounds_source``,
    listing ``phrases`` (:meth:`Bounds.outside`); nothing when ``phrases`` is empty."""
    if phrases:
        warnings.warn(
            f"{what} lies beyond the {bounds_source} ({'; '.join(phrases)}): allowed, but "
            "the robust-stability analysis does not cover it",
            BoundsWarning,
            stacklevel=3,
        )


@dataclasses.dataclass(frozen=True)
class FilterSettings:
    """The force filter H(s): Butterworth low pass (paper: 2nd order, 5 Hz); a view of the
    controller specification (:meth:`of`).

    Attributes:
        fc_hz: cut-off frequency [Hz].
        order: filter order.
    """

    fc_hz: float = param(5.0, lo=0.0, lo_open=True, unit="Hz")
    order: int = param(2, lo=1, hi=10)

    def __post_init__(self) -> None:
        check_params(self)

    @classmethod
    def of(cls, spec: ControllerSpec | None = None) -> FilterSettings:
        """H of the controller ``spec`` (default ``scenarios/controller.toml``)."""
        spec = spec or load_controller_spec()
        return cls(fc_hz=spec.filter_cutoff_hz, order=spec.filter_order)


@dataclasses.dataclass(frozen=True)
class CostSettings:
    """The parasitic-impedance cost C = Σ W(f) log10|ΔZ(j2πf)| / Σ W(f) (paper eq. for C over
    Σ W: a weighted mean, so it does not depend on ``n_freq``).

    Attributes:
        f_min_hz: lowest frequency [Hz] (paper: 0.01).
        f_max_hz: highest frequency [Hz] (paper: 30).
        n_freq: number of log-spaced frequencies (not given in the paper).
        weight_fc_hz: cut-off of the Butterworth weight W [Hz] (paper: 5).
        weight_order: order of the Butterworth weight W (paper: 5).
    """

    f_min_hz: float = param(0.01, lo=0.0, lo_open=True, unit="Hz")
    f_max_hz: float = param(30.0, lo=0.0, lo_open=True, unit="Hz")
    n_freq: int = param(200, lo=2, hi=100000)
    weight_fc_hz: float = param(5.0, lo=0.0, lo_open=True, unit="Hz")
    weight_order: int = param(5, lo=1, hi=20)

    def __post_init__(self) -> None:
        if self.f_max_hz <= self.f_min_hz:
            raise ConfigError(
                f"f_max_hz = {self.f_max_hz!r} must be > f_min_hz = {self.f_min_hz!r} [Hz]"
            )


@dataclasses.dataclass(frozen=True)
class Sampling:
    """The sampled admittance loop (beyond the paper).

    Attributes:
        fs_hz: rate of the admittance controller and force filter [Hz] (paper: 500).
        delay_samples: extra delay in the loop, whole controller samples (>= 0).
        admittance_method: discretisation of Y, ``"backward_euler"`` or ``"tustin"``.
        reference_mode: how the JPC's ticks receive the references between two samples
            (``"interpolate"`` or ``"hold"``, the controller's).
        ticks_per_sample: JPC ticks per sample (the controller's).
        sensor_lag_s: how long before the sample instant the force is measured [s] (the
            simulation: half a millisecond, the physics substep; 0: at the instant).
    """

    fs_hz: float = param(500.0, lo=0.0, lo_open=True, hi=2000.0, unit="Hz")
    delay_samples: int = param(0, lo=0, hi=100)
    admittance_method: str = param("backward_euler", choices=ADMITTANCE_METHODS)
    reference_mode: str = param("interpolate", choices=("interpolate", "hold"))
    ticks_per_sample: int = param(2, lo=1, hi=100)
    sensor_lag_s: float = param(0.0, lo=0.0, hi=0.1, unit="s")

    def __post_init__(self) -> None:
        check_params(self)
        if self.admittance_method not in ADMITTANCE_METHODS:
            raise ConfigError(
                f"admittance_method = {self.admittance_method!r} is not one of "
                + ", ".join(ADMITTANCE_METHODS)
            )
        if isinstance(self.delay_samples, bool) or not isinstance(self.delay_samples, int):
            raise ConfigError(f"delay_samples must be an integer >= 0, got {self.delay_samples!r}")
        if self.delay_samples < 0:
            raise ConfigError(f"delay_samples = {self.delay_samples} must be >= 0")
        if not self.fs_hz > 0.0 or self.fs_hz == float("inf"):
            raise ConfigError(f"fs_hz = {self.fs_hz!r} must be finite and > 0 [Hz]")

    @property
    def dt_s(self) -> float:
        """The sample period [s]."""
        return 1.0 / self.fs_hz

    @classmethod
    def of(
        cls, spec: ControllerSpec | None = None, delay_samples: int = 0, sensor_lag_s: float = 0.0
    ) -> Sampling:
        """The sampled loop of the controller ``spec`` (default ``scenarios/controller.toml``)
        with ``delay_samples`` of extra delay and the force measured ``sensor_lag_s`` early."""
        spec = spec or load_controller_spec()
        return cls(
            spec.admittance_rate_hz, delay_samples, spec.admittance_method, spec.reference_mode,
            spec.ticks_per_sample, sensor_lag_s,
        )  # fmt: skip


@dataclasses.dataclass(frozen=True)
class SampledSettings:
    """``[sampled]``: the sampled loop's extra delay (a what-if beyond the controller's own).

    Attributes:
        delay_samples: extra delay in whole controller samples.
    """

    delay_samples: int = param(0, lo=0, hi=100)

    def __post_init__(self) -> None:
        check_params(self)


@dataclasses.dataclass(frozen=True)
class AnalysisConfig:
    """All analysis settings: the bounds and the cost (``analysis.toml``) and the one controller
    specification (``controller.toml``)."""

    bounds: Bounds = dataclasses.field(default_factory=Bounds)
    cost: CostSettings = dataclasses.field(default_factory=CostSettings)
    sampled: SampledSettings = dataclasses.field(default_factory=SampledSettings)
    controller: ControllerSpec = dataclasses.field(default_factory=load_controller_spec)

    @property
    def filter(self) -> FilterSettings:
        """The controller's force filter H."""
        return FilterSettings.of(self.controller)

    @property
    def discrete(self) -> Sampling:
        """The controller's sampled loop, with the extra delay of ``[sampled]``."""
        return Sampling.of(self.controller, self.sampled.delay_samples)


_TABLES = {"bounds": Bounds, "cost": CostSettings, "sampled": SampledSettings}


def load_analysis_config(
    path: str | Path | None = None, controller: ControllerSpec | str | Path | None = None
) -> AnalysisConfig:
    """Read the analysis settings; missing tables take their defaults (the paper's values).

    Args:
        path: a TOML file; default ``scenarios/analysis.toml``.
        controller: the controller specification, or its file (default
            ``scenarios/controller.toml``).

    Raises:
        ConfigError: missing file, unknown table or key, wrong type, value out of range.
    """
    source = toml_source(path if path is not None else ANALYSIS_FILE)
    data = load_toml(path if path is not None else ANALYSIS_FILE)
    require_tables(data, source=source, allowed=tuple(_TABLES))
    parts = {}
    for name, cls in _TABLES.items():
        if name in data:
            if not isinstance(data[name], dict):
                raise ConfigError(f"{source}: {name} must be a table")
            parts[name] = from_table(cls, data[name], source=source, section=name)
    if not isinstance(controller, ControllerSpec):
        controller = load_controller_spec(controller)
    return AnalysisConfig(**parts, controller=controller)
