"""Batched root-location test of real polynomials (descending, last axis): Routh for Re s < 0."""

from __future__ import annotations

import numpy as np


def hurwitz_stable(coeffs: np.ndarray) -> np.ndarray:
    """Batched Routh–Hurwitz test of (..., n + 1) coefficients: True where every root has Re < 0."""
    c = np.asarray(coeffs, dtype=float)
    n = c.shape[-1] - 1
    lead = c[..., 0]
    ok = (lead != 0.0) & np.all(np.isfinite(c), axis=-1)
    c = c * np.where(lead < 0.0, -1.0, 1.0)[..., None]
    ok &= np.all(c > 0.0, axis=-1)  # necessary condition, and guarantees row 0, 1 leads > 0
    width = n // 2 + 1
    prev = np.zeros((*c.shape[:-1], width))
    cur = np.zeros((*c.shape[:-1], width))
    prev[..., : len(range(0, n + 1, 2))] = c[..., 0::2]
    cur[..., : len(range(1, n + 1, 2))] = c[..., 1::2]
    for _ in range(n - 1):
        pivot = cur[..., 0]
        good = pivot > 0.0
        ok &= good
        safe = np.where(good, pivot, 1.0)
        nxt = np.zeros_like(prev)
        nxt[..., :-1] = prev[..., 1:] - (prev[..., 0] / safe)[..., None] * cur[..., 1:]
        prev, cur = cur, nxt
    ok &= cur[..., 0] > 0.0
    return ok


__all__ = ["hurwitz_stable"]
