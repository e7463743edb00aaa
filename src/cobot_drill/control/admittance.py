"""The paper's admittance V_ref = Y(s) F_int, Y = 1/(m s + b) (eq. 2), on each admittance-controlled
axis of the task frame, Y = (M s + B)⁻¹ with M, B 3×3: H, then Y, then x_ref[k] = x_ref[k-1] +
T v_ref[k], for B loops (docs/episodes.md, "The loop"); one axis is the paper's drilling task."""

from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Sequence

import numpy as np
import scipy.linalg

from cobot_drill.config import Checked, param
from cobot_drill.control.filters import DiscreteFilter, admittance_digital, butterworth_digital
from cobot_drill.control.spec import ControllerSpec, Vector3
from cobot_drill.errors import InputError
from cobot_drill.run.kernels import kernel
from cobot_drill.run.quantities import ADMITTANCE_DAMPING, ADMITTANCE_MASS


@dataclasses.dataclass(frozen=True)
class AdmittancePair(Checked):
    """m [kg], b [N*s/m] of Y(s) = 1/(m s + b) (paper eq. 2; ranges: :mod:`~.run.quantities`)."""

    m: float = param(20.0, **ADMITTANCE_MASS.meta)
    b: float = param(900.0, **ADMITTANCE_DAMPING.meta)


Matrix3 = tuple[Vector3, Vector3, Vector3]


