"""Fit T(s) = (b1 s + b0)/(s² + a1 s + a0) to frequency-response data (our own tfest(…, 2, 1):
Levy, Sanathanan–Koerner, log-residual least squares). Methods: docs/identification.md."""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.optimize

from cobot_drill import lti
from cobot_drill.errors import RunError


class FitError(RunError):
    """Not enough or invalid data for a 2/1 fit, or the fit failed."""


def max_deviation(ratio: np.ndarray) -> tuple[float, float]:
    """The largest |20 log10 |ratio|| [dB] and |∠ratio| [deg] of a complex response ratio."""
    return (float(np.max(np.abs(20 * np.log10(np.abs(ratio))))),
            float(np.max(np.abs(np.degrees(np.angle(ratio))))))  # fmt: skip


@dataclasses.dataclass(frozen=True)
class Fit21:
    """A fitted T(s) = (b1 s + b0)/(s² + a1 s + a0) [1/s, 1/s², 1/s, 1/s²]; ``fit_percent`` on
    the complex response [%]; ``max_*_dev``: :func:`max_deviation` of Ĥ/H at the fitted points."""

    b1: float
    b0: float
    a1: float
    a0: float
    fit_percent: float
    max_db_dev: float
    max_deg_dev: float
    n_points: int

    @property
    def num(self) -> list[float]:
        return [self.b1, self.b0]

    @property
    def den(self) -> list[float]:
        return [1.0, self.a1, self.a0]

    @property
    def params(self) -> np.ndarray:
        return np.array([self.b1, self.b0, self.a1, self.a0])

    def freqresp(self, f_hz: np.ndarray) -> np.ndarray:
        return tf21_response(self.params, f_hz)

    def bandwidth_hz(self, f_max_hz: float = 500.0) -> float:
        """The lowest frequency [Hz] where |T| is 3 dB below |T(0)| (NaN: not below f_max_hz)."""
        half = abs(self.b0 / self.a0) / np.sqrt(2.0)
        f = np.geomspace(1e-3, f_max_hz, 2000)
        below = np.nonzero(np.abs(self.freqresp(f)) < half)[0]
        if below.size == 0:
            return float("nan")
        k = int(below[0])
        if k == 0:
            return float(f[0])
        return float(scipy.optimize.brentq(
            lambda x: abs(self.freqresp(np.array([x]))[0]) - half, f[k - 1], f[k]))  # fmt: skip


def tf21_response(p: np.ndarray, f_hz: np.ndarray) -> np.ndarray:
    """Complex response of (b1 s + b0)/(s² + a1 s + a0) at s = j2πf for p = (b1, b0, a1, a0)."""
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    b1, b0, a1, a0 = p
    return lti.ratio([b1, b0], [1.0, a1, a0], s)


def _levy(s: np.ndarray, H: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weighted linear LS of b1 s + b0 − H(a1 s + a0) = H s² for (b1, b0, a1, a0)."""
    Acols = np.stack([s, np.ones_like(s), -H * s, -H], axis=1) * w[:, None]
    rhs = H * s * s * w
    Ar = np.vstack([Acols.real, Acols.imag])
    br = np.concatenate([rhs.real, rhs.imag])
    scale = np.linalg.norm(Ar, axis=0)
    scale[scale == 0] = 1.0
    x, *_ = np.linalg.lstsq(Ar / scale, br, rcond=None)
    return x / scale


def fit_tf21(
    f_hz: np.ndarray,
    H: np.ndarray,
    sigma: np.ndarray | None = None,
    *,
    residual: str = "log",
    sk_iterations: int = 5,
    sigma_floor: float = 1e-4,
) -> Fit21:
    """Fit a 2/1 transfer function to measured points (Levy, then Sanathanan–Koerner); ``sigma``
    each H's absolute uncertainty (None: equal weights), ``sigma_floor`` the relative one below
    which points weigh no more. FitError: fewer than 3 points, non-finite data, unknown residual,
    or no stable fit."""
    f = np.asarray(f_hz, dtype=float)
    H = np.asarray(H, dtype=complex)
    if f.shape != H.shape or f.ndim != 1 or f.size < 3:
        raise FitError(f"need ≥ 3 points with matching shapes, got {f.shape} and {H.shape}")
    if not (np.all(np.isfinite(f)) and np.all(f > 0) and np.all(np.isfinite(H))):
        raise FitError("frequencies must be finite and > 0, responses finite")
    if np.any(H == 0):
        raise FitError("a response is exactly 0: cannot fit in log form")
    if residual not in ("log", "complex"):
        raise FitError(f"unknown residual {residual!r}; valid: 'log', 'complex'")
    rel = np.ones_like(f) if sigma is None else np.asarray(sigma, dtype=float) / np.abs(H)
    rel = np.maximum(rel, sigma_floor)
    s = 2j * np.pi * f
    # Levy weighted by the point weights, then SK re-weighting by 1/|A_prev(s)|.
    w = 1.0 / rel
    p = _levy(s, H, w / np.abs(H))
    for _ in range(sk_iterations):
        A_prev = lti.ratio([1.0, p[2], p[3]], [1.0], s)  # the last fit's denominator
        p = _levy(s, H, w / np.abs(H) / np.abs(A_prev) * np.abs(s * s).max())
    if not (p[2] > 0 and p[3] > 0):  # unstable linear start: fall back to a neutral guess
        wn = 2 * np.pi * np.median(f)
        p = np.array([0.0, wn * wn, 2 * 0.7 * wn, wn * wn])
    scale = np.maximum(np.abs(p), 1e-6 * np.abs(p).max())

    def resid(z: np.ndarray) -> np.ndarray:
        Hh = tf21_response(z * scale, f)
        if residual == "log":
            r = np.log(Hh / H)
            r = (r.real + 1j * ((r.imag + np.pi) % (2 * np.pi) - np.pi)) / rel
        else:
            r = (Hh - H) / (rel * np.abs(H))
        return np.concatenate([r.real, r.imag])

    lo = np.array([-np.inf, -np.inf, 0.0, 0.0])
    z0 = p / scale
    z0[2:] = np.maximum(z0[2:], 1e-9)
    sol = scipy.optimize.least_squares(
        resid, z0, bounds=(lo, np.inf), x_scale=1.0, xtol=1e-14, ftol=1e-14, gtol=1e-14,
        max_nfev=2000,
    )  # fmt: skip
    pf = sol.x * scale
    if not (np.all(np.isfinite(pf)) and pf[2] > 0 and pf[3] > 0):
        raise FitError(f"no stable 2/1 fit found (a1, a0 = {pf[2]:.4g}, {pf[3]:.4g})")
    Hh = tf21_response(pf, f)
    fit_percent = 100.0 * (1.0 - np.linalg.norm(H - Hh) / np.linalg.norm(H - H.mean()))
    max_db_dev, max_deg_dev = max_deviation(Hh / H)
    b1, b0, a1, a0 = (float(v) for v in pf)
    return Fit21(b1, b0, a1, a0, float(fit_percent), max_db_dev, max_deg_dev, int(f.size))
