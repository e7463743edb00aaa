"""The scalar admittance loop along the axis: a :class:`Loop` gives χ, L, T, poles and margins.

F_int → H → Y → v_ref → G → v, Z_eq = (m_eq s² + b_eq s + k_eq)/s; T = G Y/(1 + G Y H Z_eq) (paper
eq. closedLoopTF), χ = m p_m + b p_b + q, continuous or sampled (docs/analysis.md)."""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable

import control
import numpy as np
import scipy.signal

from cobot_drill import lti
from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.hurwitz import hurwitz_stable
from cobot_drill.analysis.plant import Plant
from cobot_drill.analysis.sampled import sampled_impedance
from cobot_drill.analysis.settings import MAX_SAMPLED_FS_HZ, Bounds, FilterSettings, Sampling
from cobot_drill.control.filters import admittance_digital, admittance_parts, butterworth_digital

__all__ = [
    "GM_CAP", "MAX_SAMPLED_FS_HZ", "NO_TERMS", "CharPoly", "Corner", "Loop", "LoopTerms",
    "ScalarLoop", "admittance_digital", "butterworth_analog", "butterworth_digital",
    "check_corners", "check_pair", "corners_from_bounds", "first_stable_b", "sampled_controller",
]  # fmt: skip

#: Gain margins are searched in [1/GM_CAP, GM_CAP] (20·log10(GM_CAP) dB means "at least").
GM_CAP = 1000.0


def _positive(name: str, value: float, unit: str, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise AnalysisError(f"{name} must be a number [{unit}], got {value!r}")
    if not (math.isfinite(value) and (value > 0.0 or (allow_zero and value == 0.0))):
        raise AnalysisError(
            f"{name} = {value!r} must be finite and {'>=' if allow_zero else '>'} 0 [{unit}]"
        )
    return float(value)


def check_pair(m: np.ndarray | float, b: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """m [kg], b [N*s/m] (arrays allowed) as arrays; AnalysisError unless finite and > 0."""
    out = []
    for name, val, unit in (("m", m, "kg"), ("b", b, "N*s/m")):
        arr = np.asarray(val, dtype=float) if not isinstance(val, bool) else None
        if arr is None or not np.all(np.isfinite(arr)) or not np.all(arr > 0.0):
            raise AnalysisError(f"{name} = {val!r} must be finite and > 0 [{unit}]")
        out.append(arr)
    return out[0], out[1]


def first_stable_b(
    ok: Callable[[float], bool], b_max: float = 5000.0, n: int = 200, tol: float = 1e-3,
    scan: Callable[[np.ndarray], np.ndarray] | None = None,
) -> float | None:  # fmt: skip
    """Lowest b [N·s/m] with ok(b): first of n in (0, b_max], bisected to tol; None if none."""
    # scan: ok of all n at once (then b = tol is tried first below the first stable value)
    bs = np.linspace(b_max / n, b_max, n)
    if scan is None:
        i = next((k for k, bv in enumerate(bs) if ok(float(bv))), None)
    else:
        st = scan(bs)
        i = int(np.argmax(st)) if st.any() else None
    if i is None:
        return None
    if i == 0 and scan is not None and ok(tol):
        return float(tol)
    lo, hi = (0.0, float(bs[0])) if i == 0 else (float(bs[i - 1]), float(bs[i]))
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if ok(mid):
            hi = mid
        else:
            lo = mid
    return hi


@dataclasses.dataclass(frozen=True)
class Corner:
    """One (m_eq [kg], b_eq [N*s/m]) of the human, both >= 0 (a corner of the paper's bounds)."""

    m_eq: float
    b_eq: float

    def __post_init__(self) -> None:
        _positive("m_eq", self.m_eq, "kg", allow_zero=True)
        _positive("b_eq", self.b_eq, "N*s/m", allow_zero=True)

    @property
    def label(self) -> str:
        """E.g. ``"m_eq=5 kg, b_eq=41 N·s/m"``."""
        return f"m_eq={self.m_eq:g} kg, b_eq={self.b_eq:g} N·s/m"


@dataclasses.dataclass(frozen=True)
class LoopTerms:
    """What the simulated robot adds to the paper's loop (docs/analysis.md, "Loop terms"); the
    defaults are the paper's."""

    m_tool_kg: float = 0.0  # tool mass beyond the force sensor
    # the arm's C(s) = n_C/d_C along the axis [m/N], (num, den) descending, or None
    compliance: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    contact_stiffness_n_per_m: float = math.inf  # the contact in series with k_eq (inf: rigid)
    m_env_kg: float = 0.0  # environment mass moving with the tip, added to m_eq

    def __post_init__(self) -> None:
        _positive("m_tool_kg", self.m_tool_kg, "kg", allow_zero=True)
        _positive("m_env_kg", self.m_env_kg, "kg", allow_zero=True)
        if not self.contact_stiffness_n_per_m > 0:
            raise AnalysisError("contact_stiffness_n_per_m must be > 0 (inf: a rigid contact)")
        if self.compliance is not None:
            num, den = (np.asarray(p, dtype=float) for p in self.compliance)
            if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den)) and den.size and den[0]):
                raise AnalysisError("compliance must be (num, den) of finite coefficients")
            if len(num) > len(den):
                raise AnalysisError("compliance C(s) must be proper")
            if np.any(np.roots(den).real >= 0):
                raise AnalysisError("compliance C(s) must be stable")
            c0 = num[-1] / den[-1]
            if not c0 > 0:
                raise AnalysisError(f"compliance C(0) = {c0:.3g} m/N must be > 0")
            object.__setattr__(self, "compliance", (tuple(num.tolist()), tuple(den.tolist())))


