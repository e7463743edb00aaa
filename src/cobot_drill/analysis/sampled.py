"""The exact sampled-data plant Z_d(z), F_k = −Z_d x_ref,k, through the tick-wise reference
interpolation and the sensor's timing (docs/analysis.md, "The exact sampled plant Z_d")."""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.signal

from cobot_drill.analysis.errors import AnalysisError


def _strictly_proper_split(
    num: np.ndarray, den: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """num/den = E s + D + r(s)/den with deg r < deg den: (r, den, D, E). deg num ≤ deg den + 1."""
    num = np.trim_zeros(np.asarray(num, dtype=float), "f")
    den = np.trim_zeros(np.asarray(den, dtype=float), "f")
    if len(num) > len(den) + 1:
        raise AnalysisError("the force path must have relative degree >= -1")
    q, r = np.polydiv(num, den)
    q = np.atleast_1d(q)
    E = float(q[-2]) if len(q) >= 2 else 0.0
    D = float(q[-1]) if len(q) >= 1 else 0.0
    return np.atleast_1d(r), den, D, E


def _companion(r: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Controllable canonical realisation (A, B, C) of the strictly proper r(s)/den(s)."""
    a = den / den[0]
    r = np.pad(r / den[0], (len(den) - 1 - len(r), 0))
    n = len(a) - 1
    A = np.zeros((n, n))
    A[0, :] = -a[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros(n)
    B[0] = 1.0
    return A, B, r.copy()


def _affine_step(A: np.ndarray, B: np.ndarray, tau: float) -> tuple[np.ndarray, ...]:
    """x(τ) = Φ x0 + Γ0 u0 + Γ1 s for u(t) = u0 + s t: (Φ, Γ0, Γ1)."""
    n = A.shape[0]
    aug = np.zeros((n + 2, n + 2))
    aug[:n, :n] = A
    aug[:n, n] = B
    aug[n, n + 1] = 1.0
    E = scipy.linalg.expm(aug * tau)
    return E[:n, :n], E[:n, n], E[:n, n + 1]


def sampled_impedance(
    num: np.ndarray,
    den: np.ndarray,
    dt_s: float,
    ticks_per_sample: int = 2,
    reference_mode: str = "interpolate",
    sensor_lag_s: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(zeros, poles, gain) of Z_d(z) = −F_k/x_ref,k of Z_c = num/den [N/m] (docs/analysis.md).

    ``dt_s``: the sample period [s]; ``sensor_lag_s`` in [0, dt_s/ticks_per_sample). Zeros and
    poles from the state-space form: accurate also for poles clustered near z = 1."""
    n_t = int(ticks_per_sample)
    dt = dt_s / n_t
    if not 0.0 <= sensor_lag_s < dt:
        raise AnalysisError(f"sensor_lag_s = {sensor_lag_s} must lie in [0, {dt}) s")
    if reference_mode not in ("interpolate", "hold"):
        raise AnalysisError(f"reference_mode {reference_mode!r} is not 'interpolate' or 'hold'")
    r, d, D, E = _strictly_proper_split(num, den)
    A, B, C = _companion(r, d)
    n = A.shape[0]
    # Tick j's reference start value and slope, as rows over (q_prev, q_now):
    # u_j = (1 − α_j) q_prev + α_j q_now; the previous tick's is α_{−1} = 0 (the last tick of the
    # previous sample had reached q_prev in both modes).
    alpha = [(j + 1) / n_t if reference_mode == "interpolate" else 1.0 for j in range(n_t)]
    # State z = [x, q_prev]; input q_now. Propagate x over the ticks.
    Ax = np.eye(n)
    Bp = np.zeros(n)
    Bn = np.zeros(n)
    prev = 0.0
    lag_out = None
    for j, a_j in enumerate(alpha):
        u0 = np.array([1.0 - a_j, a_j])  # coefficients of (q_prev, q_now)
        s = (u0 - np.array([1.0 - prev, prev])) / dt
        if j == n_t - 1:  # the sensor reads during the last tick, sensor_lag_s before its end
            tau = dt - sensor_lag_s
            Phi, G0, G1 = _affine_step(A, B, tau)
            x_m = (Phi @ Ax, Phi @ Bp + G0 * u0[0] + G1 * s[0], Phi @ Bn + G0 * u0[1] + G1 * s[1])
            u_m = u0 + s * tau
            lag_out = (C @ x_m[0], C @ x_m[1] + D * u_m[0] + E * s[0],
                       C @ x_m[2] + D * u_m[1] + E * s[1])  # fmt: skip
        Phi, G0, G1 = _affine_step(A, B, dt)
        Ax, Bp, Bn = (
            Phi @ Ax,
            Phi @ Bp + G0 * u0[0] + G1 * s[0],
            Phi @ Bn + G0 * u0[1] + G1 * s[1],
        )
        prev = a_j
    assert lag_out is not None
    Cx, Dp, Dn = lag_out
    # s_{k+1} = [Ax x_k + Bp q_{k-1} + Bn q_k; q_k];  F_{k+1} = Cx x_k + Dp q_{k-1} + Dn q_k.
    Ad = np.zeros((n + 1, n + 1))
    Ad[:n, :n] = Ax
    Ad[:n, n] = Bp
    Bd = np.concatenate([Bn, [1.0]])
    Cd = np.concatenate([Cx, [Dp]])
    zeros, poles, gain = scipy.signal.ss2zpk(Ad, Bd[:, None], Cd[None, :], np.array([[Dn]]))
    # F = z^{-1}·(the system's output): one more pole at z = 0.
    return np.asarray(zeros), np.concatenate([np.asarray(poles), [0.0]]), float(gain)
