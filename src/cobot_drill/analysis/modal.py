"""Dominant-mode identification of a transient response: σ [1/s], f [Hz], their intervals, ζ and a
verdict. Method and failure modes: docs/analysis.md, "Dominant-mode identification"."""

from __future__ import annotations

import dataclasses
import enum
import math
import numbers
from collections.abc import Sequence

import numpy as np
from scipy import optimize, signal, stats

from cobot_drill.errors import CobotDrillError

__all__ = ["ModalError", "ModeEstimate", "ModeVerdict", "NoModeError", "classify", "estimate_mode"]

_TWO_PI = 2.0 * math.pi
_TIE_RTOL = 0.10  # modes within 10 % of the largest energy are tied: the least damped wins
_PENCIL_RTOL = 1e-7  # singular values below this × the largest are numerical noise
_PENCIL_MAX_L = 120  # pencil parameter cap: 1.2 s at 100 Hz, ~3 periods of a 2-3 Hz mode
_EDGE_CYCLES = 2.5  # low-pass edge transients: cycles of the cut-off dropped at each end
_TREND_RTOL = 1e-10  # a detrended signal this small relative to the signal is round-off
_SE_FLOOR_REL = 1e-8  # SE floor relative to |s| = sqrt(σ² + ω²): the solver's resolution
_EXP_CLIP = 300.0  # |σ τ| clip in the basis: e^300 squared and summed stays finite
_MAX_REFITS = 5  # joint fits, each after removing degenerate modes
_MIN_SAMPLES = 32
_PENCIL_FS_HZ = 100.0  # the pencil's rate (never below 4 × band_hz[1])
_REL_ENERGY = 1e-3  # modes refined jointly: at least this share of the dominant's energy
_NOISE_FACTOR = 5.0  # pencil order: singular values above this × their median
_DETECT_THRESHOLD = 50.0  # the dominant mode must explain this many noise variances


class ModalError(CobotDrillError, ValueError):
    """Bad input to the modal estimator, or a signal from which no mode can be estimated."""


class NoModeError(ModalError):
    """No oscillatory mode was found in the band (e.g. pure noise): no verdict is possible."""


class ModeVerdict(enum.StrEnum):
    STABLE = "stable"
    UNSTABLE = "unstable"
    UNDECIDED = "undecided"


def classify(sigma: float, ci: Sequence[float]) -> ModeVerdict:
    """UNSTABLE if the interval of σ is above 0, STABLE if below, else UNDECIDED."""
    try:
        lo, hi = (float(v) for v in ci)
        sig = float(sigma)
    except (TypeError, ValueError):
        raise ModalError(f"ci must be a pair (lo, hi) of numbers, got {ci!r}") from None
    if not (math.isfinite(sig) and not math.isnan(lo) and not math.isnan(hi) and lo <= hi):
        raise ModalError(f"classify needs a finite sigma and lo <= hi, got {sigma!r}, {ci!r}")
    if lo > 0.0:
        return ModeVerdict.UNSTABLE
    if hi < 0.0:
        return ModeVerdict.STABLE
    return ModeVerdict.UNDECIDED


@dataclasses.dataclass(frozen=True)
class ModeEstimate:
    """The dominant mode of a response, y ~ amplitude e^{σ t} cos(2π f t + φ), docs/analysis.md.

    ``amplitude``: the envelope at the fit window's start [unit of y]; ``fit_r2``: the variance
    the model explains; ``ci_inflation``: the jackknife's factor on σ's HAC standard error (1:
    agree); ``t_start_s``, ``t_stop_s`` on the caller's clock; ``n_modes`` includes the dominant."""

    sigma_per_s: float
    sigma_ci: tuple[float, float]
    f_hz: float
    f_ci: tuple[float, float]
    damping_ratio: float
    amplitude: float
    fit_r2: float
    n_periods: float
    method: str
    confidence: float = 0.95
    sigma_se_per_s: float = math.nan
    f_se_hz: float = math.nan
    ci_inflation: float = 1.0
    t_start_s: float = 0.0
    t_stop_s: float = math.nan
    n_modes: int = 1
    n_real_poles: int = 0

    @property
    def verdict(self) -> ModeVerdict:
        return classify(self.sigma_per_s, self.sigma_ci)


