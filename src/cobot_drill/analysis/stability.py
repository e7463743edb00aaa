"""Stability maps over the admittance pair (m, b) (paper section "Stability Analysis").

Per corner and k_eq every grid point; b_min(m); the robust region (docs/analysis.md)."""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol

import numpy as np

from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.loop import Corner, LoopTerms, ScalarLoop, check_corners
from cobot_drill.analysis.loop import corners_from_bounds as corners_from_bounds  # re-exported
from cobot_drill.analysis.plant import Plant
from cobot_drill.analysis.settings import FilterSettings, Sampling
from cobot_drill.run.quantities import ADMITTANCE_DAMPING, ADMITTANCE_MASS

#: The largest grid the maps accept: points per axis, m [kg], b [N·s/m] (the scripts cap the
#: points at 500: a 1000 x 1000 transparency map's responses need tens of GB).
MAX_GRID_POINTS = 1000
MAX_M_KG = ADMITTANCE_MASS.hi  # the one range of each quantity (run/quantities.py)
MAX_B_N_S_PER_M = ADMITTANCE_DAMPING.hi


@dataclasses.dataclass(frozen=True)
class MapGrid:
    """A linear grid of m [kg] × b [N*s/m], n >= 2 points each, from min (default max/n: the grid
    covers (0, max]) to max."""

    m_max: float = 60.0
    b_max: float = 1600.0
    n_m: int = 200
    n_b: int = 200
    m_min: float | None = None
    b_min: float | None = None

    def __post_init__(self) -> None:
        for name in ("n_m", "n_b"):
            n = getattr(self, name)
            if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= MAX_GRID_POINTS:
                raise AnalysisError(
                    f"grid {name} = {n!r} must be an integer within [2, {MAX_GRID_POINTS}]"
                )
        for axis, unit, top in (("m", "kg", MAX_M_KG), ("b", "N*s/m", MAX_B_N_S_PER_M)):
            hi = getattr(self, f"{axis}_max")
            lo = getattr(self, f"{axis}_min")
            if isinstance(hi, bool) or not isinstance(hi, (int, float)) or not math.isfinite(hi):
                raise AnalysisError(f"grid {axis}_max = {hi!r} must be a finite number [{unit}]")
            if hi <= 0.0:
                raise AnalysisError(f"grid {axis}_max = {hi!r} must be > 0 [{unit}]")
            if hi > top:
                raise AnalysisError(f"grid {axis}_max = {hi!r} must be <= {top:g} [{unit}]")
            if lo is not None:
                if isinstance(lo, bool) or not isinstance(lo, (int, float)) or not lo > 0.0:
                    raise AnalysisError(f"grid {axis}_min = {lo!r} must be finite and > 0 [{unit}]")
                if lo >= hi:
                    raise AnalysisError(
                        f"grid {axis}_min = {lo!r} must be < {axis}_max = {hi!r} [{unit}] "
                        "(empty or inverted grid)"
                    )

    @property
    def m(self) -> np.ndarray:
        """The m values [kg]."""
        lo = self.m_min if self.m_min is not None else self.m_max / self.n_m
        return np.linspace(lo, self.m_max, self.n_m)

    @property
    def b(self) -> np.ndarray:
        """The b values [N*s/m]."""
        lo = self.b_min if self.b_min is not None else self.b_max / self.n_b
        return np.linspace(lo, self.b_max, self.n_b)


def lowest_stable_on_grid(stable: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per row (m) of ``stable`` (n_m, n_b): the lowest stable b, NaN where none is."""
    any_stable = stable.any(axis=1)
    first = np.argmax(stable, axis=1)
    return np.where(any_stable, b[first], np.nan)


@dataclasses.dataclass(frozen=True)
class CornerMap:
    """One corner: ``stable[i, j]`` at (m[i], b[j]); ``b_min`` [N*s/m] per m, NaN: none."""

    corner: Corner
    stable: np.ndarray
    b_min: np.ndarray


@dataclasses.dataclass(frozen=True)
class StabilityMap:
    """Stability over an (m, b) grid per corner; ``robust``: at every corner, ``robust_b_min`` its
    lowest b per m (NaN: none); ``sampling`` None: continuous time."""

    k_eq: float
    m: np.ndarray
    b: np.ndarray
    corners: tuple[CornerMap, ...]
    robust: np.ndarray
    robust_b_min: np.ndarray
    sampling: Sampling | None = None


class GridModel(Protocol):
    """A loop model that tests a whole (m, b) grid at one corner and stiffness."""

    def stable_grid(
        self, m: np.ndarray, b: np.ndarray, corner: Corner, k_eq: float
    ) -> np.ndarray: ...


def model_stability_map(
    model: GridModel, k_eq: float, grid: MapGrid | None = None,
    corners: tuple[Corner, ...] | None = None,
) -> StabilityMap:  # fmt: skip
    """A loop model's stability map (paper Figures "Stability map ... k_eq = 17000", "k_e = 0");
    default grid 200 × 200 over (0, 60] kg × (0, 1600] N*s/m, default corners the paper's four."""
    grid = grid or MapGrid()
    corners = check_corners(corners)
    maps = []
    robust = np.ones((grid.m.size, grid.b.size), dtype=bool)
    for corner in corners:
        st = model.stable_grid(grid.m, grid.b, corner, k_eq)
        robust &= st
        maps.append(CornerMap(corner=corner, stable=st, b_min=lowest_stable_on_grid(st, grid.b)))
    return StabilityMap(k_eq=float(k_eq), m=grid.m, b=grid.b, corners=tuple(maps), robust=robust,
                        robust_b_min=lowest_stable_on_grid(robust, grid.b),
                        sampling=getattr(model, "sampling", None))  # fmt: skip


def stability_map(
    plant: Plant, k_eq: float, grid: MapGrid | None = None,
    corners: tuple[Corner, ...] | None = None, filt: FilterSettings | None = None,
    sampling: Sampling | None = None, terms: LoopTerms | None = None,
) -> StabilityMap:  # fmt: skip
    """:func:`model_stability_map` of ``ScalarLoop(plant, terms, filt, sampling)`` (public API)."""
    loop = ScalarLoop(plant, terms or LoopTerms(), filt, sampling)
    return model_stability_map(loop, k_eq, grid, corners)


def robustness_map(
    loop: ScalarLoop, k_eq: float, grid: MapGrid | None = None,
    corners: tuple[Corner, ...] | None = None,
) -> np.ndarray:  # fmt: skip
    """The smallest gain margin over the corners [dB], (n_m, n_b) (default grid 60 × 60); NaN:
    not robustly stable."""
    grid = grid or MapGrid(n_m=60, n_b=60)
    mm, bb = np.meshgrid(grid.m, grid.b, indexing="ij")
    return np.min([loop.at(c, k_eq).gain_margin_db(mm, bb) for c in check_corners(corners)], axis=0)


def dominant_mode(
    poles: np.ndarray, band_hz: tuple[float, float] = (0.5, 20.0)
) -> tuple[float, float]:
    """(σ [1/s], f [Hz]) of the least damped oscillatory pole in ``band_hz`` ((nan, nan): none)."""
    f = np.abs(poles.imag) / (2 * np.pi)
    sel = (poles.imag > 0) & (f >= band_hz[0]) & (f <= band_hz[1])
    if not sel.any():
        return math.nan, math.nan
    p = poles[sel][np.argmax(poles[sel].real)]
    return float(p.real), float(p.imag / (2 * np.pi))
