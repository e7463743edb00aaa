"""The exact sampled-data plant Z_d(z), F_k = −Z_d x_ref,k, through the tick-wise reference
interpolation and the sensor's timing (docs/analysis.md, "The exact sampled plant Z_d")."""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.signal

from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.settings import Sampling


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
    """Controllable canonical (A, B, C) of the strictly proper r(s)/den(s) (scipy's tf2ss form,
    without its trimming and warning of a zero or tiny r)."""
    n = len(den) - 1
    A = np.eye(n, k=-1)
    A[0] = -den[1:] / den[0]
    return A, np.eye(n)[0], np.pad(r / den[0], (n - len(r), 0))


def _affine_step(
    A: np.ndarray, B: np.ndarray, tau: float, B1: np.ndarray | None = None
) -> tuple[np.ndarray, ...]:
    """(Φ, Γ0, Γ1): x(τ) = Φ x0 + Γ0 u0 + Γ1 s of ẋ = A x + B u + B1 u̇, u = u0 + s t; B, B1
    (n, p) or (n,)."""
    n = A.shape[0]
    B2 = B.reshape(n, -1)
    p = B2.shape[1]
    aug = np.zeros((n + 2 * p, n + 2 * p))
    aug[:n, :n] = A
    aug[:n, n : n + p] = B2
    if B1 is not None:
        aug[:n, n + p :] = B1.reshape(n, p)
    aug[n : n + p, n + p :] = np.eye(p)
    E = scipy.linalg.expm(aug * tau)
    if B.ndim == 1:
        return E[:n, :n], E[:n, n], E[:n, n + 1]
    return E[:n, :n], E[:n, n : n + p], E[:n, n + p :]


def sampled_force_path(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray | float, E: np.ndarray | float,
    sampling: Sampling, B1: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """(Ad, Bd, Cd, Dd) of ẋ = A x + B u + B1 u̇, Z u = C x + D u + E u̇ as the controller samples
    it (docs/analysis.md): s_k+1 = Ad s_k + Bd q_k, Z u_k+1 = Cd s_k + Dd q_k, s = [x, q_k−1];
    q the reference samples (p), B (n, p) or (n,) for one input."""
    sensor_lag_s, reference_mode = sampling.sensor_lag_s, sampling.reference_mode
    n_t = int(sampling.ticks_per_sample)
    dt = sampling.dt_s / n_t
    if not 0.0 <= sensor_lag_s < dt:
        raise AnalysisError(f"sensor_lag_s = {sensor_lag_s} must lie in [0, {dt}) s")
    n = A.shape[0]
    p = 1 if B.ndim == 1 else B.shape[1]
    # Tick j's reference start value and slope, as rows over (q_prev, q_now):
    # u_j = (1 − α_j) q_prev + α_j q_now; the previous tick's is α_{−1} = 0 (the last tick of the
    # previous sample had reached q_prev in both modes).
    alpha = [(j + 1) / n_t if reference_mode == "interpolate" else 1.0 for j in range(n_t)]

    def advance(X: list, tau: float, u0: np.ndarray, s: np.ndarray) -> list:
        """x(τ) over (x_k, q_prev, q_now) from x(0) = X, the tick's reference u0 + s t."""
        Phi, G0, G1 = _affine_step(A, B, tau, B1)
        return [Phi @ X[0]] + [Phi @ X[i + 1] + G0 * u0[i] + G1 * s[i] for i in range(2)]

    X = [np.eye(n), np.zeros(B.shape), np.zeros(B.shape)]  # state z = [x, q_prev], input q_now
    prev, lag_out = 0.0, None
    for j, a_j in enumerate(alpha):
        u0 = np.array([1.0 - a_j, a_j])  # coefficients of (q_prev, q_now)
        s = (u0 - np.array([1.0 - prev, prev])) / dt
        if j == n_t - 1:  # the sensor reads during the last tick, sensor_lag_s before its end
            tau = dt - sensor_lag_s
            x_m, u_m = advance(X, tau, u0, s), u0 + s * tau
            lag_out = [C @ x_m[0]] + [C @ x_m[i + 1] + D * u_m[i] + E * s[i] for i in range(2)]
        X = advance(X, dt, u0, s)
        prev = a_j
    assert lag_out is not None
    Ax, Bp, Bn = X
    Cx, Dp, Dn = lag_out
    # s_{k+1} = [Ax x_k + Bp q_{k-1} + Bn q_k; q_k];  F_{k+1} = Cx x_k + Dp q_{k-1} + Dn q_k.
    Ad = np.block([[Ax, Bp.reshape(n, p)], [np.zeros((p, n + p))]])
    Bd = np.vstack([Bn.reshape(n, p), np.eye(p)])
    Cd = np.hstack([np.atleast_2d(Cx), np.reshape(Dp, (-1, p))])
    return Ad, Bd, Cd, np.reshape(Dn, (-1, p))


def sampled_impedance(
    num: np.ndarray, den: np.ndarray, sampling: Sampling
) -> tuple[np.ndarray, np.ndarray, float]:
    """(zeros, poles, gain) of Z_d(z) = −F_k/x_ref,k of Z_c = num/den [N/m] (docs/analysis.md),
    via state space (accurate also for poles clustered near z = 1)."""
    r, d, D, E = _strictly_proper_split(num, den)
    A, B, C = _companion(r, d)
    Ad, Bd, Cd, Dd = sampled_force_path(A, B, C, D, E, sampling)
    zeros, poles, gain = scipy.signal.ss2zpk(Ad, Bd, Cd, Dd)
    # F = z^{-1}·(the system's output): one more pole at z = 0.
    return np.asarray(zeros), np.concatenate([np.asarray(poles), [0.0]]), float(gain)