def _real(name: str, val, allowed: str, ok) -> float:
    """val as a float if it is a real number satisfying ok, else ModalError naming the range."""
    if isinstance(val, bool) or not isinstance(val, numbers.Real) or not ok(float(val)):
        raise ModalError(f"{name} must be {allowed}, got {val!r}")
    return float(val)


def _integer(name: str, val, lo: int, hi: int) -> int:
    if isinstance(val, bool) or not isinstance(val, numbers.Integral) or not lo <= val <= hi:
        raise ModalError(f"{name} must be an integer in [{lo}, {hi}], got {val!r}")
    return int(val)


def _check_signal(y) -> np.ndarray:
    arr = np.asarray(y)
    if arr.ndim != 1:
        raise ModalError(f"y must be a 1-D array of finite real numbers, got shape {arr.shape}")
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise ModalError(f"y must be a 1-D array of finite real numbers, got dtype {arr.dtype}")
    arr = arr.astype(float)
    bad = int(np.count_nonzero(~np.isfinite(arr)))
    if bad:
        raise ModalError(f"y must be a 1-D array of finite real numbers, got {bad} non-finite")
    return arr


def _check_band(band_hz, nyq: float) -> tuple[float, float]:
    msg = f"band_hz must be (lo, hi) with 0 < lo < hi < fs_hz/2 = {nyq:g} Hz, got {band_hz!r}"
    try:
        lo, hi = band_hz
    except (TypeError, ValueError):
        raise ModalError(msg) from None
    if any(isinstance(v, bool) or not isinstance(v, numbers.Real) for v in (lo, hi)):
        raise ModalError(msg)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi < nyq):
        raise ModalError(msg)
    return float(lo), float(hi)


def _poly_basis(tau: np.ndarray, half: float, trend_order: int) -> np.ndarray:
    return np.vander(tau / half, trend_order + 1, increasing=True)


