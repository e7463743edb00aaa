"""Scalar LTI models as :class:`control.TransferFunction` (T_i, G, H, Y, the fits), frequencies in
Hz (s = j 2π f, z = e^{j 2π f T}): scalar polynomials and transfer functions are evaluated at jω
only here, classical margins by ``control.stability_margins`` (matrix models: docs/analysis.md)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import control
import numpy as np

TransferFunction = control.TransferFunction


def tf(num: Sequence[float], den: Sequence[float], dt: float | None = None) -> TransferFunction:
    """A SISO transfer function from coefficients in descending powers of s (or z, with ``dt``)."""
    args = (list(map(float, num)), list(map(float, den)))
    return control.tf(*args) if dt is None else control.tf(*args, float(dt))


def coefficients(sys: TransferFunction) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(num, den) of a SISO transfer function, descending powers, leading zeros stripped."""
    num = np.trim_zeros(np.atleast_1d(np.squeeze(sys.num[0][0])).astype(float), "f")
    den = np.trim_zeros(np.atleast_1d(np.squeeze(sys.den[0][0])).astype(float), "f")
    return tuple(num.tolist()) or (0.0,), tuple(den.tolist())


def evaluate(sys: TransferFunction, x: np.ndarray | complex) -> np.ndarray:
    """num(x)/den(x) at complex points ``x`` (any shape) of s (or z), in Horner form."""
    return ratio(*coefficients(sys), x)


def ratio(num: Sequence[float], den: Sequence[float], x: np.ndarray | complex) -> np.ndarray:
    """num(x)/den(x) of descending-power coefficients (no TransferFunction: a fit's residual)."""
    return np.polyval(num, x) / np.polyval(den, x)


def polynomial(coeffs: Sequence[np.ndarray | float], f_hz: np.ndarray | float) -> np.ndarray:
    """p(j 2π f) of coefficients in descending powers of s; array coefficients (``(..., 1)``: one
    polynomial per grid point) broadcast against the frequencies."""
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    out = np.zeros_like(s)
    for c in coeffs:
        out = out * s + c
    return out


def freqresp(sys: TransferFunction, f_hz: np.ndarray | float) -> np.ndarray:
    """Complex response at frequencies ``f_hz`` [Hz] (any shape): G(j 2π f), or G(e^{j 2π f T})."""
    x = 2j * np.pi * np.asarray(f_hz, dtype=float)
    if sys.isdtime(strict=True):
        x = np.exp(x * sys.dt)
    return evaluate(sys, x)


@dataclasses.dataclass(frozen=True)
class Margins:
    """Stability margins of an open loop L [dB, deg]: inf where no crossover, its frequency nan."""

    gain_margin_db: float
    phase_margin_deg: float
    phase_crossover_hz: float
    gain_crossover_hz: float


def margins(sys: TransferFunction | control.StateSpace) -> Margins:
    """Gain and phase margins of the open loop ``sys`` (continuous or discrete)."""
    gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(sys)
    gm_db = 20.0 * math.log10(gm) if gm > 0 and math.isfinite(gm) else math.inf
    return Margins(
        gain_margin_db=float(gm_db),
        phase_margin_deg=float(pm),
        phase_crossover_hz=float(wpc) / (2 * math.pi) if math.isfinite(wpc) else math.nan,
        gain_crossover_hz=float(wgc) / (2 * math.pi) if math.isfinite(wgc) else math.nan,
    )
