"""Transparency (paper section "Transparency"): |ΔZ(jω)| = 1/|G Y H| (eq. delZSimple) and the cost C
(eq. parasiticcost) as a weighted mean over frequency. docs/analysis.md."""

from __future__ import annotations

import dataclasses

import numpy as np

from cobot_drill import lti
from cobot_drill.analysis.loop import butterworth_analog, check_pair
from cobot_drill.analysis.plant import Plant
from cobot_drill.analysis.settings import CostSettings, FilterSettings
from cobot_drill.analysis.stability import MapGrid, StabilityMap


def cost_frequencies_hz(cost: CostSettings | None = None) -> np.ndarray:
    """The log-spaced frequencies of the cost [Hz] (paper: 0.01 to 30 Hz)."""
    cost = cost or CostSettings()
    return np.logspace(np.log10(cost.f_min_hz), np.log10(cost.f_max_hz), cost.n_freq)


def cost_weights(f_hz: np.ndarray, cost: CostSettings | None = None) -> np.ndarray:
    """W(f) = |B(j2πf)|, B a Butterworth low pass (paper: 5th order at 5 Hz)."""
    cost = cost or CostSettings()
    num, den = butterworth_analog(cost.weight_fc_hz, cost.weight_order)
    return np.abs(lti.freqresp(lti.tf(num, den), f_hz))


def parasitic_impedance(
    plant: Plant,
    m: np.ndarray | float,
    b: np.ndarray | float,
    f_hz: np.ndarray,
    filt: FilterSettings | None = None,
) -> np.ndarray:
    """|ΔZ(j2πf)| = 1/|G Y H| [N*s/m] (paper eq. delZSimple), shape broadcast(m, b) + (n_f,)."""
    m, b = check_pair(m, b)
    filt = filt or FilterSettings.of()
    h = lti.tf(*butterworth_analog(filt.fc_hz, filt.order))
    gh = plant.freqresp(f_hz) * lti.freqresp(h, f_hz)
    y_inv = lti.polynomial((m[..., None], b[..., None]), f_hz)  # 1/Y = m s + b
    return np.abs(y_inv) / np.abs(gh)


def parasitic_cost(
    plant: Plant,
    m: np.ndarray | float,
    b: np.ndarray | float,
    cost: CostSettings | None = None,
    filt: FilterSettings | None = None,
) -> np.ndarray:
    """C = Σ W log10|ΔZ| / Σ W [log10(N*s/m)] (paper eq. parasiticcost), broadcast(m, b)."""
    f = cost_frequencies_hz(cost)
    wts = cost_weights(f, cost)
    return np.log10(parasitic_impedance(plant, m, b, f, filt)) @ (wts / wts.sum())


@dataclasses.dataclass(frozen=True)
class TransparencyMap:
    """Cost C (n_m, n_b) over an (m, b) grid (paper Figure "Parasitic impedance cost map"), and
    ``allowable``: C where robustly stable at ``k_eq``, NaN elsewhere."""

    m: np.ndarray
    b: np.ndarray
    cost: np.ndarray
    allowable: np.ndarray
    k_eq: float


def transparency_map(
    plant: Plant,
    stability: StabilityMap,
    cost: CostSettings | None = None,
    filt: FilterSettings | None = None,
) -> TransparencyMap:
    """The cost map on the grid of ``stability``, and the allowable map (cost where robust)."""
    mm, bb = np.meshgrid(stability.m, stability.b, indexing="ij")
    c = parasitic_cost(plant, mm, bb, cost, filt)
    allowable = np.where(stability.robust, c, np.nan)
    return TransparencyMap(stability.m, stability.b, c, allowable, stability.k_eq)


def cost_map(
    plant: Plant,
    grid: MapGrid | None = None,
    cost: CostSettings | None = None,
    filt: FilterSettings | None = None,
) -> np.ndarray:
    """The cost C on a grid alone (independent of k_eq and the corners), (n_m, n_b)."""
    grid = grid or MapGrid()
    mm, bb = np.meshgrid(grid.m, grid.b, indexing="ij")
    return parasitic_cost(plant, mm, bb, cost, filt)
