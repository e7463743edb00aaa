"""Stability of a loop model along rays b/m = β [1/s] through the origin of the (m, b) plane: at
loop gain k the pair is (m/k, b/k). Methods: docs/analysis.md, "Rays"."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import math
from collections.abc import Sequence

import control
import numpy as np
import scipy.linalg
import scipy.signal

from cobot_drill.analysis import arm_model as am
from cobot_drill.analysis.box import BoxPoint
from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.loop import Loop, ScalarLoop, butterworth_analog, check_pair
from cobot_drill.analysis.models import ArmLoop, LoopModel
from cobot_drill.analysis.settings import FilterSettings
from cobot_drill.control.filters import admittance_parts
from cobot_drill.run.quantities import MARGIN_CAP_DB

#: Margins are capped at ±CAP_DB [dB] (a factor of 100 on the loop gain): "at least that much".
CAP_DB = MARGIN_CAP_DB
#: Resolution of the stability scan along a ray [decades of k]; bisection refines each end.
SCAN_STEP_DEC = 0.2
N_BISECT = 12


def _groups(roots: np.ndarray) -> list[np.ndarray]:
    """Roots in sections: each complex pair, and the real ones two by two (sorted)."""
    r = np.asarray(roots, dtype=complex)
    tiny = 1e-9 * np.maximum(1.0, np.abs(r))
    out = [np.array([c, np.conj(c)]) for c in r[r.imag > tiny]]
    real = np.sort(r[np.abs(r.imag) <= tiny].real)
    return out + [real[i : i + 2].astype(complex) for i in range(0, real.size, 2)]


def _cascade(zeros: np.ndarray, poles: np.ndarray, gain: float, dt: float | None):
    """k Π(x − z)/Π(x − p) as first- and second-order sections (StateSpace; discrete with dt)."""
    pg = _groups(poles)
    room = [len(g) for g in pg]
    held: list[list[complex]] = [[] for _ in pg]
    # complex pairs first (they must share a section), then real pairs, then single zeros
    for zg in sorted(_groups(zeros), key=lambda g: (-len(g), not np.any(g.imag))):
        if len(zg) == 2 and max(room) < 2 and np.any(zg.imag):
            raise AnalysisError("cannot section the loop's zeros and poles")  # pragma: no cover
        parts = [zg] if len(zg) == 1 or max(room) >= 2 else [zg[:1], zg[1:]]
        for part in parts:
            cand = [i for i, r in enumerate(room) if r >= len(part)]
            i = min(cand, key=lambda i: abs(np.mean(pg[i]) - np.mean(part)))
            held[i].extend(part)
            room[i] -= len(part)
    sys = None
    for i, g in enumerate(pg):
        num = np.poly(held[i]).real if held[i] else np.ones(1)
        num = num * (gain if i == 0 else 1.0)
        tf = control.tf(list(num), list(np.poly(g).real), *(() if dt is None else (dt,)))
        sys = control.ss(tf) if sys is None else control.ss(tf) * sys
    return sys


class RayEngine:
    """A loop model's stability along rays (m_ref/k, β m_ref/k) per box point, batched and cached;
    ``workers`` threads share an ArmLoop's eigenvalues (LAPACK releases the GIL)."""

    def __init__(self, model: LoopModel, workers: int = 1):
        if not isinstance(model, (ScalarLoop, ArmLoop)):
            raise AnalysisError(
                f"robustness needs a ScalarLoop or an ArmLoop, got {type(model).__name__}"
            )
        self.model = model
        self.sampling = model.sampling
        self.filt = model.filt or FilterSettings.of()
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise AnalysisError(f"workers = {workers!r} must be an integer >= 1")
        self.workers = workers
        self._loops: dict[BoxPoint, Loop] = {}
        self._bases: dict[BoxPoint, tuple[np.ndarray, ...]] = {}

    def loop(self, p: BoxPoint) -> Loop:
        if p not in self._loops:
            self._loops[p] = self.model.at(p.corner, p.k_eq)  # type: ignore[union-attr]
        return self._loops[p]

    def _coefficients(self, m: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(α, γ) of M = Pa + α Bα + γ Bγ: continuous (1/m, b/m), sampled (y0, d1) of the discrete
        admittance v_k = y0 F_k (+ y1 F_k−1) − d1 v_k−1."""
        if self.sampling is None:
            return 1.0 / m, b / m
        num, pm, pb = admittance_parts(self.sampling.fs_hz, self.sampling.admittance_method)
        den0 = m * pm[0] + b * pb[0]
        return num[0] / den0, (m * pm[1] + b * pb[1]) / den0

    def basis(self, p: BoxPoint) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Pa, Bα, Bγ) of the closed-loop M = Pa + α Bα + γ Bγ at p (docs/analysis.md, "Rays")."""
        if p not in self._bases:
            scalar = isinstance(self.model, ScalarLoop)
            self._bases[p] = self._scalar_basis(p) if scalar else self._arm_basis(p)
        return self._bases[p]

    def _arm_basis(self, p: BoxPoint) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        model: ArmLoop = self.model  # type: ignore[assignment]
        k_h = min(model.k_h_max, p.k_eq)
        pairs = ((1.0, 20.0), (2.0, 20.0), (1.0, 200.0))
        if self.sampling is None:
            mats = [am.continuous_matrix(model.arm, m, b, p.corner, p.k_eq, k_h, self.filt)
                    for m, b in pairs]  # fmt: skip
        else:
            plant = am.sampled_plant(model.arm, p.corner, p.k_eq, k_h, self.sampling)
            mats = [am.sampled_matrix(model.arm, m, b, p.corner, p.k_eq, k_h, self.filt,
                                      self.sampling, plant) for m, b in pairs]  # fmt: skip
        a, g = self._coefficients(*np.array(pairs).T)
        sol = np.linalg.solve(np.column_stack([np.ones(3), a, g]), np.eye(3))
        stack = np.stack(mats)
        return tuple(np.tensordot(sol[i], stack, axes=1) for i in range(3))  # type: ignore

    def _scalar_forward(self, p: BoxPoint) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) of v_ref → −F_filt as a balanced cascade of sections (a companion form would
        spoil switching.py's Lyapunov functions)."""
        loop = self.loop(p)
        f = self.filt
        if self.sampling is None:
            n_h, d_h = butterworth_analog(f.fc_hz, f.order)
            num, den = loop.force_path()
            num = np.trim_zeros(np.asarray(num, dtype=float), "f")
            zeros = np.concatenate([np.roots(num), np.roots(n_h)])
            poles = np.concatenate([np.roots(den), np.roots(d_h), [0.0]])
            gain = num[0] / den[0] * n_h[0] / d_h[0]
            dt = None
        else:
            dt = self.sampling.dt_s
            zh, ph, kh = scipy.signal.butter(f.order, f.fc_hz, fs=self.sampling.fs_hz, output="zpk")
            zz, pz, kz = loop.sampled_plant_zpk()
            d = self.sampling.delay_samples
            zeros = np.concatenate([zh, zz, [0.0]])
            poles = np.concatenate([ph, pz, np.zeros(d), [1.0]])
            gain = kh * kz * dt
        sys = _cascade(zeros, poles, gain, dt)
        A, B, C, D = (np.asarray(x, dtype=float) for x in (sys.A, sys.B, sys.C, sys.D))
        if abs(D).max() > 1e-9 * max(1.0, abs(C).max()):
            raise AnalysisError("the loop's path from v_ref to the force is not strictly proper")
        A, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
        return A, B[:, 0] / scale, C[0] * scale

    def _scalar_basis(self, p: BoxPoint) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        A, B, C = self._scalar_forward(p)
        n = A.shape[0]
        if self.sampling is None:  # state [ξ, v]: m v̇ = −C ξ − b v
            Pa = np.zeros((n + 1, n + 1))
            Pa[:n, :n], Pa[:n, n] = A, B
            Ba = np.zeros_like(Pa)
            Ba[n, :n] = -C  # α = 1/m
            Bg = np.zeros_like(Pa)
            Bg[n, n] = -1.0  # γ = b/m
            return Pa, Ba, Bg
        # State [ξ_k, v_k−1, F_k−1]: v_k = y0 F_k + y1 F_k−1 − d1 v_k−1, F_k = −C ξ_k,
        # ξ_k+1 = A ξ_k + B v_k; y1 = c y0 (backward Euler c = 0, Tustin c = 1).
        num, _, _ = admittance_parts(self.sampling.fs_hz, self.sampling.admittance_method)
        c = num[1] / num[0]
        w = np.concatenate([B, [1.0, 0.0]])
        Pa = np.zeros((n + 2, n + 2))
        Pa[:n, :n] = A
        Pa[n + 1, :n] = -C
        Ba = np.outer(w, np.concatenate([-C, [0.0, c]]))  # α = y0
        Bg = np.outer(w, np.concatenate([np.zeros(n), [-1.0, 0.0]]))  # γ = d1
        return Pa, Ba, Bg

    def matrices(self, p: BoxPoint, m: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The closed-loop state matrices at the pairs (m, b) (any broadcastable shape)."""
        Pa, Ba, Bg = self.basis(p)
        a, g = self._coefficients(np.asarray(m, dtype=float), np.asarray(b, dtype=float))
        a, g = np.broadcast_arrays(a, g)
        return Pa + a[..., None, None] * Ba + g[..., None, None] * Bg

    def stable(self, p: BoxPoint, m_ref: float, beta: np.ndarray, logk: np.ndarray) -> np.ndarray:
        """Stability at (m_ref/k, β m_ref/k), k = 10**logk; ``beta`` (n,) and ``logk`` (n, j)."""
        beta = np.asarray(beta, dtype=float)[:, None]
        k = 10.0 ** np.asarray(logk, dtype=float)
        m = np.broadcast_to(m_ref / k, k.shape)
        b = np.broadcast_to(beta * m_ref / k, k.shape)
        if isinstance(self.model, ScalarLoop):
            return self.loop(p).charpoly.stable(m, b)
        mats = self.matrices(p, m, b).reshape(-1, *self.basis(p)[0].shape)
        parts = np.array_split(np.arange(mats.shape[0]), min(self.workers, mats.shape[0]))
        if len(parts) > 1:
            with concurrent.futures.ThreadPoolExecutor(len(parts)) as ex:
                ev = np.concatenate(list(ex.map(lambda ix: np.linalg.eigvals(mats[ix]), parts)))
        else:
            ev = np.linalg.eigvals(mats)
        ok = (np.all(np.abs(ev) < 1.0, axis=-1) if self.sampling is not None
              else np.all(ev.real < 0.0, axis=-1))  # fmt: skip
        return ok.reshape(k.shape)

    def poles(self, p: BoxPoint, m: float, b: float) -> np.ndarray:
        """Closed-loop poles [rad/s] (sampled: s = ln(z)/T of the roots, z = 0 dropped)."""
        if isinstance(self.model, ScalarLoop):
            z = self.loop(p).charpoly.roots(m, b)
        else:
            z = np.linalg.eigvals(self.matrices(p, np.array(m), np.array(b)))
        if self.sampling is None:
            return z
        z = z[np.abs(z) > 1e-12].astype(complex)
        return np.log(z) / self.sampling.dt_s

    def loop_response(self, p: BoxPoint, m: float, b: float, w_rad_s: np.ndarray) -> np.ndarray:
        """L(jω) of the loop at (m, b), closed loop ∝ 1 + L (sampled: on z = e^{jωT})."""
        w = np.asarray(w_rad_s, dtype=float)
        if isinstance(self.model, ScalarLoop):
            return self.loop(p).charpoly.loop_response(m, b, w)
        Pa, Ba, Bg = self.basis(p)
        a, g = self._coefficients(np.array(m), np.array(b))
        M0 = Pa + g * Bg
        U, S, Vt = np.linalg.svd(a * Ba)
        u, v = U[:, 0] * S[0], Vt[0]
        lam = np.exp(1j * w * self.sampling.dt_s) if self.sampling is not None else 1j * w
        eye = np.eye(M0.shape[0])
        x = np.linalg.solve(
            lam[:, None, None] * eye - M0, np.broadcast_to(u[:, None], (w.size, u.size, 1))
        )[..., 0]
        return -(x @ v)


def stable_sets(
    engine: RayEngine, p: BoxPoint, m_ref: float, beta: np.ndarray,
    span: tuple[float, float] = (-CAP_DB / 20.0, CAP_DB / 20.0), step: float = SCAN_STEP_DEC,
) -> list[np.ndarray]:  # fmt: skip
    """Per ray b/m = β at p: (n, 2) stable intervals in log10 k of (m_ref/k, β m_ref/k), scanned
    over span [decades], ends bisected (N_BISECT); ±inf at the scan's ends."""
    beta = np.atleast_1d(np.asarray(beta, dtype=float))
    n = max(2, math.ceil((span[1] - span[0]) / step) + 1)
    grid = np.linspace(span[0], span[1], n)
    st = engine.stable(p, m_ref, beta, np.broadcast_to(grid, (beta.size, n)))
    rows, cols = np.nonzero(st[:, 1:] != st[:, :-1])  # a change between cols and cols + 1
    s_in = np.where(st[rows, cols], grid[cols], grid[cols + 1])
    s_out = np.where(st[rows, cols], grid[cols + 1], grid[cols])
    for _ in range(N_BISECT if rows.size else 0):
        mid = 0.5 * (s_in + s_out)
        good = engine.stable(p, m_ref, beta[rows], mid[:, None])[:, 0]
        s_in = np.where(good, mid, s_in)
        s_out = np.where(good, s_out, mid)
    out = []
    for r in range(beta.size):
        sel = rows == r
        edges = dict(zip(cols[sel].tolist(), s_in[sel].tolist(), strict=True))
        ivs = []
        runs = np.flatnonzero(np.diff(np.concatenate([[0], st[r].astype(int), [0]])))
        for a, e in zip(runs[0::2], runs[1::2] - 1, strict=True):
            lo = -np.inf if a == 0 else edges[a - 1]
            hi = np.inf if e == n - 1 else edges[e]
            ivs.append((lo, hi))
        out.append(np.array(ivs, dtype=float).reshape(-1, 2))
    return out


def set_margin_db(intervals: np.ndarray, s: np.ndarray | float = 0.0) -> np.ndarray:
    """Signed gain margin [dB] at log10 k = s on intervals: 20·(distance to the nearest end)
    inside, negative outside, −CAP_DB if none; clipped to ±CAP_DB."""
    s = np.asarray(s, dtype=float)
    if intervals.shape[0] == 0:
        return np.full(s.shape, -CAP_DB)
    lo, hi = intervals[:, 0], intervals[:, 1]
    x = s[..., None]
    with np.errstate(invalid="ignore"):
        inside = np.minimum(hi - x, x - lo)  # > 0 inside the interval
    best = np.max(inside, axis=-1)  # inside one: its distance; else −(distance to the nearest)
    return np.clip(20.0 * best, -CAP_DB, CAP_DB)


def intersect(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The intersection of two unions of disjoint intervals (n, 2), sorted."""
    out = []
    for lo1, hi1 in a:
        for lo2, hi2 in b:
            lo, hi = max(lo1, lo2), min(hi1, hi2)
            if lo < hi:
                out.append((lo, hi))
    return np.array(sorted(out), dtype=float).reshape(-1, 2)


@dataclasses.dataclass(frozen=True)
class RayGrid:
    """Pairs (m_j, β_i m_j), β and m log-spaced and increasing; ``inside`` marks the pairs in the
    rectangle (``m_range_kg``, ``b_range_N_s_per_m``) the grid covers."""

    beta_per_s: np.ndarray
    m_kg: np.ndarray
    m_range_kg: tuple[float, float]
    b_range_N_s_per_m: tuple[float, float]

    @classmethod
    def covering(cls, m_range_kg: tuple[float, float], b_range_N_s_per_m: tuple[float, float],
                 n_beta: int = 61, n_m: int = 61) -> RayGrid:  # fmt: skip
        """Rays and masses covering [m_lo, m_hi] × [b_lo, b_hi] (log-spaced)."""
        (m_lo, m_hi), (b_lo, b_hi) = m_range_kg, b_range_N_s_per_m
        check_pair(np.array([m_lo, m_hi]), np.array([b_lo, b_hi]))
        if not (m_hi > m_lo and b_hi > b_lo):
            raise AnalysisError(f"ranges m {m_range_kg!r} kg, b {b_range_N_s_per_m!r} N·s/m "
                                "must be (low, high) with low < high")  # fmt: skip
        for name, n in (("n_beta", n_beta), ("n_m", n_m)):
            if isinstance(n, bool) or not isinstance(n, int) or n < 2:
                raise AnalysisError(f"{name} = {n!r} must be an integer >= 2")
        return cls(np.geomspace(b_lo / m_hi, b_hi / m_lo, n_beta), np.geomspace(m_lo, m_hi, n_m),
                   (float(m_lo), float(m_hi)), (float(b_lo), float(b_hi)))  # fmt: skip

    @property
    def b(self) -> np.ndarray:
        """(n_β, n_m) dampings [N·s/m]."""
        return self.beta_per_s[:, None] * self.m_kg[None, :]

    @property
    def m(self) -> np.ndarray:
        """(n_β, n_m) masses [kg]."""
        return np.broadcast_to(self.m_kg[None, :], (self.beta_per_s.size, self.m_kg.size))

    @property
    def inside(self) -> np.ndarray:
        b_lo, b_hi = self.b_range_N_s_per_m
        return (self.b >= b_lo * (1 - 1e-12)) & (self.b <= b_hi * (1 + 1e-12))

    @property
    def m_ref_kg(self) -> float:
        return math.sqrt(self.m_kg[0] * self.m_kg[-1])

    def s(self, m: np.ndarray | float) -> np.ndarray:
        """log10(m_ref/m): the position along a ray in decades of gain."""
        return np.log10(self.m_ref_kg / np.asarray(m, dtype=float))

    @property
    def span(self) -> tuple[float, float]:
        """The scan's span in log10 k: the grid's masses ± the margin cap."""
        s = self.s(self.m_kg)
        return float(s.min() - CAP_DB / 20.0), float(s.max() + CAP_DB / 20.0)


@dataclasses.dataclass(frozen=True)
class Ray:
    """One ray's stable intervals in log10 k per box point; robust: their intersection, (n, 2)."""

    beta_per_s: float
    points: tuple[BoxPoint, ...]
    sets: tuple[np.ndarray, ...]
    robust: np.ndarray

    def margins_db(self, s: np.ndarray) -> np.ndarray:
        """(n_points, len(s)) the signed margin at each box point."""
        return np.stack([set_margin_db(iv, s) for iv in self.sets])

    def worst_db(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The worst-case margin [dB] at positions ``s`` and the index of its box point."""
        mg = self.margins_db(np.atleast_1d(s))
        i = np.argmin(mg, axis=0)
        return mg[i, np.arange(mg.shape[1])], i

    def highest_s(self, margin_db: float, s_lo: float, s_hi: float) -> float | None:
        """The largest s in [s_lo, s_hi] (the lightest pair) inside the robust set at distance
        >= margin_db/20 from its ends, i.e. worst-case margin >= margin_db (None: none)."""
        r = margin_db / 20.0
        ends = []  # per robust interval, its highest s meeting the margin
        for lo, hi in self.robust:
            a, c = max(lo + r, s_lo), min(hi - r, s_hi)
            if a <= c:
                ends.append(c)
        return float(max(ends)) if ends else None


def ray(engine: RayEngine, beta: float, points: Sequence[BoxPoint], m_ref: float,
        span: tuple[float, float]) -> Ray:  # fmt: skip
    """The :class:`Ray` b/m = ``beta`` [1/s] over ``points``."""
    return rays(engine, np.array([beta]), points, m_ref, span)[0]


def rays(engine: RayEngine, beta: np.ndarray, points: Sequence[BoxPoint], m_ref: float,
         span: tuple[float, float]) -> list[Ray]:  # fmt: skip
    """:func:`ray` for many ratios at once (batched per box point)."""
    per_point = [stable_sets(engine, p, m_ref, beta, span) for p in points]
    out = []
    for i, bt in enumerate(np.asarray(beta, dtype=float)):
        sets = tuple(pp[i] for pp in per_point)
        out.append(Ray(float(bt), tuple(points), sets, functools.reduce(intersect, sets)))
    return out
