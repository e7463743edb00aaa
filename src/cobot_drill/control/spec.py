"""The one specification of the admittance controller (``scenarios/controller.toml``): rates,
force filter, discretisation and the task frame (each axis admittance-controlled or held), read by
the trials, the episodes and the analysis (docs/episodes.md)."""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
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

#: Per task axis: V_ref = Y F_int along it ("admittance") or no motion along it ("held", stiff).
AXIS_MODES = ("admittance", "held")

#: The base frame's axes, the default task frame (rows).
BASE_AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

#: How far the task axes may be from orthonormal (rows of R Rᵀ − I) [-].
ORTHONORMAL_TOL = 1e-6

Vector3 = tuple[float, float, float]

#: Default file (bare name: looked up in ``scenarios/``).
CONTROLLER_FILE = "controller"


@dataclasses.dataclass(frozen=True)
class ControllerSpec:
    """The admittance controller as every experiment and the sampled analysis run it (paper:
    500 Hz, H of order 2 at 5 Hz); the rate must divide the JPC's, the cut-off be below half it.
    ``task_axes``: the task frame's axes (rows, unit vectors in the base frame), ``axis_modes``
    per axis (the drilling task: x admittance-controlled, y and z held)."""

    admittance_rate_hz: float = param(500.0, lo=10.0, hi=JPC_RATE_HZ, unit="Hz")  # F/T to IK
    filter_cutoff_hz: float = param(5.0, lo=0.0, lo_open=True, hi=200.0, unit="Hz")  # of H
    filter_order: int = param(2, lo=1, hi=8)
    admittance_method: str = param("backward_euler", choices=ADMITTANCE_METHODS)
    reference_mode: str = param("interpolate", choices=REFERENCE_MODES)
    task_axes: tuple[Vector3, Vector3, Vector3] = param(list(BASE_AXES))
    axis_modes: tuple[str, str, str] = param(["admittance", "held", "held"], choices=AXIS_MODES)

    def __post_init__(self) -> None:
        check_params(self)
        axes = self.task_axes
        if len(axes) != 3 or any(len(a) != 3 for a in axes):
            raise ConfigError(f"task_axes = {axes!r} must be 3 rows of 3 numbers (unit vectors)")
        if not all(math.isfinite(x) for a in axes for x in a):
            raise ConfigError(f"task_axes = {axes!r} must be finite")
        dev = max(abs(_dot(a, b) - float(i == j)) for i, a in enumerate(axes)
                  for j, b in enumerate(axes))  # fmt: skip
        if dev > ORTHONORMAL_TOL:
            raise ConfigError(
                f"task_axes must be orthonormal rows (R Rᵀ = I within {ORTHONORMAL_TOL:g}; off by "
                f"{dev:.3g}), e.g. {[list(a) for a in BASE_AXES]}"
            )
        if len(self.axis_modes) != 3:
            raise ConfigError(f"axis_modes = {self.axis_modes!r} must name 3 axes ({AXIS_MODES})")
        if "admittance" not in self.axis_modes:
            raise ConfigError(
                f"axis_modes = {list(self.axis_modes)}: at least one axis must be 'admittance'"
            )
        object.__setattr__(self, "task_axes", tuple(tuple(float(x) for x in a) for a in axes))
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
    def free_axes(self) -> tuple[int, ...]:
        """The admittance-controlled task axes (indices into ``task_axes``), in order."""
        return tuple(i for i, m in enumerate(self.axis_modes) if m == "admittance")

    @property
    def directions(self) -> tuple[Vector3, ...]:
        """The free axes' unit vectors in the base frame, (r, 3); row 0 the primary axis (the
        scalar signals F_int, x, v, x_ref of the loop are along it)."""
        return tuple(self.task_axes[i] for i in self.free_axes)

    @property
    def base_axis(self) -> int | None:
        """The base axis the primary direction is (None: oblique, or more than one free axis)."""
        d = self.directions
        if len(d) != 1 or sorted(d[0]) != [0.0, 0.0, 1.0]:
            return None
        return d[0].index(1.0)

    def along(self, direction: Sequence[float]) -> ControllerSpec:
        """This specification admittance-controlled along the unit ``direction`` (base frame)
        only, the orthogonal plane held (task axes: :func:`frame_along`)."""
        return dataclasses.replace(
            self, task_axes=frame_along(direction), axis_modes=("admittance", "held", "held")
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


def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    return sum(x * y for x, y in zip(a, b, strict=True))


def _cross(a: Sequence[float], b: Sequence[float]) -> Vector3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _unit(a: Sequence[float], what: str = "direction") -> Vector3:
    n = math.sqrt(_dot(a, a)) if len(a) == 3 and all(math.isfinite(x) for x in a) else 0.0
    if not n > 0:
        raise ConfigError(f"{what} {tuple(a)!r} must be a finite non-zero 3-vector")
    return (a[0] / n, a[1] / n, a[2] / n)


def frame_along(direction: Sequence[float]) -> tuple[Vector3, Vector3, Vector3]:
    """Right-handed task axes (rows) whose first is the unit ``direction``: a base axis gives the
    base frame's axes, cyclically; else u, t = u × e_k / |·| (e_k: u's smallest component),
    u × t."""
    u = _unit(direction)
    if sorted(u) == [0.0, 0.0, 1.0]:
        k = u.index(1.0)
        return tuple(BASE_AXES[(k + i) % 3] for i in range(3))  # type: ignore[return-value]
    k = min(range(3), key=lambda i: abs(u[i]))
    t = _unit(_cross(u, BASE_AXES[k]))
    return (u, t, _cross(u, t))


def direction_of(name: str) -> Vector3:
    """The unit vector of a direction named by its base axes, e.g. ``"y"``, ``"xz"``, ``"xyz"``
    (their normalised sum)."""
    if not name or set(name) - set("xyz") or len(set(name)) != len(name):
        raise ConfigError(
            f"direction {name!r}: name it by distinct base axes, e.g. x, y, z, xz, xyz"
        )
    return _unit([float(a in name) for a in "xyz"])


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
