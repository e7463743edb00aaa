"""The scalar LTI representation: python-control transfer functions, evaluated in one place.

Transfer functions (T_i, G, H, Y, the fits) are :class:`control.TransferFunction`; frequencies in
Hz (s = j 2π f, z = e^{j 2π f T}). Scalar polynomials and transfer functions are evaluated at jω
only here, classical margins by ``control.stability_margins``; matrix models (MIMO loop, arm state
space, sweep impedance) solve their own resolvents, and the maps' gain and delay margins are
searched by a stability test or on L's crossovers (analysis/loop.py, analysis/robustness.py).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import control
import numpy as np

TransferFunction = control.TransferFunction


def tf(num: Sequence[float], den: Sequence[float], dt: float | None = None) -> TransferFunction:
    """A SISO transfer function from coefficients in descending powers of s (or z, with ``dt``)."""
    if dt is None:
        return control.tf(list(map(float, num)), list(map(float, den)))
    return control.tf(list(map(float, num)), list(map(float, den)), float(dt))


def coefficients(sys: TransferFunction) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(num, den) of a SISO transfer function, descending powers, leading zeros stripped."""
    num = np.trim_zeros(np.atleast_1d(np.squeeze(sys.num[0][0])).astype(float), "f")
    den = np.trim_zeros(np.atleast_1d(np.squeeze(sys.den[0][0])).astype(float), "f")
    return tuple(num.tolist()) or (0.0,), tuple(den.tolist())


def evaluate(sys: TransferFunction, x: np.ndarray | complex) -> np.ndarray:
    """num(x)/den(x) at complex points ``x`` (any shape) of s (or z), in Horner form."""
    return ratio(*coefficients(sys), x)


def ratio(num: Sequence[float], den: Sequence[float], x: np.ndarray | complex) -> np.ndarray:
    """num(x)/den(x) of coefficients in descending powers, in Horner form (no TransferFunction
    built: for a fit's residual)."""
    return np.polyval(num, x) / np.polyval(den, x)


def polynomial(coeffs: Sequence[np.ndarray | float], f_hz: np.ndarray | float) -> np.ndarray:
    """p(j 2π f) of coefficients in descending powers of s, in Horner form; array coefficients
    (shape ``(..., 1)``) broadcast against the frequencies (one polynomial per grid point)."""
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