def _lowpass(y: np.ndarray, fs: float, band_hi: float):
    """Zero-phase low-pass for decimation by q: (y_lp, q, edge samples to drop at each end)."""
    q = max(1, int(fs // max(_PENCIL_FS_HZ, 4.0 * band_hi)))
    if q == 1:
        return y, 1, 0
    sos = signal.butter(8, 0.8 / q, output="sos")
    fc = 0.8 * fs / (2.0 * q)
    edge = min(math.ceil(_EDGE_CYCLES * fs / fc), y.size // 20)
    return signal.sosfiltfilt(sos, y), q, edge


def _pencil(x_lp, fs, q, order, max_order, trend_order):
    """Poles s = f_dec ln z [1/s] of the detrended, decimated signal; and the order used."""
    n = x_lp.size
    tau = np.arange(n) / fs - (n - 1) / (2.0 * fs)
    P = _poly_basis(tau, max((n - 1) / (2.0 * fs), 1.0 / fs), trend_order)
    x = x_lp - P @ np.linalg.lstsq(P, x_lp, rcond=None)[0]
    if not np.linalg.norm(x) > _TREND_RTOL * np.linalg.norm(x_lp):
        raise NoModeError(
            "no oscillatory mode found: the signal is a polynomial trend to round-off"
        )
    x = x[::q]
    fd = fs / q
    L = max(2, min(x.size // 3, _PENCIL_MAX_L))
    H = np.lib.stride_tricks.sliding_window_view(x, L + 1)  # (M - L) × (L + 1)
    # H = Q R: R has H's singular values and right singular vectors, and is small.
    r = np.linalg.qr(H, mode="r")[: L + 1]
    _, s_val, vt = np.linalg.svd(r, full_matrices=False)
    if order is None:
        thr = max(_PENCIL_RTOL * s_val[0], _NOISE_FACTOR * float(np.median(s_val)))
        k = min(int(np.count_nonzero(s_val > thr)), max_order, L - 1)
    elif order > L - 1:
        raise ModalError(f"order must be None or an integer in [2, {L - 1}] here, got {order}")
    else:
        k = int(order)
    if k == 0:
        raise NoModeError(
            "no oscillatory mode found: no singular value of the signal is above its noise floor"
        )
    V = vt[:k].T
    z = np.linalg.eigvals(np.linalg.lstsq(V[:-1], V[1:], rcond=None)[0])
    z = z[np.abs(z) > 1e-12]
    return np.log(z.astype(complex)) * fd, k, fd


def _split_poles(s_all, fd, span):
    """Pencil poles → oscillatory (σ, ω > 0), one per conjugate pair, and real poles λ."""
    osc, real = [], []
    for s in s_all:
        w = abs(s.imag)
        if w >= 0.999 * math.pi * fd:  # z < 0: a Nyquist-rate artefact
            continue
        if w < _TWO_PI / span:  # less than one cycle per window (or real): a drift
            if s.imag >= 0.0:
                real.append(float(s.real))
        elif s.imag > 0.0:
            osc.append((float(s.real), float(w)))
    return osc, real


@dataclasses.dataclass
class _Model:
    """Basis on a window: oscillatory poles (σ, ω), real poles λ and a polynomial trend."""

    tau: np.ndarray  # time from the window centre [s]
    half: float  # half the window length [s]
    trend_order: int
    n_osc: int = 0
    n_real: int = 0

    def unpack(self, theta):
        osc = theta[: 2 * self.n_osc].reshape(self.n_osc, 2)
        return osc[:, 0], osc[:, 1], theta[2 * self.n_osc :]

    def _exp(self, rate):
        return np.exp(np.clip(rate * self.tau, -_EXP_CLIP, _EXP_CLIP))

    def basis(self, theta):
        sig, om, lam = self.unpack(theta)
        cols = []
        for s_k, w_k in zip(sig, om, strict=True):
            env = self._exp(s_k)
            cols += [env * np.cos(w_k * self.tau), env * np.sin(w_k * self.tau)]
        cols += [self._exp(l_r) for l_r in lam]
        return np.column_stack([*cols, _poly_basis(self.tau, self.half, self.trend_order)])

    def solve(self, theta, y):
        """Linear amplitudes for the poles theta: (basis, amplitudes, residual, scaled basis)."""
        B = self.basis(theta)
        return (B, *_scaled_lstsq(B, y))

    def derivs(self, theta, a):
        """∂(B a)/∂θ: one column per pole parameter."""
        sig, om, lam = self.unpack(theta)
        tau = self.tau
        cols = []
        for k, (s_k, w_k) in enumerate(zip(sig, om, strict=True)):
            env = self._exp(s_k)
            c, s = np.cos(w_k * tau), np.sin(w_k * tau)
            ac, bs = a[2 * k], a[2 * k + 1]
            cols += [tau * env * (ac * c + bs * s), tau * env * (bs * c - ac * s)]
        cols += [tau * a[2 * self.n_osc + r] * self._exp(l_r) for r, l_r in enumerate(lam)]
        return np.column_stack(cols) if cols else np.zeros((tau.size, 0))

    def mode_energy(self, theta, a):
        """Σ y_k² over the window: the oscillatory modes, then the real poles."""
        B, n_o = self.basis(theta), 2 * self.n_osc
        osc = [B[:, i] * a[i] + B[:, i + 1] * a[i + 1] for i in range(0, n_o, 2)]  # cos, sin pairs
        real = [B[:, j] * a[j] for j in range(n_o, n_o + self.n_real)]
        return np.array([float(yk @ yk) for yk in osc + real])


def _scaled_lstsq(basis: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
    """Least squares of y on the column-scaled basis: (amplitudes, residual, scaled basis)."""
    norms = np.linalg.norm(basis, axis=0)
    norms[norms == 0.0] = 1.0
    bs = basis / norms
    a_s = np.linalg.lstsq(bs, y, rcond=1e-13)[0]
    return a_s / norms, y - bs @ a_s, bs


def _varpro_fit(model: _Model, theta0: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least-squares poles, amplitudes projected out (Levenberg-Marquardt, Kaufman Jacobian)."""

    cache: dict[bytes, tuple] = {}

    def solved(th):
        key = th.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = model.solve(th, y)
        return cache[key]

    def fun(th):
        return solved(th)[2]

    def jac(th):
        _, a, _, Bs = solved(th)
        D = model.derivs(th, a)
        Q, _ = np.linalg.qr(Bs)
        return -(D - Q @ (Q.T @ D))

    opts = {"method": "lm", "x_scale": "jac", "xtol": 1e-12, "ftol": 1e-12, "gtol": 1e-12}
    return optimize.least_squares(fun, theta0, jac=jac, max_nfev=200 * (theta0.size + 1), **opts).x


def _pack(osc, real) -> np.ndarray:
    return np.array([v for sw in osc for v in sw] + list(real), dtype=float)


def _prune(osc, real, energy, e_ref, span, fs):
    """Remove degenerate modes (e_ref: the signal's energy). Returns (osc, real, changed)."""
    n_osc = len(osc)
    real, e_real = list(real), list(energy[n_osc:])
    keep_o, keep_r, changed = [], [], False
    for i in np.argsort(-energy[:n_osc]):
        s_k, w_k = osc[i]
        if math.isfinite(s_k) and math.isfinite(w_k) and abs(w_k) < _TWO_PI / span:
            real.append(s_k)  # less than one cycle per window: a drift
            e_real.append(energy[i])
            changed = True
            continue
        bad = (
            not (math.isfinite(s_k) and math.isfinite(w_k))
            or abs(w_k) > math.pi * fs
            or abs(s_k) * span / 2.0 > 0.9 * _EXP_CLIP
            or energy[i] < 1e-6 * e_ref
            or any(
                abs(abs(w_k) - w2) < math.pi / span and abs(s_k - s2) < 2.0 / span
                for s2, w2 in keep_o
            )
        )
        changed |= bad
        if not bad:
            keep_o.append((s_k, abs(w_k)))
    for l_r, e_r in zip(real, e_real, strict=True):
        bad = (
            not math.isfinite(l_r)
            or abs(l_r) * span < 0.05  # the polynomial trend covers it
            or abs(l_r) * span / 2.0 > 0.9 * _EXP_CLIP
            or e_r < 1e-6 * e_ref
            or any(abs(l_r - l2) < 1.0 / span for l2 in keep_r)
        )
        changed |= bad
        if not bad:
            keep_r.append(l_r)
    return keep_o, keep_r, changed


def _dominant(osc, energy, band) -> int | None:
    """Index of the dominant oscillatory mode in band: largest energy, ties → least damped."""
    cand = [i for i, (_, w) in enumerate(osc) if band[0] <= w / _TWO_PI <= band[1]]
    if not cand:
        return None
    e_max = max(energy[i] for i in cand)
    tied = [i for i in cand if energy[i] >= (1.0 - _TIE_RTOL) * e_max]
    return min(tied, key=lambda i: -osc[i][0] / math.hypot(*osc[i]))


def _parzen_lrv(u: np.ndarray, lag: int) -> np.ndarray:
    """Long-run covariance Σ_|k|<lag w(k/lag) Γ_k of the rows of u (n × m), Parzen kernel."""
    n, m = u.shape
    x = np.arange(lag) / lag
    w = np.where(x <= 0.5, 1.0 - 6.0 * x**2 + 6.0 * x**3, 2.0 * (1.0 - x) ** 3)
    nfft = 1 << (n + lag).bit_length()
    U = np.fft.rfft(u, nfft, axis=0)
    om = np.zeros((m, m))
    for i in range(m):
        for j in range(i, m):
            c = np.fft.irfft(U[:, i] * np.conj(U[:, j]), nfft)  # c[k] = Σ_n u_{n+k,i} u_{n,j}
            v = w[0] * c[0] + w[1:] @ (c[1:lag] + c[nfft - lag + 1 :][::-1])
            om[i, j] = om[j, i] = v
    return om


def _andrews_lag(u: np.ndarray, cap: int) -> int:
    """Andrews' (1991) AR(1) plug-in truncation lag of the Parzen kernel for the columns of u."""
    num = den = 0.0
    for col in u.T:
        v = col - col.mean()
        d = float(v[:-1] @ v[:-1])
        if d <= 0.0:
            continue
        rho = float(np.clip((v[1:] @ v[:-1]) / d, -0.99, 0.99))
        s2 = float(np.mean((v[1:] - rho * v[:-1]) ** 2))
        num += 4.0 * rho**2 * s2**2 / (1.0 - rho) ** 8
        den += s2**2 / (1.0 - rho) ** 4
    alpha = num / den if den > 0.0 else 0.0
    return max(1, min(math.ceil(2.6614 * (alpha * u.shape[0]) ** 0.2), cap))


@dataclasses.dataclass(frozen=True)
class _Uncertainty:
    se: np.ndarray  # final standard errors of the parameters asked for
    se_hac: np.ndarray  # the HAC standard errors alone
    hac_over_white: np.ndarray  # variance ratio HAC / white
    lag: int
    n_blocks: int


def _uncertainty(model, theta, a, B, e, idx, n_blocks, period_samples) -> _Uncertainty:
    """Standard errors of theta[idx]: HAC sandwich × max(1, Birge ratio of the block jackknife)."""
    n = e.size
    X = np.column_stack([model.derivs(theta, a), B])  # all parameters: poles, then linear
    norms = np.linalg.norm(X, axis=0)
    norms[norms == 0.0] = 1.0
    Xs = X / norms
    A = Xs.T @ Xs
    Ainv = np.linalg.pinv(A, rcond=1e-13, hermitian=True)
    s2 = float(e @ e) / max(n - Xs.shape[1], 1)
    scale2 = norms[idx] ** -2.0
    v_white = s2 * np.diag(Ainv)[idx] * scale2
    # HAC: long-run variance of the influence series of the parameters asked for.
    u = (Xs * e[:, None]) @ Ainv[idx].T  # n × m
    n_g = int(max(3, min(n_blocks, (2 * n) // max(period_samples, 1))))
    lag = _andrews_lag(u, cap=max(1, n // n_g // 2))
    v_hac = np.maximum(np.diag(_parzen_lrv(u, lag)) * scale2, 1e-3 * v_white)
    ratio = v_hac / np.where(v_white > 0.0, v_white, 1.0)
    # Block-jackknife check: linearised delete-one-block estimates against their expected spread.
    z2 = np.zeros((n_g, len(idx)))
    edges = np.linspace(0, n, n_g + 1).astype(int)
    for g in range(n_g):
        Xg, eg = Xs[edges[g] : edges[g + 1]], e[edges[g] : edges[g + 1]]
        Ag_inv = np.linalg.pinv(A - Xg.T @ Xg, rcond=1e-11, hermitian=True)
        delta = Ag_inv[idx] @ (Xg.T @ eg)
        e0 = s2 * (np.diag(Ag_inv)[idx] - np.diag(Ainv)[idx]) * ratio
        z2[g] = np.where(e0 > 0.0, delta**2 / np.where(e0 > 0.0, e0, 1.0), 0.0)
    infl = np.maximum(1.0, z2.mean(axis=0))
    return _Uncertainty(np.sqrt(v_hac * infl), np.sqrt(v_hac), ratio, lag, n_g)


def estimate_mode(
    y,
    fs_hz: float,
    *,
    t0_s: float = 0.0,
    band_hz: tuple[float, float] = (0.5, 20.0),
    order: int | None = None,
    confidence: float = 0.95,
    trend_order: int = 1,
    min_periods: float = 3.0,
    max_modes: int = 6,
    n_blocks: int = 8,
) -> ModeEstimate:
    """The dominant mode of ``y`` (1-D, at ``fs_hz``) in ``band_hz``, with intervals.

    Settings and their ranges: docs/analysis.md. ModalError: bad input or fewer than
    ``min_periods`` periods; NoModeError: no oscillatory mode in the band (e.g. noise)."""
    fs = _real("fs_hz", fs_hz, "a finite number > 0 [Hz]", lambda v: math.isfinite(v) and v > 0)
    arr = _check_signal(y)
    t0 = _real("t0_s", t0_s, "a finite number [s]", math.isfinite)
    band = _check_band(band_hz, fs / 2.0)
    if order is not None and (
        isinstance(order, bool) or not isinstance(order, numbers.Integral) or order < 2
    ):
        raise ModalError(f"order must be None or an integer >= 2, got {order!r}")
    conf = _real("confidence", confidence, "in (0, 1)", lambda v: 0.0 < v < 1.0)
    trend_order = _integer("trend_order", trend_order, 0, 3)
    min_periods = _real("min_periods", min_periods, "in [1, 100]", lambda v: 1.0 <= v <= 100.0)
    max_modes = _integer("max_modes", max_modes, 1, 50)
    n_blocks = _integer("n_blocks", n_blocks, 3, 1000)
    n = arr.size
    n_min = max(_MIN_SAMPLES, math.ceil(min_periods * fs / band[1]))
    if n < n_min:
        raise ModalError(
            f"y must have at least {n_min} samples ({min_periods:g} periods of band_hz[1] = "
            f"{band[1]:g} Hz at fs_hz = {fs:g} Hz), got {n}"
        )

    # 1. Initial poles: pencil on the low-passed signal without the filter's edge transients.
    y_lp, q, edge = _lowpass(arr, fs, band[1])
    max_order = 2 * (2 * max_modes + 2)
    s_all, k_used, fd = _pencil(y_lp[edge : n - edge], fs, q, order, max_order, trend_order)
    span_full = (n - 1) / fs
    osc, real = _split_poles(s_all, fd, span_full)
    osc, real, _ = _prune(osc, real, np.ones(len(osc) + len(real)), 0.0, span_full, fs)

    # 2. Energies on the raw record, the dominant mode.
    tau_full = np.arange(n) / fs - span_full / 2.0
    full = _Model(tau_full, span_full / 2.0, trend_order, len(osc), len(real))
    th = _pack(osc, real)
    energy = full.mode_energy(th, full.solve(th, arr)[1])
    i_dom = _dominant(osc, energy, band)
    if i_dom is None:
        raise NoModeError(
            f"no oscillatory mode found in band_hz = ({band[0]:g}, {band[1]:g}) Hz "
            f"(pencil order {k_used})"
        )
    s_dom, w_dom = osc[i_dom]
    f_dom = w_dom / _TWO_PI
    periods = span_full * f_dom
    if periods < min_periods:
        raise ModalError(
            f"window of {span_full:.3g} s holds {periods:.2f} periods of the {f_dom:.3g} Hz "
            f"dominant mode; need at least {min_periods:g} periods: a window of at least "
            f"{min_periods / f_dom:.3g} s"
        )
    n_o = len(osc)
    e_dom = energy[i_dom]
    o_rank = [i for i in np.argsort(-energy[:n_o]) if i != i_dom]
    osc_sel = [osc[i_dom]] + [osc[i] for i in o_rank if energy[i] >= _REL_ENERGY * e_dom]
    osc_sel = osc_sel[:max_modes]
    r_rank = np.argsort(-energy[n_o:])
    real_sel = [real[i] for i in r_rank if energy[n_o + i] >= _REL_ENERGY * e_dom][:max_modes]

    # 3. Window: a whole number of dominant periods, dropping the low-energy end.
    n_win = min(n, round(math.floor(periods + 1e-9) * fs / f_dom) + 1)
    i0 = n - n_win if s_dom > 0.0 else 0
    yw = arr[i0 : i0 + n_win]
    span = (n_win - 1) / fs
    e_ref = float(np.sum((yw - yw.mean()) ** 2))
    model = _Model(np.arange(n_win) / fs - span / 2.0, span / 2.0, trend_order)

    # 4. Joint variable-projection fit, removing degenerate modes.
    for attempt in range(_MAX_REFITS):
        model.n_osc, model.n_real = len(osc_sel), len(real_sel)
        theta = _varpro_fit(model, _pack(osc_sel, real_sel), yw)
        B, a, e, _ = model.solve(theta, yw)
        energy = model.mode_energy(theta, a)
        sig, om, lam = model.unpack(theta)
        osc_fit = list(zip(sig.tolist(), om.tolist(), strict=True))
        new_o, new_r, changed = _prune(osc_fit, lam.tolist(), energy, e_ref, span, fs)
        if not new_o:
            raise NoModeError("no oscillatory mode found: the joint fit lost every mode")
        if not changed or attempt == _MAX_REFITS - 1:
            break
        osc_sel, real_sel = new_o, new_r
    osc_fit = [(s_k, abs(w_k)) for s_k, w_k in osc_fit]
    i_dom = _dominant(osc_fit, energy, band)
    if i_dom is None:
        raise NoModeError(
            f"no oscillatory mode found in band_hz = ({band[0]:g}, {band[1]:g}) Hz after the fit"
        )
    sigma, omega = osc_fit[i_dom]
    f_hz = omega / _TWO_PI

    # Uncertainty of the dominant (σ, ω).
    idx = [2 * i_dom, 2 * i_dom + 1]
    unc = _uncertainty(model, theta, a, B, e, idx, n_blocks, round(fs / f_hz))
    floor = _SE_FLOOR_REL * math.hypot(sigma, omega)
    se = np.maximum(unc.se, floor)
    inflation = float(se[0] / max(unc.se_hac[0], floor))
    zq = float(stats.norm.ppf(0.5 + conf / 2.0))
    se_sig, se_om = float(se[0]), float(se[1])

    # 5. Detection: the energy the dominant mode explains, in units of the noise at its frequency.
    keep = np.ones(B.shape[1], dtype=bool)
    keep[idx] = False
    e_without = _scaled_lstsq(B[:, keep], yw)[1]
    rss = float(e @ e)
    dof = max(n_win - B.shape[1] - theta.size, 1)
    noise = rss / dof * max(float(np.max(unc.hac_over_white)), 1.0)
    detect = (float(e_without @ e_without) - rss) / noise if noise > 0.0 else math.inf
    if detect < _DETECT_THRESHOLD:
        raise NoModeError(
            f"no oscillatory mode found: the best {f_hz:.3g} Hz mode explains only "
            f"{detect:.1f} noise variances (the detection threshold is {_DETECT_THRESHOLD:g})"
        )

    fit_r2 = 1.0 - rss / e_ref if e_ref > 0.0 else 1.0
    envelope0 = math.exp(float(np.clip(-sigma * span / 2.0, -_EXP_CLIP, _EXP_CLIP)))
    method = (
        f"matrix pencil (order {k_used} at {fd:.4g} Hz) + variable-projection least squares "
        f"({len(osc_fit)} oscillatory modes, {len(lam)} real poles, trend order {trend_order}) "
        f"+ HAC (Parzen, lag {unc.lag}) x block-jackknife check ({unc.n_blocks} blocks)"
    )
    return ModeEstimate(
        sigma_per_s=float(sigma),
        sigma_ci=(float(sigma - zq * se_sig), float(sigma + zq * se_sig)),
        f_hz=float(f_hz),
        f_ci=(float((omega - zq * se_om) / _TWO_PI), float((omega + zq * se_om) / _TWO_PI)),
        damping_ratio=float(-sigma / math.hypot(sigma, omega)),
        amplitude=float(math.hypot(a[idx[0]], a[idx[1]]) * envelope0),
        fit_r2=float(fit_r2),
        n_periods=float(span * f_hz),
        method=method,
        confidence=conf,
        sigma_se_per_s=se_sig,
        f_se_hz=se_om / _TWO_PI,
        ci_inflation=inflation,
        t_start_s=t0 + i0 / fs,
        t_stop_s=t0 + (i0 + n_win - 1) / fs,
        n_modes=len(osc_fit),
        n_real_poles=len(lam),
    )
