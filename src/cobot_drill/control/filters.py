"""The force filter H and the admittance Y as discrete filters (direct form II transposed); the
one design of both the controller and the sampled-loop analysis (docs/episodes.md, "The loop")."""

from __future__ import annotations

import numpy as np
from scipy import signal

from cobot_drill.control.spec import ADMITTANCE_METHODS
from cobot_drill.errors import InputError
from cobot_drill.run.kernels import kernel


class FilterError(InputError):
    """Invalid filter design parameters."""


def butterworth_digital(
    fc_hz: float, fs_hz: float, order: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """(b, a) in ascending powers of z^-1 of the Butterworth low pass H at ``fs_hz``: bilinear,
    prewarped so that |H_d| = 1/√2 at ``fc_hz`` in (0, fs/2) (paper: order 2 at 5 Hz)."""
    if not (np.isfinite(fc_hz) and np.isfinite(fs_hz) and fs_hz > 0 and 0 < fc_hz < fs_hz / 2):
        raise FilterError(f"fc_hz = {fc_hz} must lie in (0, fs/2) with fs_hz = {fs_hz} Hz")
    if order < 1:
        raise FilterError(f"filter order must be >= 1, got {order}")
    b, a = signal.butter(order, fc_hz, btype="low", fs=fs_hz)
    return np.asarray(b, dtype=float), np.asarray(a, dtype=float)


def admittance_parts(fs_hz: float, method: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(num, p_m, p_b) of Y_d = num / (m p_m + b p_b) in descending powers of z: ``method``
    "backward_euler", m (v_k - v_{k-1})/T + b v_k = F_k, Y_d = T z/((m + bT) z - m), or "tustin",
    s -> (2/T)(z - 1)/(z + 1); FilterError for another."""
    t = 1.0 / fs_hz
    if method == "backward_euler":
        return np.array([t, 0.0]), np.array([1.0, -1.0]), np.array([t, 0.0])
    if method == "tustin":
        return np.array([1.0, 1.0]), (2.0 / t) * np.array([1.0, -1.0]), np.array([1.0, 1.0])
    raise FilterError(f"admittance method {method!r} is not one of {', '.join(ADMITTANCE_METHODS)}")


def admittance_digital(
    m: float, b: float, fs_hz: float, method: str = "backward_euler"
) -> tuple[np.ndarray, np.ndarray]:
    """Discrete admittance Y_d(z) = V_ref/F, (num, den) in descending powers of z."""
    if not (np.isfinite(m) and np.isfinite(b) and m > 0 and b > 0):
        raise FilterError(f"admittance m and b must be positive and finite, got m={m}, b={b}")
    num, pm, pb = admittance_parts(fs_hz, method)
    return num, m * pm + b * pb


class DiscreteFilter:
    """y[k] = (b(z^-1)/a(z^-1)) u[k] for B filters (direct form II transposed), one sample (B,)
    per :meth:`step`; ``b``, ``a``: (n,) shared by ``batch`` rows, or (B, n) one row per filter."""

    def __init__(self, b: np.ndarray, a: np.ndarray, batch: int | None = None):
        b = np.asarray(b, dtype=float)
        a = np.asarray(a, dtype=float)
        if b.ndim == 1 and a.ndim == 1:
            rows = 1 if batch is None else int(batch)
            b, a = np.tile(b, (rows, 1)), np.tile(a, (rows, 1))
        if b.ndim != 2 or a.ndim != 2 or b.shape[0] != a.shape[0] or b.shape[0] < 1:
            raise FilterError(f"filter coefficients of shapes {b.shape}, {a.shape} do not match")
        if np.any(a[:, 0] == 0) or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise FilterError("filter coefficients must be finite with a[0] != 0")
        n = max(a.shape[1], b.shape[1])
        rows = b.shape[0]
        self.b = np.zeros((rows, n))
        self.a = np.zeros((rows, n))
        self.b[:, : b.shape[1]] = b / a[:, :1]
        self.a[:, : a.shape[1]] = a / a[:, :1]
        self._zt = np.zeros((n - 1, rows))  # register i of every row: _zt[i]
        self._y = np.zeros(rows)

    @property
    def batch(self) -> int:
        return self.b.shape[0]

    @property
    def z(self) -> np.ndarray:
        """The delay registers, (B, n - 1) (a view of the state)."""
        return self._zt.T

    def reset(self, u0: np.ndarray | float = 0.0) -> None:
        """Start at rest with a constant input ``u0`` per row (output b(1)/a(1) u0)."""
        u0 = np.broadcast_to(np.asarray(u0, dtype=float), (self.batch,))
        for i in range(self.batch):
            if self._zt.shape[0]:
                self._zt[:, i] = signal.lfilter_zi(self.b[i], self.a[i]) * u0[i]

    def set_row(self, i: int, b: np.ndarray, a: np.ndarray, u_prev: float, y_prev: float) -> None:
        """Give row ``i`` new first-order coefficients bumplessly: the register rebuilt from the
        last input and output, ``z = b1 u_{k-1} − a1 y_{k-1}`` (a first-order filter's state)."""
        b = np.asarray(b, dtype=float)
        a = np.asarray(a, dtype=float)
        if self.b.shape[1] != 2 or b.shape != (2,) or a.shape != (2,) or a[0] == 0:
            raise FilterError("set_row switches first-order filters only (2 coefficients each)")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise FilterError("filter coefficients must be finite")
        b, a = b / a[0], a / a[0]
        self.b[i], self.a[i] = b, a
        self._zt[0, i] = b[1] * u_prev - a[1] * y_prev

    def step(self, u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Returns y (B,) for u (B,), into ``out`` (not ``u``; default a buffer the next call
        overwrites): :func:`_lfilter_step`."""
        y = self._y if out is None else out
        if u.shape != self._y.shape or y.shape != self._y.shape:  # the kernel checks no bounds
            raise FilterError(f"filter input {u.shape} and output {y.shape}: both need "
                              f"{self._y.shape}")  # fmt: skip
        _lfilter_step(self.b, self.a, self._zt, u, y)
        return y


@kernel
def _lfilter_step(b, a, zt, u, y):
    """One sample of every row r (direct form II transposed, as scipy's lfilter): y = b0 u + z0,
    z_i ← (z_{i+1} + b_{i+1} u) − a_{i+1} y, the last z ← b_n u − a_n y; ``zt`` (n − 1, rows)."""
    rows, n = b.shape
    nz = n - 1
    for r in range(rows):
        ur = u[r]
        if nz == 0:
            y[r] = b[r, 0] * ur
            continue
        yr = b[r, 0] * ur + zt[0, r]
        for i in range(nz - 1):
            zt[i, r] = (zt[i + 1, r] + b[r, i + 1] * ur) - a[r, i + 1] * yr
        zt[nz - 1, r] = b[r, nz] * ur - a[r, nz] * yr
        y[r] = yr