@dataclasses.dataclass(frozen=True)
class CartesianPair:
    """M [kg], B [N*s/m] of V_ref = (M s + B)⁻¹ F_int in the task frame (3×3, symmetric; their
    block on the admittance-controlled axes positive definite; the held axes' entries unused)."""

    M: Matrix3
    B: Matrix3

    def __post_init__(self) -> None:
        for name in ("M", "B"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (3, 3) or not np.all(np.isfinite(a)) or not np.allclose(a, a.T):
                raise InputError(f"CartesianPair.{name} must be a finite symmetric 3×3")
            object.__setattr__(self, name, tuple(tuple(float(x) for x in r) for r in a))

    @classmethod
    def diagonal(cls, m: Sequence[float], b: Sequence[float]) -> CartesianPair:
        """M = diag(m) [kg], B = diag(b) [N*s/m] (per task axis)."""
        return cls(np.diag(np.asarray(m, float)), np.diag(np.asarray(b, float)))  # type: ignore[arg-type]


def free_modes(M: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(W (r, r), m_i, b_i) with (M s + B)⁻¹ = W diag(1/(m_i s + b_i)) Wᵀ: diagonal M, B their
    diagonals (W = I); else the generalised eigenvectors of (B, M) (Wᵀ M W = I, m_i = 1)."""
    M, B = np.asarray(M, dtype=float), np.asarray(B, dtype=float)
    for name, a in (("M", M), ("B", B)):
        if not (np.allclose(a, a.T) and np.all(np.linalg.eigvalsh(a) > 0)):
            raise InputError(f"{name} on the admittance-controlled axes must be symmetric "
                             f"positive definite, got {a.tolist()}")  # fmt: skip
    if not (np.count_nonzero(M - np.diag(np.diag(M))) or np.count_nonzero(B - np.diag(np.diag(B)))):
        return np.eye(M.shape[0]), np.diag(M).copy(), np.diag(B).copy()
    lam, W = scipy.linalg.eigh(B, M)
    return W, np.ones(M.shape[0]), lam


class AdmittanceController:
    """H then Y then integration for B loops on the r admittance-controlled task axes of
    ``spec`` (rows loop-major, B·r), one sample per :meth:`step`; per loop an
    :class:`AdmittancePair` (m, b on every free axis) or a :class:`CartesianPair` (M, B)."""

    def __init__(
        self,
        pairs: Sequence[AdmittancePair | CartesianPair],
        spec: ControllerSpec,
    ):
        self.spec = spec
        self.pairs = tuple(pairs)
        fs = spec.admittance_rate_hz
        self.free = spec.free_axes
        r = self.r = len(self.free)
        self.loops = len(self.pairs)
        B = self.loops * r  # rows
        hb, ha = butterworth_digital(spec.filter_cutoff_hz, fs, spec.filter_order)
        self.H = DiscreteFilter(hb, ha, batch=B)
        modes = [self._modes(p) for p in self.pairs]
        yc = [admittance_digital(m, b, fs, spec.admittance_method)
              for _, ms, bs in modes for m, b in zip(ms, bs, strict=True)]  # fmt: skip
        self.Y = DiscreteFilter(np.array([c[0] for c in yc]), np.array([c[1] for c in yc]))
        # the modal transforms, (loops, r, r); None: every loop's M, B diagonal (Y per axis)
        self._W = None if all(w is None for w, _, _ in modes) else np.array(
            [np.eye(r) if w is None else w for w, _, _ in modes])  # fmt: skip
        self.dt = spec.dt_s
        self.x_ref = np.zeros(B)
        self.v_ref = np.zeros(B)
        self.F_filt = np.zeros(B)
        self._f_modal, self._v_modal = np.zeros(B), np.zeros(B)

    def _modes(self, p: AdmittancePair | CartesianPair):
        """(W or None, m_i, b_i) of one loop on the free axes."""
        if isinstance(p, AdmittancePair):
            return None, [p.m] * self.r, [p.b] * self.r
        ix = np.ix_(self.free, self.free)
        W, m, b = free_modes(np.asarray(p.M)[ix], np.asarray(p.B)[ix])
        return (None if np.array_equal(W, np.eye(self.r)) else W), m, b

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
        on the same history, v continuous (the switched loop :mod:`~.analysis.switching` checks).
        InputError: ``i`` not one of 0..B-1, ``pair`` not an AdmittancePair, or full M, B."""
        spec = self.spec
        if self._W is not None or not isinstance(pair, AdmittancePair):
            raise InputError("set_pair switches (m, b) pairs of loops with diagonal M, B only")
        if (
            isinstance(i, bool)
            or not isinstance(i, numbers.Integral)
            or not 0 <= i < len(self.pairs)
        ):
            raise InputError(f"set_pair: loop {i!r} is not one of 0..{len(self.pairs) - 1}")
        num, den = admittance_digital(
            pair.m, pair.b, spec.admittance_rate_hz, spec.admittance_method
        )
        for row in range(i * self.r, (i + 1) * self.r):
            self.Y.set_row(row, num, den, float(self.F_filt[row]), float(self.v_ref[row]))
        pairs = list(self.pairs)
        pairs[i] = pair
        self.pairs = tuple(pairs)

    def step(self, F_int: np.ndarray) -> np.ndarray:
        """Advance one sample with the tared interaction forces ``F_int`` [N] along the free task
        axes (B·r,); returns x_ref [m] (B·r,), a buffer the next call overwrites."""
        self.H.step(F_int, out=self.F_filt)
        if self._W is None:
            self.Y.step(self.F_filt, out=self.v_ref)
        else:  # v = W Y_modal Wᵀ F per loop
            shape = (self.loops, self.r)
            W, fm, vm = self._W, self._f_modal, self._v_modal
            fm.reshape(shape)[...] = np.einsum("lji,lj->li", W, self.F_filt.reshape(shape))
            self.Y.step(fm, out=vm)
            self.v_ref.reshape(shape)[...] = np.einsum("lij,lj->li", W, vm.reshape(shape))
        _integrate(self.x_ref, self.v_ref, self.dt)
        return self.x_ref


@kernel
def _integrate(x_ref, v_ref, dt):
    """x_ref ← x_ref + v_ref dt [m] on every row (v_ref: this sample's)."""
    for i in range(x_ref.shape[0]):
        x_ref[i] = x_ref[i] + v_ref[i] * dt
