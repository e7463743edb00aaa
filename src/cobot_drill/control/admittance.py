"""The paper's admittance V_ref = Y(s) F_int, Y = 1/(m s + b) (eq. 2), along the drilling axis:
H, then Y, then x_ref[k] = x_ref[k-1] + T v_ref[k], for B loops (docs/episodes.md, "The loop")."""

from __future__ import annotations

import dataclasses

import numpy as np

from cobot_drill.config import check_params, param
from cobot_drill.control.filters import DiscreteFilter, admittance_digital, butterworth_digital
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.errors import InputError
from cobot_drill.run.quantities import ADMITTANCE_DAMPING, ADMITTANCE_MASS


@dataclasses.dataclass(frozen=True)
class AdmittancePair:
    """m [kg], b [N*s/m] of Y(s) = 1/(m s + b) (paper eq. 2; ranges: :mod:`~.run.quantities`)."""

    m: float = param(20.0, **ADMITTANCE_MASS.meta)
    b: float = param(900.0, **ADMITTANCE_DAMPING.meta)

    def __post_init__(self) -> None:
        check_params(self)


class AdmittanceController:
    """H then Y then integration for B loops (one pair each), one sample per :meth:`step`."""

    def __init__(
        self, pairs: list[AdmittancePair] | tuple[AdmittancePair, ...], spec: ControllerSpec
    ):
        self.spec = spec
        self.pairs = tuple(pairs)
        fs = spec.admittance_rate_hz
        B = len(self.pairs)
        hb, ha = butterworth_digital(spec.filter_cutoff_hz, fs, spec.filter_order)
        self.H = DiscreteFilter(hb, ha, batch=B)
        yc = [admittance_digital(p.m, p.b, fs, spec.admittance_method) for p in self.pairs]
        self.Y = DiscreteFilter(np.array([c[0] for c in yc]), np.array([c[1] for c in yc]))
        self.dt = spec.dt_s
        self.x_ref = np.zeros(B)
        self.v_ref = np.zeros(B)
        self.F_filt = np.zeros(B)
        self._dt = np.full(B, self.dt)
        self._dx, self._x_next = np.zeros(B), np.zeros(B)
        self._one = B == 1

    def use_buffers(self, F_filt: np.ndarray, v_ref: np.ndarray, x_ref: np.ndarray) -> None:
        """Write the outputs F_filt, v_ref and x_ref into these (B,) arrays from now on (e.g. a
        loop's bus signals); their current values are copied over."""
        for name, buf in (("F_filt", F_filt), ("v_ref", v_ref), ("x_ref", x_ref)):
            if buf.shape != self.x_ref.shape or buf.dtype != self.x_ref.dtype:
                raise InputError(f"{name} buffer of shape {buf.shape}, needs {self.x_ref.shape}")
            buf[...] = getattr(self, name)
        self.F_filt, self.v_ref, self.x_ref = F_filt, v_ref, x_ref

    def reset(self, x0: np.ndarray | float, F0: np.ndarray | float = 0.0) -> None:
        """At rest at ``x0`` [m]; the filter starts settled on ``F0`` [N] (0 after taring)."""
        self.H.reset(F0)
        self.Y.reset(0.0)
        self.x_ref[:] = x0
        self.v_ref[:] = 0.0
        self.F_filt[:] = F0

    def set_pair(self, i: int, pair: AdmittancePair) -> None:
        """Switch loop ``i`` to ``pair`` between two samples, bumplessly: Y's new coefficients act
        on the same history, v continuous (the switched loop :mod:`~.analysis.switching` checks)."""
        spec = self.spec
        num, den = admittance_digital(
            pair.m, pair.b, spec.admittance_rate_hz, spec.admittance_method
        )
        self.Y.set_row(i, num, den, float(self.F_filt[i]), float(self.v_ref[i]))
        pairs = list(self.pairs)
        pairs[i] = pair
        self.pairs = tuple(pairs)

    def step(self, F_int: np.ndarray) -> np.ndarray:
        """Advance one sample with the tared interaction forces ``F_int`` [N] (B,); returns x_ref
        [m] (B,), a buffer the next call overwrites."""
        self.H.step(F_int, out=self.F_filt)
        self.Y.step(self.F_filt, out=self.v_ref)
        if self._one:  # one loop: the same two operations on floats
            xr = self.x_ref
            xr[0] = xr.item(0) + self.v_ref.item(0) * self.dt
            return xr
        np.multiply(self.v_ref, self._dt, self._dx)
        np.add(self.x_ref, self._dx, self._x_next)
        self.x_ref[...] = self._x_next
        return self.x_ref
