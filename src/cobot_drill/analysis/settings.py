"""Settings of the LTI analysis from ``scenarios/analysis.toml``; H and the sampled loop are views
of the one controller spec (controller.toml)."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

from cobot_drill.config import (
    Checked,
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
#: Highest controller rate [Hz] at which the sampled χ is validated against a state-space
#: reference (above, the sampled plant's zeros near z = 1 lose accuracy; the JPC runs at 1 kHz):
#: :class:`Sampling` rejects a higher fs_hz.
MAX_SAMPLED_FS_HZ = 2000.0


@dataclasses.dataclass(frozen=True)
class Bounds:
    """Bounds of Z_eq: m_eq = m_h, b_eq = b_h, k_eq = k_h + k_e (paper section "Equivalent
    Impedance": m_h <= 5 kg, b_h <= 41 N*s/m, k_h <= 401 N/m, 401 <= k_eq <= 17000 N/m)."""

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
        """One phrase per bound that m_h [kg], b_h [N*s/m], k_eq [N/m] and k_h [N/m] (if known)
        exceed ("k_eq = 40401 N/m > k_eq_max = 17000 N/m"); empty when inside."""
        units = {"m_h": "kg", "b_h": "N*s/m", "k_h": "N/m", "k_eq": "N/m"}
        out = [
            f"{n} = {v:g} {units[n]} > {n}_max = {getattr(self, n + '_max'):g} {units[n]}"
            for n, v in zip(units, (m_h, b_h, k_h, k_eq), strict=True)
            if v is not None and v > getattr(self, n + "_max")
        ]
        if k_eq < self.k_eq_min:
            out.append(f"k_eq = {k_eq:g} N/m < k_eq_min = {self.k_eq_min:g} N/m")
        return tuple(out)


class BoundsWarning(UserWarning):
    """A value beyond the bounds: allowed, but not covered by the robust-stability analysis."""


def warn_beyond(what: str, phrases: tuple[str, ...], bounds_source: str) -> None:
    """Warn (BoundsWarning) that what exceeds bounds_source by phrases, if any."""
    if phrases:
        warnings.warn(
            f"{what} lies beyond the {bounds_source} ({'; '.join(phrases)}): allowed, but "
            "the robust-stability analysis does not cover it",
            BoundsWarning,
            stacklevel=3,
        )


@dataclasses.dataclass(frozen=True)
class FilterSettings(Checked):
    """The force filter H(s), a Butterworth low pass (paper: 2nd order, 5 Hz); see :meth:`of`."""

    fc_hz: float = param(5.0, lo=0.0, lo_open=True, unit="Hz")
    order: int = param(2, lo=1, hi=10)

    @classmethod
    def of(cls, spec: ControllerSpec | None = None) -> FilterSettings:
        """H of the controller ``spec`` (default ``scenarios/controller.toml``)."""
        spec = spec or load_controller_spec()
        return cls(fc_hz=spec.filter_cutoff_hz, order=spec.filter_order)


@dataclasses.dataclass(frozen=True)
class CostSettings:
    """The cost C = Σ W(f) log10|ΔZ(j2πf)| / Σ W(f) (paper eq. for C) over log-spaced f (paper:
    0.01–30 Hz, ``n_freq`` not given), W a Butterworth (paper: 5 Hz, 5th order)."""

    f_min_hz: float = param(0.01, lo=0.0, lo_open=True, unit="Hz")
    f_max_hz: float = param(30.0, lo=0.0, lo_open=True, unit="Hz")
    n_freq: int = param(200, lo=2, hi=100000)
    weight_fc_hz: float = param(5.0, lo=0.0, lo_open=True, unit="Hz")
    weight_order: int = param(5, lo=1, hi=20)

    def __post_init__(self) -> None:
        check_params(self)
        if self.f_max_hz <= self.f_min_hz:
            raise ConfigError(
                f"f_max_hz = {self.f_max_hz!r} must be > f_min_hz = {self.f_min_hz!r} [Hz]"
            )


@dataclasses.dataclass(frozen=True)
class Sampling:
    """The sampled admittance loop (docs/analysis.md "The sampled loop"); ``delay_samples`` extra
    whole samples, ``sensor_lag_s`` how early before the sample the force is measured (0: at it);
    the rest the controller's."""

    fs_hz: float = param(500.0, lo=0.0, lo_open=True, hi=MAX_SAMPLED_FS_HZ, unit="Hz")
    delay_samples: int = param(0, lo=0, hi=100)
    admittance_method: str = param("backward_euler", choices=ADMITTANCE_METHODS)
    reference_mode: str = param("interpolate", choices=("interpolate", "hold"))
    ticks_per_sample: int = param(2, lo=1, hi=100)
    sensor_lag_s: float = param(0.0, lo=0.0, hi=0.1, unit="s")

    def __post_init__(self) -> None:
        check_params(self)
        if isinstance(self.delay_samples, bool) or not isinstance(self.delay_samples, int):
            raise ConfigError(f"delay_samples must be an integer >= 0, got {self.delay_samples!r}")

    @property
    def dt_s(self) -> float:
        """The sample period [s]."""
        return 1.0 / self.fs_hz

    @classmethod
    def of(
        cls, spec: ControllerSpec | None = None, delay_samples: int = 0, sensor_lag_s: float = 0.0
    ) -> Sampling:
        """The sampled loop of spec (default controller.toml), extra delay and sensor lag."""
        spec = spec or load_controller_spec()
        return cls(
            spec.admittance_rate_hz, delay_samples, spec.admittance_method, spec.reference_mode,
            spec.ticks_per_sample, sensor_lag_s,
        )  # fmt: skip


@dataclasses.dataclass(frozen=True)
class SampledSettings(Checked):
    """``[sampled]``: the extra delay in whole samples (a what-if beyond the controller's own)."""

    delay_samples: int = param(0, lo=0, hi=100)


@dataclasses.dataclass(frozen=True)
class AnalysisConfig:
    """All analysis settings: bounds and cost (``analysis.toml``), the controller spec."""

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
    """The settings of path (default scenarios/analysis.toml) and controller; a missing table takes
    the paper's values. ConfigError: missing file, unknown table or key, wrong type, range."""
    path = path if path is not None else ANALYSIS_FILE
    source, data = toml_source(path), load_toml(path)
    require_tables(data, source=source, allowed=tuple(_TABLES))
    parts = {
        name: from_table(cls, data[name], source=source, section=name)
        for name, cls in _TABLES.items()
        if name in data
    }
    if not isinstance(controller, ControllerSpec):
        controller = load_controller_spec(controller)
    return AnalysisConfig(**parts, controller=controller)
