"""Loop models behind one interface (poles, stability, lowest stable b): the scalar loop
(:class:`~cobot_drill.analysis.loop.ScalarLoop`) and :class:`ArmLoop` (docs/analysis.md)."""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol

import numpy as np

from cobot_drill.analysis import arm_model as am
from cobot_drill.analysis.loop import Corner, ScalarLoop, first_stable_b
from cobot_drill.analysis.settings import FilterSettings, Sampling
from cobot_drill.analysis.stability import dominant_mode, model_stability_map

__all__ = ["ArmLoop", "LoopModel", "ScalarLoop", "boundary_shift_table", "dominant",
           "model_stability_map"]  # fmt: skip


class LoopModel(Protocol):
    """What a loop model answers (docs/analysis.md)."""

    label: str

    def poles(self, m: float, b: float, corner: Corner, k_eq: float) -> np.ndarray: ...

    def stable(self, m: float, b: float, corner: Corner, k_eq: float) -> bool: ...

    def lowest_stable_b(
        self, m: float, corners: tuple[Corner, ...], k_eq: float
    ) -> float | None: ...


def dominant(model: LoopModel, m: float, b: float, corner: Corner, k_eq: float,
             band_hz: tuple[float, float] = (0.5, 20.0)) -> tuple[float, float]:  # fmt: skip
    """(σ [1/s], f [Hz]) of the model's least damped oscillatory pole in ``band_hz``."""
    return dominant_mode(model.poles(m, b, corner, k_eq), band_hz)


@dataclasses.dataclass(frozen=True, eq=False)
class ArmLoop:
    """The multibody model of the arm, tool and hand in the admittance loop; the hand's share of
    k_eq is min(k_h_max, k_eq) [N/m] (the paper's 401); ``sampling`` None: continuous time."""

    arm: am.ArmModel
    filt: FilterSettings | None = None
    sampling: Sampling | None = None
    k_h_max: float = 401.0
    label: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "_plants", {})

    def _args(self, corner: Corner, k_eq: float) -> tuple:
        """(corner, k_eq, k_h, filt, sampling, the sampled plant) of the arm_model functions; the
        sampled plant of a corner and stiffness cached (independent of (m, b)), continuous: None."""
        k_h = min(self.k_h_max, k_eq)
        key = (corner, float(k_eq))
        cache = self._plants  # type: ignore[attr-defined]
        if self.sampling is not None and key not in cache:
            cache[key] = am.sampled_plant(self.arm, corner, k_eq, k_h, self.sampling)
        return corner, k_eq, k_h, self.filt, self.sampling, cache.get(key)

    def poles(self, m: float, b: float, corner: Corner, k_eq: float) -> np.ndarray:
        return am.poles(self.arm, m, b, *self._args(corner, k_eq))

    def stable(self, m: float, b: float, corner: Corner, k_eq: float) -> bool:
        """Every closed-loop pole in the open left half plane (|z| < 1 sampled)."""
        ev = am.eigenvalues(self.arm, m, b, *self._args(corner, k_eq))
        return bool(np.all(ev.real < 0) if self.sampling is None else np.all(np.abs(ev) < 1))

    def lowest_stable_b(self, m: float, corners: tuple[Corner, ...], k_eq: float) -> float | None:
        """The lowest b [N·s/m] stable at every corner (:func:`first_stable_b`)."""
        return first_stable_b(lambda bv: all(self.stable(m, bv, c, k_eq) for c in corners))

    def stable_grid(self, m: np.ndarray, b: np.ndarray, corner: Corner, k_eq: float) -> np.ndarray:
        """Stability over the grid m × b, bool (n_m, n_b)."""
        return am.stable_grid(self.arm, m, b, *self._args(corner, k_eq))


def boundary_shift_table(
    models: list[LoopModel], masses: tuple[float, ...], corners: tuple[Corner, ...],
    k_eq: float,
) -> list[dict]:  # fmt: skip
    """b_min [N·s/m] at each (m, corner) under each model in turn, and each step's shift."""
    rows = []
    for m in masses:
        for c in corners:
            prev = None
            for model in models:
                bm = model.lowest_stable_b(m, (c,), k_eq)
                bm = math.nan if bm is None else bm
                rows.append({
                    "m_kg": m, "m_eq_kg": c.m_eq, "b_eq_N_s_per_m": c.b_eq, "step": model.label,
                    "b_min_N_s_per_m": bm,
                    "shift_N_s_per_m": math.nan if prev is None else bm - prev,
                })  # fmt: skip
                prev = bm
    return rows
