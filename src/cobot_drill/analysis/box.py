"""The uncertainty box of Z_eq = (m_eq s² + b_eq s + k_eq)/s (the paper's [0, 5] kg × [0, 41] N·s/m
× [401, 17000] N/m): points, grids, vertices and where a point lies."""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence

import numpy as np

from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.loop import Corner
from cobot_drill.analysis.settings import Bounds

#: Default coarse grid over the box: (m_eq, b_eq, k_eq) points, k_eq log-spaced; the ends of
#: each axis are included, so the grid holds the paper's 8 corners.
BOX_GRID = (2, 2, 5)
_UNITS = ("kg", "N s per m", "N per m")


@dataclasses.dataclass(frozen=True)
class BoxPoint:
    """One equivalent impedance Z_eq = (m_eq s² + b_eq s + k_eq)/s of the box."""

    m_eq_kg: float
    b_eq_N_s_per_m: float
    k_eq_N_per_m: float

    def __post_init__(self) -> None:
        Corner(self.m_eq_kg, self.b_eq_N_s_per_m)  # validates >= 0
        k = self.k_eq_N_per_m
        if isinstance(k, bool) or not (isinstance(k, (int, float)) and math.isfinite(k) and k > 0):
            raise AnalysisError(f"k_eq_N_per_m = {k!r} must be finite and > 0 [N/m]")

    @property
    def corner(self) -> Corner:
        return Corner(float(self.m_eq_kg), float(self.b_eq_N_s_per_m))

    @property
    def k_eq(self) -> float:
        return float(self.k_eq_N_per_m)

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in dataclasses.asdict(self).items()}


@dataclasses.dataclass(frozen=True)
class UncertaintyBox:
    """The box of equivalent impedances (docs/analysis.md); m_eq and b_eq lows default to 0."""

    m_eq_max_kg: float = 5.0
    b_eq_max_N_s_per_m: float = 41.0
    k_eq_min_N_per_m: float = 401.0
    k_eq_max_N_per_m: float = 17000.0
    m_eq_min_kg: float = 0.0
    b_eq_min_N_s_per_m: float = 0.0

    def __post_init__(self) -> None:
        for name, unit, (lo, hi) in zip(("m_eq", "b_eq", "k_eq"), _UNITS, self.ranges, strict=True):
            for v in (lo, hi):
                if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v)):
                    raise AnalysisError(f"box bound of {name} {v!r} must be a finite number")
            if lo < 0 or hi < lo or (name == "k_eq" and lo <= 0):
                raise AnalysisError(
                    f"box {name} range [{lo:g}, {hi:g}] {unit} must satisfy "
                    f"{'0 < ' if name == 'k_eq' else '0 <= '}min <= max"
                )

    @classmethod
    def from_bounds(cls, bounds: Bounds | None = None) -> UncertaintyBox:
        """The paper's box from ``analysis.toml``'s bounds (default: the file's defaults)."""
        b = bounds or Bounds()
        return cls(b.m_h_max, b.b_h_max, b.k_eq_min, b.k_eq_max)

    @property
    def ranges(self) -> tuple[tuple[float, float], ...]:
        """(low, high) of m_eq [kg], b_eq [N·s/m] and k_eq [N/m]."""
        return (
            (self.m_eq_min_kg, self.m_eq_max_kg),
            (self.b_eq_min_N_s_per_m, self.b_eq_max_N_s_per_m),
            (self.k_eq_min_N_per_m, self.k_eq_max_N_per_m),
        )

    def point(self, u: Sequence[float]) -> BoxPoint:
        """The point at normalised coordinates u ∈ [0, 1]³ (k_eq logarithmic), clipped."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        (m0, m1), (b0, b1), (k0, k1) = self.ranges
        return BoxPoint(
            float(m0 + u[0] * (m1 - m0)), float(b0 + u[1] * (b1 - b0)),
            float(k0 * (k1 / k0) ** u[2]),
        )  # fmt: skip

    def coords(self, p: BoxPoint) -> np.ndarray:
        """The normalised coordinates of ``p`` (0 on a degenerate axis)."""
        (m0, m1), (b0, b1), (k0, k1) = self.ranges
        u_m = 0.0 if m1 == m0 else (p.m_eq_kg - m0) / (m1 - m0)
        u_b = 0.0 if b1 == b0 else (p.b_eq_N_s_per_m - b0) / (b1 - b0)
        u_k = 0.0 if k1 == k0 else math.log(p.k_eq_N_per_m / k0) / math.log(k1 / k0)
        return np.array([u_m, u_b, u_k])

    @property
    def free_axes(self) -> tuple[int, ...]:
        """The axes of non-zero width."""
        return tuple(i for i, (lo, hi) in enumerate(self.ranges) if hi > lo)

    def grid(self, n: tuple[int, int, int] = BOX_GRID) -> tuple[BoxPoint, ...]:
        """n[0] × n[1] × n[2] points, each axis' ends included (a degenerate axis: one)."""
        if len(n) != 3 or any(isinstance(x, bool) or not isinstance(x, int) or x < 1 for x in n):
            raise AnalysisError(f"box grid {n!r} must be three integers >= 1")
        free = self.free_axes
        axes = [
            np.linspace(0.0, 1.0, max(k, 2)) if i in free else np.zeros(1) for i, k in enumerate(n)
        ]
        return tuple(self.point(u) for u in itertools.product(*axes))

    def vertices(self) -> tuple[BoxPoint, ...]:
        """The vertices: the paper's 4 corners (m_eq, b_eq) at k_eq_min and at k_eq_max."""
        return self.grid((2, 2, 2))

    def where(self, p: BoxPoint, tol: float = 1e-3) -> str:
        """ "vertex", "edge", "face" or "interior": 0, 1, 2 or 3 of p's free coordinates strictly
        inside their range."""
        u = self.coords(p)
        inside = sum(1 for i in self.free_axes if tol < u[i] < 1.0 - tol)
        return ("vertex", "edge", "face", "interior")[inside]

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in dataclasses.asdict(self).items()}