NO_TERMS = LoopTerms()


def butterworth_analog(fc_hz: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Analog Butterworth low pass H(s) with cut-off ``fc_hz`` [Hz]: (num, den) in powers of s."""
    _positive("fc_hz", fc_hz, "Hz")
    num, den = scipy.signal.butter(order, 2.0 * np.pi * fc_hz, btype="low", analog=True)
    return np.atleast_1d(num).astype(float), np.asarray(den, dtype=float)


def sampled_controller(
    filt: FilterSettings, s: Sampling, m: float, b: float
) -> tuple[control.StateSpace, ...]:
    """(H_d, Y_d, z^−d, I) as the controller runs them, I: x_ref,k = x_ref,k−1 + T v_ref,k."""
    t = s.dt_s
    h = control.ss(lti.tf(*butterworth_digital(filt.fc_hz, s.fs_hz, filt.order), dt=t))
    y = control.ss(lti.tf(*admittance_digital(m, b, s.fs_hz, s.admittance_method), dt=t))
    delay = control.ss(lti.tf([1.0], np.pad([1.0], (0, s.delay_samples)), dt=t))
    return h, y, delay, control.ss(lti.tf([t, 0.0], [1.0, -1.0], dt=t))


def _pad(*polys: np.ndarray) -> list[np.ndarray]:
    n = max(len(p) for p in polys)
    return [np.pad(np.asarray(p, dtype=float), (n - len(p), 0)) for p in polys]


@dataclasses.dataclass(frozen=True)
class CharPoly:
    """χ(m, b) = m·p_m + b·p_b + q of one :class:`Loop`: equal-length coefficients, descending.

    In s (continuous), or for the sampled loop (``discrete``, period ``dt_s`` [s]) in
    w = (z − 1)/(z + 1), those of (1 − w)^n χ((1 + w)/(1 − w)) (docs/analysis.md)."""

    p_m: np.ndarray
    p_b: np.ndarray
    q: np.ndarray
    discrete: bool = False
    dt_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("p_m", "p_b", "q"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def coefficients(self, m: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
        """χ's coefficients at broadcastable m [kg], b [N*s/m]: shape (..., n + 1)."""
        m = np.asarray(m, dtype=float)[..., None]
        b = np.asarray(b, dtype=float)[..., None]
        return m * self.p_m + b * self.p_b + self.q

    def stable(
        self, m: np.ndarray | float, b: np.ndarray | float, gain: np.ndarray | float = 1.0
    ) -> np.ndarray:
        """Stability at (m, b) with the loop gain times ``gain`` (= m and b divided by it)."""
        m, b = np.broadcast_arrays(np.asarray(m, dtype=float), np.asarray(b, dtype=float))
        c = self.coefficients(m, b) + (np.asarray(gain, dtype=float)[..., None] - 1.0) * self.q
        # Scale s = α s' (α = 2π·5 rad/s; in w, α T/2 ≈ the same frequency) to balance the
        # coefficients; the roots scale by a positive factor, so their half plane does not change.
        n = c.shape[-1] - 1
        alpha = 2.0 * np.pi * 5.0 * (self.dt_s / 2.0 if self.discrete else 1.0)
        c = c * alpha ** np.arange(n, -1, -1.0)
        return hurwitz_stable(c / np.max(np.abs(c), axis=-1, keepdims=True))

    def roots(self, m: float, b: float) -> np.ndarray:
        """Roots of χ at one (m, b): s [rad/s], or z for the sampled loop (numpy.roots)."""
        r = np.roots(self.coefficients(m, b))
        return (1.0 + r) / (1.0 - r) if self.discrete else r

    def gain_margin_db(
        self, m: np.ndarray | float, b: np.ndarray | float, n_scan: int = 61, n_bisect: int = 20
    ) -> np.ndarray:
        """Gain margin [dB] (batched; scan, bisection in k), ≤ 20·log10(GM_CAP), NaN if unstable."""
        m, b = np.broadcast_arrays(np.asarray(m, dtype=float), np.asarray(b, dtype=float))
        nominal = self.stable(m, b)
        cap = math.log10(GM_CAP)
        margins = []
        for sign in (1.0, -1.0):  # log10 k from 0 towards +cap, and towards −cap
            grid = np.linspace(0.0, cap, n_scan)[1:]
            found = np.zeros(m.shape, dtype=bool)
            lo = np.zeros(m.shape)
            hi = np.full(m.shape, cap)
            prev = np.zeros(m.shape)
            for x in grid:
                st = self.stable(m, b, gain=10.0 ** (sign * x))
                new = ~found & ~st
                lo = np.where(new, prev, lo)
                hi = np.where(new, x, hi)
                found |= new
                prev = np.where(found, prev, x)
            for _ in range(n_bisect):
                mid = 0.5 * (lo + hi)
                st = self.stable(m, b, gain=10.0 ** (sign * mid))
                lo = np.where(found & st, mid, lo)
                hi = np.where(found & ~st, mid, hi)
            margins.append(np.where(found, hi, cap) * 20.0)
        out = np.minimum(margins[0], margins[1])
        return np.where(nominal, out, np.nan)

    def loop_response(self, m: float, b: float, w_rad_s: np.ndarray) -> np.ndarray:
        """L = q/(m p_m + b p_b) at s = jω (sampled: z = e^{jωT}); the closed loop is ∝ 1 + L."""
        w = np.asarray(w_rad_s, dtype=float)
        x = 1j * (np.tan(w * self.dt_s / 2.0) if self.discrete else w)
        return lti.evaluate(lti.tf(self.q, m * self.p_m + b * self.p_b), x)


def _to_w(roots: np.ndarray, gain: float) -> np.ndarray:
    """w-polynomial of gain·Π(z − r_i) under z = (1 + w)/(1 − w), times (1 − w)^deg (real)."""
    p = np.array([gain], dtype=complex)
    for r in roots:
        p = np.polymul(p, [1.0 + r, 1.0 - r])  # (1 + w) − r (1 − w)
    return p.real


def check_corners(corners: tuple[Corner, ...] | None) -> tuple[Corner, ...]:
    """``corners``, default the paper's four; AnalysisError if empty."""
    corners = corners if corners is not None else corners_from_bounds()
    if not corners:
        raise AnalysisError("corners must hold at least one (m_eq, b_eq) corner")
    return corners


def _one_minus_w(k: int) -> np.ndarray:
    """(1 − w)^k as a w-polynomial."""
    p = np.ones(1)
    for _ in range(k):
        p = np.polymul(p, [-1.0, 1.0])
    return p


def corners_from_bounds(bounds: Bounds | None = None) -> tuple[Corner, ...]:
    """The four corners (m_eq, b_eq) ∈ {0, m_h_max} × {0, b_h_max} (paper: {0, 5} × {0, 41})."""
    bounds = bounds or Bounds()
    return tuple(
        Corner(m_eq=m_eq, b_eq=b_eq)
        for m_eq in (0.0, bounds.m_h_max)
        for b_eq in (0.0, bounds.b_h_max)
    )


@dataclasses.dataclass(frozen=True, eq=False)
class Loop:
    """The scalar loop at one corner and k_eq [N/m]: χ, L, T and their poles at (m, b).

    ``filt`` None: the controller's filter, ``sampling`` None: continuous time, ``terms`` None:
    the paper's loop; AnalysisError: k_eq not finite and > 0, sampled fc at or above Nyquist."""

    plant: Plant
    corner: Corner
    k_eq: float
    filt: FilterSettings | None = None
    sampling: Sampling | None = None
    terms: LoopTerms | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "k_eq", _positive("k_eq", self.k_eq, "N/m"))
        object.__setattr__(self, "filt", self.filt or FilterSettings.of())
        object.__setattr__(self, "terms", self.terms or NO_TERMS)
        s, f = self.sampling, self.filt
        if s is not None and f.fc_hz >= s.fs_hz / 2.0:
            raise AnalysisError(
                f"fc_hz = {f.fc_hz} must be below the Nyquist frequency {s.fs_hz / 2} Hz"
            )

    def _arm(self) -> tuple[np.ndarray, np.ndarray, list[float]]:
        """(d_C, d_C + n_C P, the sensed impedance): X = G d_C/(d_C + n_C P) X_ref."""
        t = self.terms
        assert t is not None
        k_c = t.contact_stiffness_n_per_m
        k = self.k_eq if math.isinf(k_c) else self.k_eq * k_c / (self.k_eq + k_c)
        m_eq = self.corner.m_eq + t.m_env_kg
        if t.compliance is None:
            d_c = a_c = np.ones(1)
        else:
            n_c, d_c = (np.asarray(p, dtype=float) for p in t.compliance)
            a_c = np.polyadd(d_c, np.polymul(n_c, [m_eq, self.corner.b_eq, k]))
        return d_c, a_c, [m_eq + t.m_tool_kg, self.corner.b_eq, k]

    def force_path(self) -> tuple[np.ndarray, np.ndarray]:
        """Z_c(s) = (m_eq' s² + b_eq s + k_eq)·G'(s), (num, den): reference → −sensed force."""
        d_c, a_c, sensed = self._arm()
        return np.polymul(np.polymul(self.plant.num, d_c), sensed), np.polymul(self.plant.den, a_c)

    def sampled_plant_zpk(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(zeros, poles, gain) of the sampled plant Z_d(z), F_k = −Z_d x_ref,k."""
        s = self.sampling
        if s is None:
            raise AnalysisError("the sampled plant needs a sampled loop (sampling is None)")
        return sampled_impedance(*self.force_path(), s)

    @functools.cached_property
    def charpoly(self) -> CharPoly:
        """χ = (m s + b)·s·d_H·d_G·(d_C + n_C P) + n_G·n_H·d_C·(P + m_tool s²), or sampled in w."""
        if self.sampling is not None:
            return self._sampled_charpoly()
        n_h, d_h = butterworth_analog(self.filt.fc_hz, self.filt.order)  # type: ignore[union-attr]
        d_c, a_c, sensed = self._arm()
        base = np.polymul(np.polymul(np.polymul(self.plant.den, d_h), a_c), [1.0, 0.0])
        q = np.polymul(np.polymul(np.polymul(self.plant.num, n_h), d_c), sensed)
        p_m, p_b, q = _pad(np.polymul(base, [1.0, 0.0]), base, q)
        return CharPoly(p_m=p_m, p_b=p_b, q=q, discrete=False)

    def _sampled_charpoly(self) -> CharPoly:
        """χ of the sampled loop in w, factor by factor (docs/analysis.md, "The sampled loop")."""
        sampling, filt = self.sampling, self.filt
        assert sampling is not None and filt is not None
        t = sampling.dt_s
        wc = 2.0 * np.pi * filt.fc_hz
        # H_d(z) = H(s = K w), K = ωc / tan(ωc T/2) (bilinear with prewarping); (1−w)^2 cancels.
        n_ha, d_ha = butterworth_analog(filt.fc_hz, filt.order)
        kw = wc / np.tan(wc * t / 2.0)
        scale = kw ** np.arange(len(d_ha) - 1, -1, -1.0)
        d_h = d_ha * scale
        n_h = np.pad(n_ha, (len(d_ha) - len(n_ha), 0)) * scale
        # Z_d = N/D from its zeros, poles and gain; both as forms of the same degree in w.
        zeros, poles, gain = self.sampled_plant_zpk()
        n_z = _to_w(zeros, gain)
        d_z = _to_w(poles, 1.0)
        n_z = np.polymul(n_z, _one_minus_w(len(poles) - len(zeros)))
        # Y_d = n_y/(m p_m + b p_b) and I·E, mapped by hand (z = (1+w)/(1−w), times (1−w)^deg).
        one_p = np.array([1.0, 1.0])  # 1 + w
        two_w = np.array([2.0, 0.0])  # (z − 1)(1 − w) = 2w
        if sampling.admittance_method == "backward_euler":  # T z / ((m + bT) z − m)
            n_y, pm_y, pb_y = t * one_p, two_w, t * one_p
        elif sampling.admittance_method == "tustin":  # (z + 1) / (m (2/T)(z − 1) + b (z + 1))
            two = 2.0 * np.array([0.0, 1.0])
            n_y, pm_y, pb_y = two, (2.0 / t) * two_w, two
        else:
            admittance_parts(sampling.fs_hz, sampling.admittance_method)  # raises FilterError
        # The integrator x_ref,k = x_ref,k−1 + T v_k, T z/(z − 1) = T (1 + w)/(2 w), and Z_d.
        n_ie = np.polymul(t * one_p, n_z)
        d_ie = np.polymul(two_w, d_z)
        d = sampling.delay_samples
        d_delay = np.poly(-np.ones(d)) if d else np.ones(1)
        n_delay = _one_minus_w(d)
        # z^-d = (1 − w)^d / (1 + w)^d: (1 + w)^d in the denominator, (1 − w)^d in the numerator.
        d_rest = np.polymul(np.polymul(d_h, d_ie), d_delay)
        n_rest = np.polymul(np.polymul(n_h, n_ie), n_delay)
        p_m, p_b, q = _pad(
            np.polymul(pm_y, d_rest), np.polymul(pb_y, d_rest), np.polymul(n_y, n_rest)
        )
        return CharPoly(p_m=p_m, p_b=p_b, q=q, discrete=True, dt_s=t)

    def stable(
        self, m: np.ndarray | float, b: np.ndarray | float, gain: np.ndarray | float = 1.0
    ) -> np.ndarray:
        """Stability at (m, b) (batched), the loop gain times ``gain``: every root of χ stable."""
        m, b = check_pair(m, b)
        return self.charpoly.stable(m, b, gain)

    def poles(self, m: float, b: float) -> np.ndarray:
        """The closed loop's poles [rad/s]: roots of χ, or s = ln(z)/T of the sampled roots z."""
        check_pair(m, b)
        r = self.charpoly.roots(m, b)
        if self.charpoly.discrete:
            r = np.log(r.astype(complex)) / self.charpoly.dt_s
        return r

    def _blocks(self, m: float, b: float) -> tuple:
        """(forward, feedback, L): continuous (G' Y, H Z_s, G' Y H Z_s) as tf, sampled (z^−d Y_d,
        H_d Z_d I, Z_d I z^−d Y_d H_d) as StateSpace (a degree-12 ratio loses roots near z = 1)."""
        m, b = (float(x) for x in check_pair(m, b))
        filt = self.filt
        assert filt is not None
        if self.sampling is None:
            d_c, a_c, sensed = self._arm()
            gy = self.plant.tf() * control.tf(list(d_c), list(a_c)) * control.tf([1.0], [m, b])
            h = lti.tf(*butterworth_analog(filt.fc_hz, filt.order))
            z = control.tf(sensed, [1.0, 0.0])
            return gy, h * z, gy * h * z
        h, y, delay, integ = sampled_controller(filt, self.sampling, m, b)
        z_d = control.ss(control.zpk(*self.sampled_plant_zpk(), dt=self.sampling.dt_s))
        zi, dy = z_d * integ, delay * y  # F_k = −Z_d x_ref,k
        return dy, h * zi, zi * dy * h

    def loop_gain(self, m: float, b: float) -> control.TransferFunction | control.StateSpace:
        """L = G' Y H Z_s (TransferFunction), or the sampled Z_d·I·z^−d·Y_d·H_d (StateSpace)."""
        return self._blocks(m, b)[2]

    def closed_loop(self, m: float, b: float) -> control.TransferFunction | control.StateSpace:
        """T = G' Y/(1 + G' Y H Z_s), F_h → v, uncancelled (poles = roots of χ); sampled: a force
        added to the filtered force → v_ref,k, z^−d Y_d/(1 + L)."""
        return control.feedback(*self._blocks(m, b)[:2])

    def margins(self, m: float, b: float) -> lti.Margins:
        """Gain and phase margins of L (python-control, :func:`cobot_drill.lti.margins`)."""
        return lti.margins(self.loop_gain(m, b))

    def gain_margin_db(self, m: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
        """Gain margin [dB] by the Routh test of χ (batched)."""
        return self.charpoly.gain_margin_db(m, b)


@dataclasses.dataclass(frozen=True)
class ScalarLoop:
    """The scalar loop over corners and stiffnesses (a LoopModel); :meth:`at` gives a Loop."""

    plant: Plant
    terms: LoopTerms = dataclasses.field(default_factory=LoopTerms)
    filt: FilterSettings | None = None
    sampling: Sampling | None = None
    label: str = ""

    def at(self, corner: Corner, k_eq: float) -> Loop:
        return Loop(self.plant, corner, k_eq, self.filt, self.sampling, self.terms)

    def poles(self, m: float, b: float, corner: Corner, k_eq: float) -> np.ndarray:
        return self.at(corner, k_eq).poles(m, b)

    def stable(self, m: float, b: float, corner: Corner, k_eq: float) -> bool:
        return bool(self.at(corner, k_eq).stable(m, b))

    def stable_grid(self, m: np.ndarray, b: np.ndarray, corner: Corner, k_eq: float) -> np.ndarray:
        """Stability over the grid m × b, bool (n_m, n_b)."""
        mm, bb = np.meshgrid(m, b, indexing="ij")
        return self.at(corner, k_eq).charpoly.stable(mm, bb)

    def lowest_stable_b(
        self, m: float, corners: tuple[Corner, ...] | None, k_eq: float, b_max: float = 5000.0,
        n: int = 2001, tol: float = 1e-3,
    ) -> float | None:  # fmt: skip
        """Lowest b [N*s/m] stable at every corner at m [kg] (:func:`first_stable_b`), or None."""
        check_pair(m, b_max)
        polys = [self.at(c, k_eq).charpoly for c in check_corners(corners)]

        def scan(bv: np.ndarray) -> np.ndarray:  # stable at every corner
            return np.all([p.stable(np.full(np.shape(bv), float(m)), bv) for p in polys], axis=0)

        return first_stable_b(lambda bv: bool(scan(np.array([bv]))[0]), b_max, n, tol, scan)
