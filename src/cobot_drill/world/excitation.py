"""What excites the drill besides the operator: the spindle ripple F_r = ripple_fraction · thrust
· sin(2π f t + φ), the board's density ρ_rel(d) = exp(σ_ln g(d) − σ_ln²/2) (docs/workpiece.md)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from cobot_drill.config import Checked, param

#: Depth resolution of a density profile [m] (a tenth of the shortest correlation length allowed).
PROFILE_STEP_M = 2e-5


@dataclasses.dataclass(frozen=True)
class SpindleParams(Checked):
    """The drill's spindle (``[spindle]`` of ``scenarios/trial.toml``)."""

    speed_rpm: float = param(1500.0, lo=0.0, hi=6000.0, unit="rpm")
    flutes: int = param(2, lo=1, hi=8)
    ripple_fraction: float = param(0.10, lo=0.0, hi=0.5)

    @property
    def frequency_hz(self) -> float:
        """Tooth-passing frequency [Hz]: rotation rate times flutes."""
        return self.speed_rpm / 60.0 * self.flutes


class DensityProfile:
    """Relative density of the board along a hole: ``values[i]`` (>= 2, finite, > 0) at depth
    ``i * step_m`` [-] (read-only; :meth:`at` interpolates)."""

    __slots__ = ("_list", "_values", "step_m")

    def __init__(self, values: np.ndarray, step_m: float = PROFILE_STEP_M):
        v = np.array(values, dtype=float)
        if v.ndim != 1 or v.size < 2 or not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise ValueError("a density profile needs >= 2 finite positive values")
        if not step_m > 0.0:
            raise ValueError(f"step_m = {step_m!r} must be positive")
        v.flags.writeable = False
        self._values = v
        self._list = v.tolist()  # floats for the 1 kHz lookup
        self.step_m = float(step_m)

    @property
    def values(self) -> np.ndarray:
        return self._values

    @classmethod
    def uniform(cls, depth_m: float) -> DensityProfile:
        """A board of uniform density over ``depth_m``."""
        return cls(np.ones(max(2, math.ceil(depth_m / PROFILE_STEP_M) + 2)))

    @classmethod
    def draw(
        cls, std: float, corr_length_m: float, depth_m: float, rng: np.random.Generator
    ) -> DensityProfile:
        """A profile over ``depth_m`` drawn from ``rng``: relative density σ ``std`` (0: uniform),
        correlation length ℓ ``corr_length_m`` [m] along the depth."""
        if std == 0.0:
            return cls.uniform(depth_m)
        if not (std > 0.0 and corr_length_m > 0.0 and depth_m > 0.0):
            raise ValueError("std, corr_length_m and depth_m must be positive")
        h = PROFILE_STEP_M
        n = math.ceil(depth_m / h) + 2
        # White noise convolved with a Gaussian kernel of width ℓ/√2 has the autocorrelation
        # exp(-Δd²/(2ℓ²)); the kernel is normalised to unit L2 norm, so the result has unit std.
        s = corr_length_m / math.sqrt(2.0)
        half = math.ceil(4 * s / h)
        u = np.arange(-half, half + 1) * h
        k = np.exp(-0.5 * (u / s) ** 2)
        k /= np.sqrt(np.sum(k**2))
        g = np.convolve(rng.standard_normal(n + 2 * half), k, mode="valid")
        sig_ln = math.sqrt(math.log1p(std**2))
        return cls(np.exp(sig_ln * g - 0.5 * sig_ln**2))

    def at(self, depth_m: float) -> float:
        """Relative density at ``depth_m`` (linear interpolation; held beyond the ends)."""
        vals = self._list
        u = depth_m / self.step_m
        if u <= 0.0:
            return vals[0]
        i = int(u)
        if i >= len(vals) - 1:
            return vals[-1]
        f = u - i
        return vals[i] + f * (vals[i + 1] - vals[i])
