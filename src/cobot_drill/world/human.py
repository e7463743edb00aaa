"""The scripted operator at the drill's handle, at 1 kHz: F_h = F_vol + k_h (x_plan - x) +
b_h (v_plan - v) + F_tremor [N] along base x (docs/operator.md; ``scenarios/human.toml``)."""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
from collections.abc import Sequence

import mujoco
import numpy as np
from scipy import signal

from cobot_drill.analysis.settings import Bounds
from cobot_drill.config import Checked, load_sectioned, param
from cobot_drill.run.kernels import kernel


class Phase(enum.IntEnum):
    """Task phase as the operator perceives it."""

    DRIVING = 0
    PENETRATION = 1
    WITHDRAWAL = 2
    DONE = 3
    RELEASED = 4


@dataclasses.dataclass(frozen=True)
class ReleaseParams(Checked):
    """Scheduled release of the handle."""

    mode: str = param("none", choices=("none", "time", "depth"))
    at: float = param(0.0, lo=0.0, unit="s or m")


#: Physical ranges of the passive arm impedance (beyond them no human arm: an error; beyond the
#: analysis' bounds is allowed, docs/operator.md).
M_H_MAX_KG, B_H_MAX_N_S_PER_M, K_H_MAX_N_PER_M = 50.0, 1000.0, 1e4


@dataclasses.dataclass(frozen=True)
class HumanParams(Checked):
    """Operator parameters (``scenarios/human.toml``); :meth:`beyond_bounds` says how far m_h,
    b_h, k_h lie beyond the analysis' bounds."""

    m_h: float = param(2.0, lo=0.0, hi=M_H_MAX_KG, unit="kg")
    b_h: float = param(20.0, lo=0.0, hi=B_H_MAX_N_S_PER_M, unit="N*s/m")
    k_h: float = param(401.0, lo=0.0, hi=K_H_MAX_N_PER_M, unit="N/m")
    reaction_delay_s: float = param(0.18, lo=0.0, hi=1.0, unit="s")
    proprioceptive_delay_s: float = param(0.05, lo=0.0, hi=1.0, unit="s")
    kp_N_per_m: float = param(2500.0, lo=0.0, hi=1e5, unit="N/m")
    ki_N_per_m_s: float = param(500.0, lo=0.0, hi=1e5, unit="N/(m*s)")
    kd_N_s_per_m: float = param(150.0, lo=0.0, hi=1e4, unit="N*s/m")
    muscle_time_constant_s: float = param(0.04, lo=0.001, hi=1.0, unit="s")
    max_force_N: float = param(50.0, lo=1.0, hi=500.0, unit="N")
    drive_duration_s: float = param(2.5, lo=0.2, hi=60.0, unit="s")
    approach_gap_m: float = param(0.008, lo=0.0, hi=0.05, unit="m")
    approach_speed_m_per_s: float = param(0.004, lo=1e-4, hi=0.1, unit="m/s")
    push_force_N: float = param(35.0, lo=0.0, hi=300.0, unit="N")
    push_ramp_s: float = param(0.3, lo=0.0, hi=5.0, unit="s")
    target_depth_m: float = param(0.005, lo=0.0005, hi=0.1, unit="m")
    anticipation_s: float = param(0.10, lo=0.0, hi=1.0, unit="s")
    ease_off_s: float = param(0.6, lo=0.0, hi=5.0, unit="s")
    depth_tolerance_m: float = param(0.0003, lo=0.0, hi=0.005, unit="m")
    withdraw_distance_m: float = param(0.03, lo=0.001, hi=0.1, unit="m")
    withdraw_duration_s: float = param(1.0, lo=0.1, hi=10.0, unit="s")
    tremor_std_N: float = param(0.5, lo=0.0, hi=20.0, unit="N")
    force_cv: float = param(0.02, lo=0.0, hi=0.2)
    penetration: str = param("continuous", choices=("continuous", "pecking"))
    variability: float = param(0.1, lo=0.0, hi=0.3)
    release: ReleaseParams = dataclasses.field(default_factory=ReleaseParams)

    def beyond_bounds(self, bounds: Bounds | None = None) -> tuple[str, ...]:
        """How m_h, b_h, k_h exceed ``bounds`` (default the paper's), one phrase each."""
        b = bounds or Bounds()
        out = []
        for name, value, limit, unit in (("m_h", self.m_h, b.m_h_max, "kg"),
                                         ("b_h", self.b_h, b.b_h_max, "N*s/m"),
                                         ("k_h", self.k_h, b.k_h_max, "N/m")):  # fmt: skip
            if value > limit:
                out.append(f"{name} = {value:g} {unit} > {limit:g} {unit}")
        return tuple(out)


#: Gravitational acceleration [m/s^2] (the scene's gravity), for the hand's weight support.
GRAVITY = 9.81


def set_hand_mass(model: mujoco.MjModel, body: int, m_h: float) -> None:
    """Give the hand body the arm's effective mass m_h [kg] (inertia of a 4 cm sphere). Only the
    simulated world gets it: the controller's Pinocchio model never knows the hand."""
    model.body_mass[body] = m_h
    model.body_inertia[body] = 0.4 * m_h * 0.04**2


@functools.lru_cache(maxsize=8)
def _band_filter(band_hz: tuple[float, float], fs: float) -> tuple[np.ndarray, float]:
    """A 4th-order Butterworth band-pass (second-order sections) and the gain that gives its
    response to unit white noise a unit standard deviation."""
    sos = signal.butter(2, list(band_hz), btype="band", fs=fs, output="sos")
    _, h = signal.sosfreqz(sos, worN=1 << 16, fs=fs)
    return sos, float(1.0 / np.sqrt(np.mean(np.abs(h) ** 2)))


def _band_noise(
    rng: np.random.Generator,
    dt: float,
    shape: int | tuple[int, int],
    band_hz: tuple[float, float],
    std: float,
) -> np.ndarray | float:
    """Band-limited noise of standard deviation ``std`` along the last axis of ``shape`` at tick
    ``dt`` [s] (0.0, no draw, for ``std`` 0)."""
    if not std:
        return 0.0
    sos, unit = _band_filter(band_hz, 1.0 / dt)
    return std * unit * signal.sosfilt(sos, rng.standard_normal(shape))


def load_human(path: str = "human") -> HumanParams:
    """Read an operator file (``[human]``, optional ``[release]``; a name of ``scenarios/`` or a
    path, :func:`~cobot_drill.config.resolve_toml`); ConfigError for a bad file, key or value."""
    return load_sectioned(HumanParams, path, "human", ("release",))


# --- the 1 kHz step: one numba kernel over B operators; the phases as ints (its constants) ----
_DRIVING, _PENETRATION, _WITHDRAWAL, _DONE, _RELEASED = (int(p) for p in Phase)
# The state of B operators lives in the arrays of an :class:`OperatorState`; the columns below.
# A parameter block (one for the axial hand at 0, one for the lateral hand at LAT):
C_DT, C_KP, C_KI, C_KD, C_FMAX, C_TAU, C_PROP, C_KH, C_BH = range(9)
# the axial hand's parameters and state (after its parameter block)
(H_VAPP, H_ANTIC, H_TARGET, H_EASE, H_TOL, H_WDIST, H_WDUR, H_RAMP, H_PUSH, H_REL_T, H_REL_D,
 H_RATE_DT, H_SUP, H_T, H_FVOL, H_INT, H_PSTART, H_PFROM, H_PTO, H_PT, H_CX, H_PEN, H_EASING,
 H_HOLD, H_KH, H_BH, H_MH, H_XPREV, H_F) = range(9, 38)  # fmt: skip
# the lateral hand's (task axes 1, 2: two columns each where named so)
LAT = 38
L_T, L_INT, L_FVOL, L_E0 = LAT + 9, LAT + 10, LAT + 12, LAT + 14
L_TT, L_EPREV, L_F = LAT + 16, LAT + 17, LAT + 19
# the block's, per tick: the handle along the axis [m], its velocity [m/s] (unless derived), the
# tip's lateral offsets [m] (2); the task frame (3, 3) row by row
X_IN, V_IN, E_IN, FRAME = LAT + 21, LAT + 22, LAT + 23, LAT + 25
N_ST = FRAME + 9
# integer state: the axial hand's, then the lateral hand's
I_PHASE, I_REL, I_EASING, I_K, I_NTR, I_ND, I_NP, I_HD, I_HP, I_CONT = range(10)
J_ON, J_REL, J_K, J_NTR, J_NP, J_HP = range(10, 16)
I_CHG = 16  # the rows whose phase changed this tick, from row 0 on
N_IST = 17
# delay lines (rings): seen depth, seen contact, depth history (n_delay), felt x, v (n_prop); the
# lateral hand's felt e_1, e_2, de_1, de_2 (its n_prop) from R_LF
R_DEPTH, R_CONTACT, R_HIST, R_FX, R_FV, R_LF = range(6)
N_RING = R_LF + 4
# prepared involuntary force per tick: tremor [N], fluctuation [-]; the lateral tremor (2) [N]
N_TREMOR, N_FLUCT, N_LAT = range(3)
N_NOISE = N_LAT + 2


@kernel
def min_jerk(t: float, T: float) -> tuple[float, float]:
    """Normalised minimum-jerk profile s(t) in [0, 1] and its rate [1/s] over duration T."""
    if t <= 0.0:
        return 0.0, 0.0
    if t >= T:
        return 1.0, 0.0
    u = t / T
    p2, p3, p4 = u * u, math.pow(u, 3.0), math.pow(u, 4.0)
    p5 = math.pow(u, 5.0)
    return 10.0 * p3 - 15.0 * p4 + 6.0 * p5, (30.0 * p2 - 60.0 * p3 + 30.0 * p4) / T


@kernel
def reach_effort(st, c, i, err, derr, integral, F_vol):
    """One tick of the voluntary reach (docs/operator.md, "Driving") with the parameter block at
    column ``c`` of row ``i``: PID on the felt error ``err`` [m], ``derr`` [m/s], saturated at
    max_force_N (tanh, no integration beyond it), the muscle's first-order lag; the new
    ``(integral [m*s], F_vol [N])``."""
    dt, F_max = st[i, c + C_DT], st[i, c + C_FMAX]
    integral += err * dt
    F_pid = st[i, c + C_KP] * err + st[i, c + C_KI] * integral + st[i, c + C_KD] * derr
    F_cmd = F_max * math.tanh(F_pid / F_max)
    if abs(F_pid) > F_max:  # anti-windup
        integral -= err * dt
    return integral, F_vol + (F_cmd - F_vol) * dt / st[i, c + C_TAU]


@kernel
def _plan(st, ist, i, t):
    """Operator ``i``'s intended position [m] and velocity [m/s] at time ``t`` [s]."""
    phase = ist[i, I_PHASE]
    if phase == _PENETRATION:
        return st[i, H_CX], 0.0
    if phase == _DRIVING and t > st[i, H_PT]:  # beyond the reach: approach at constant speed
        v = st[i, H_VAPP]
        return st[i, H_PTO] + v * (t - st[i, H_PT]), v
    s, ds = min_jerk(t - st[i, H_PSTART], st[i, H_PT])
    span = st[i, H_PTO] - st[i, H_PFROM]
    return st[i, H_PFROM] + span * s, span * ds


@kernel
def _tremor_now(st, ist, noise, i):
    """Operator ``i``'s involuntary force this tick [N]: tremor plus the fluctuation of F_vol."""
    k = ist[i, I_K]
    ist[i, I_K] = k + 1
    if k >= ist[i, I_NTR]:
        return 0.0
    F = st[i, H_FVOL]
    return noise[i, N_TREMOR, k] + noise[i, N_FLUCT, k] * (F if F > 0.0 else -F)


@kernel
def _withdraw(st, ist, i, t, x_from):
    """Operator ``i`` starts the pull-back from ``x_from`` [m] at time ``t`` [s]."""
    ist[i, I_PHASE] = _WITHDRAWAL
    st[i, H_PSTART] = t
    st[i, H_PFROM] = x_from
    st[i, H_PTO] = x_from - st[i, H_WDIST]
    st[i, H_PT] = st[i, H_WDUR]
    st[i, H_INT] = 0.0


@kernel
def _axial_tick(st, ist, ring, noise, i, x, v, depth_display, in_contact, hole_depth):
    """Operator ``i``'s tick along the axis: the handle's ``x`` [m], ``v`` [m/s] (felt delayed),
    the displayed depth [m] and contact (seen delayed), the hole's depth [m] (a depth-scheduled
    release only); ``(F_x [N], target reached this tick)``."""
    dt, t = st[i, C_DT], st[i, H_T]
    reached = False
    if ist[i, I_REL] == 0 and (t >= st[i, H_REL_T] or hole_depth >= st[i, H_REL_D]):
        ist[i, I_REL] = 1  # the hand lets go of the handle
        ist[i, I_PHASE] = _RELEASED
        st[i, H_MH] = st[i, H_BH] = st[i, H_KH] = 0.0
        st[i, H_FVOL] = 0.0
    # What the operator sees now was on the display reaction_delay_s ago; what the hand feels
    # happened proprioceptive_delay_s ago (rings: the oldest entry at the head, replaced).
    hd, hp = ist[i, I_HD], ist[i, I_HP]
    depth_seen, contact_seen = ring[i, R_DEPTH, hd], ring[i, R_CONTACT, hd] != 0.0
    ring[i, R_DEPTH, hd] = depth_display
    ring[i, R_CONTACT, hd] = 1.0 if in_contact else 0.0
    x_seen, v_seen = ring[i, R_FX, hp], ring[i, R_FV, hp]
    ring[i, R_FX, hp] = x
    ring[i, R_FV, hp] = v
    depth_rate = (depth_seen - ring[i, R_HIST, hd]) / st[i, H_RATE_DT]
    ring[i, R_HIST, hd] = depth_seen
    ist[i, I_HD] = hd + 1 if hd + 1 < ist[i, I_ND] else 0
    ist[i, I_HP] = hp + 1 if hp + 1 < ist[i, I_NP] else 0

    phase = ist[i, I_PHASE]
    if phase == _DRIVING and contact_seen:
        ist[i, I_PHASE] = _PENETRATION
        st[i, H_PEN] = t
        st[i, H_CX] = x_seen
        st[i, H_INT] *= 0.5  # re-plan: keep part of the effort already built up
    elif phase == _PENETRATION and ist[i, I_EASING] == 0:
        rate = 0.0 if 0.0 > depth_rate else depth_rate  # Python's max(depth_rate, 0.0)
        predicted = depth_seen + rate * st[i, H_ANTIC]
        if predicted >= st[i, H_TARGET]:
            if ist[i, I_CONT]:  # target reached: stop pushing, withdraw
                reached = True
                _withdraw(st, ist, i, t, x_seen)
            else:  # pecking: stop pushing, watch the readout settle
                ist[i, I_EASING] = 1
                st[i, H_EASING] = t
                st[i, H_HOLD] = x_seen
                st[i, H_INT] = 0.0
    elif phase == _PENETRATION and t - st[i, H_EASING] >= st[i, H_EASE]:
        ist[i, I_EASING] = 0
        if depth_seen >= st[i, H_TARGET] - st[i, H_TOL]:
            reached = True
            _withdraw(st, ist, i, t, x_seen)
        else:  # not deep enough: push again from here
            st[i, H_PEN] = t
            st[i, H_CX] = x_seen
    elif phase == _WITHDRAWAL and t - st[i, H_PSTART] >= st[i, H_WDUR] + 0.5:
        ist[i, I_PHASE] = _DONE

    st[i, H_T] = t + dt
    tau = st[i, C_TAU]
    if ist[i, I_REL]:
        F = 0.0
        reached = False
    elif ist[i, I_EASING]:  # relaxed: no voluntary force, the arm just holds on
        st[i, H_FVOL] += -st[i, H_FVOL] * dt / tau
        tremor = _tremor_now(st, ist, noise, i)
        F = st[i, H_FVOL] + st[i, H_KH] * (st[i, H_HOLD] - x) - st[i, H_BH] * v + tremor
        reached = False
    elif ist[i, I_PHASE] == _PENETRATION:  # force-led drilling, spring follows the hand
        ramp_s = st[i, H_RAMP]
        r = (t - st[i, H_PEN]) / ramp_s if ramp_s != 0.0 else 1.0
        ramp = r if r < 1.0 else 1.0  # Python's min(1.0, r)
        F_vol = st[i, H_FVOL]
        st[i, H_FVOL] = F_vol + (ramp * st[i, H_PUSH] - F_vol) * dt / tau
        tremor = _tremor_now(st, ist, noise, i)
        F = st[i, H_FVOL] + st[i, H_KH] * (x_seen - x) - st[i, H_BH] * v + tremor
        reached = False
    else:
        x_plan, v_plan = _plan(st, ist, i, t)
        x_plan_seen, v_plan_seen = _plan(st, ist, i, t - st[i, C_PROP])
        st[i, H_INT], st[i, H_FVOL] = reach_effort(
            st, 0, i, x_plan_seen - x_seen, v_plan_seen - v_seen, st[i, H_INT], st[i, H_FVOL]
        )
        tremor = _tremor_now(st, ist, noise, i)
        F = st[i, H_FVOL] + st[i, H_KH] * (x_plan - x) + st[i, H_BH] * (v_plan - v) + tremor
    st[i, H_F] = F
    return F, reached


@kernel
def _lateral_plan(st, i, t):
    """Lateral hand ``i``'s intended ``(e_1, e_2 [m], ė_1, ė_2 [m/s])`` at time ``t`` [s]."""
    s, ds = min_jerk(t, st[i, L_TT])
    a, b, r = st[i, L_E0], st[i, L_E0 + 1], 1.0 - s
    return a * r, b * r, -a * ds, -b * ds


@kernel
def _lateral_tick(st, ist, ring, noise, i, e, de):
    """Lateral hand ``i``'s tick: the offsets ``e`` [m] (2,) from the hole's axis and their rates
    ``de`` [m/s] (felt delayed); writes its force along task axes 1, 2 [N] to ``L_F`` (0 once
    released)."""
    c, hp = LAT, ist[i, J_HP]
    felt = ring[i, R_LF : R_LF + 4, hp].copy()
    ring[i, R_LF, hp], ring[i, R_LF + 1, hp] = e[0], e[1]
    ring[i, R_LF + 2, hp], ring[i, R_LF + 3, hp] = de[0], de[1]
    ist[i, J_HP] = hp + 1 if hp + 1 < ist[i, J_NP] else 0
    t = st[i, L_T]
    st[i, L_T] = t + st[i, c + C_DT]
    k = ist[i, J_K]
    ist[i, J_K] = k + 1
    if ist[i, J_REL]:
        st[i, L_F] = st[i, L_F + 1] = 0.0
        return
    seen = _lateral_plan(st, i, t - st[i, c + C_PROP])
    now = _lateral_plan(st, i, t)
    for a in range(2):
        st[i, L_INT + a], st[i, L_FVOL + a] = reach_effort(
            st, c, i, seen[a] - felt[a], seen[2 + a] - felt[2 + a], st[i, L_INT + a],
            st[i, L_FVOL + a],
        )  # fmt: skip
        tremor = noise[i, N_LAT + a, k] if k < ist[i, J_NTR] else 0.0
        st[i, L_F + a] = (st[i, L_FVOL + a] + st[i, c + C_KH] * (now[a] - e[a])
                          + st[i, c + C_BH] * (now[2 + a] - de[a]) + tremor)  # fmt: skip


@kernel
def step_operators(st, ist, ring, noise, display, contact, depth, live, w, phase, reached,
                   x_plan, axis, first, last, derive):  # fmt: skip
    """One 1 kHz tick of the ``live`` (B,) operators: in ``st`` the handle along the axis X_IN
    [m], its velocity V_IN [m/s] (unless ``derive``: differentiated over the tick), the tip's
    lateral offsets E_IN [m]; ``display``, ``contact``, ``depth`` (B,) the display's depth [m],
    contact and the hole's depth [m]. Writes ``w`` (B, 6) [N] (``axis`` >= 0 the force along that
    base axis; -1 the guide task: F_d d + F_1 t_1 + F_2 t_2 through FRAME), the weight supported;
    ``phase`` where it changed, ``reached`` (set at the ``first`` tick of a sample, or-ed after),
    ``x_plan`` at the ``last``; the rows whose phase changed to ``ist[:n, I_CHG]``, n returned."""
    n = 0
    e, de = np.empty(2), np.empty(2)
    for i in range(st.shape[0]):
        if not live[i]:
            continue
        x, dt = st[i, X_IN], st[i, C_DT]
        if derive:
            v = (x - st[i, H_XPREV]) / dt
            st[i, H_XPREV] = x
        else:
            v = st[i, V_IN]
        before = ist[i, I_PHASE]
        F, hit = _axial_tick(st, ist, ring, noise, i, x, v, display[i], contact[i], depth[i])
        released = ist[i, I_REL] != 0
        if ist[i, I_PHASE] != before:
            phase[i] = ist[i, I_PHASE]
            ist[n, I_CHG] = i
            n += 1
        if first:
            reached[i] = hit
        elif hit:
            reached[i] = True
        if last:  # x_plan is logged at the samples: the plan after this tick
            x_plan[i] = math.nan if released else _plan(st, ist, i, st[i, H_T])[0]
        if axis >= 0:
            w[i, axis] = F
            w[i, 2] = 0.0 if released else st[i, H_SUP]
            continue
        F1 = F2 = 0.0
        if ist[i, J_ON]:
            if released:
                ist[i, J_REL] = 1
            for a in range(2):
                e[a] = st[i, E_IN + a]
                de[a] = (e[a] - st[i, L_EPREV + a]) / dt
                st[i, L_EPREV + a] = e[a]
            _lateral_tick(st, ist, ring, noise, i, e, de)
            F1, F2 = st[i, L_F], st[i, L_F + 1]
        for c in range(3):
            w[i, c] = F * st[i, FRAME + c] + F1 * st[i, FRAME + 3 + c] + F2 * st[i, FRAME + 6 + c]
        w[i, 2] += 0.0 if released else st[i, H_SUP]
    return n


class OperatorState:
    """The arrays of B operators (their hands along the axis and across it), the rows the kernel
    :func:`step_operators` steps: ``st`` (B, N_ST), ``ist`` (B, N_IST), delay lines ``ring``
    (B, N_RING, L), prepared forces ``noise`` (B, N_NOISE, N)."""

    def __init__(self, B: int, L: int = 1, N: int = 1):
        self.st = np.zeros((B, N_ST))
        self.ist = np.zeros((B, N_IST), dtype=np.int64)
        self.ring = np.zeros((B, N_RING, max(1, L)))
        self.noise = np.zeros((B, N_NOISE, max(1, N)))

    def grow(self, L: int = 0, N: int = 0) -> None:
        """Delay lines of at least ``L`` entries, prepared forces of at least ``N`` ticks."""
        for name, size in (("ring", L), ("noise", N)):
            old = getattr(self, name)
            if size > old.shape[2]:
                new = np.zeros((*old.shape[:2], size))
                new[:, :, : old.shape[2]] = old
                setattr(self, name, new)

    @classmethod
    def join(cls, humans: Sequence[Human], laterals: Sequence[LateralHand] = ()) -> OperatorState:
        """One state of these operators (row i: ``humans[i]``, and ``laterals[i]`` if given); each
        then lives in its row."""
        parts = [(humans, slice(0, LAT), slice(0, J_ON), slice(0, R_LF), slice(0, N_LAT))]
        if laterals:
            parts.append((laterals, slice(LAT, X_IN), slice(J_ON, I_CHG), slice(R_LF, None),
                          slice(N_LAT, None)))  # fmt: skip
        hands = [h for group, *_ in parts for h in group]
        out = cls(len(humans), max(h.s.ring.shape[2] for h in hands),
                  max(h.s.noise.shape[2] for h in hands))  # fmt: skip
        for group, cs, ci, cr, cn in parts:
            for i, h in enumerate(group):
                s, r = h.s, h.row
                out.st[i, cs], out.ist[i, ci] = s.st[r, cs], s.ist[r, ci]
                out.ring[i, cr, : s.ring.shape[2]] = s.ring[r, cr]
                out.noise[i, cn, : s.noise.shape[2]] = s.noise[r, cn]
                h.s, h.row = out, i
        return out


def _params_block(st: np.ndarray, c: int, p: HumanParams, dt: float) -> None:
    """Write the reach's parameters of ``p`` to row 0's parameter block at column ``c``."""
    st[0, c : c + 9] = (
        dt, p.kp_N_per_m, p.ki_N_per_m_s, p.kd_N_s_per_m, p.max_force_N,
        p.muscle_time_constant_s, p.proprioceptive_delay_s, p.k_h, p.b_h,
    )  # fmt: skip


@dataclasses.dataclass(slots=True)
class HumanOutput:
    """What the operator does this tick."""

    F_x: float  # force on the handle along base x [N] (from the arm, without the weight support)
    phase: Phase
    target_reached: bool  # the operator decided the target depth is reached (this tick)
    released: bool


class _Hand:
    """A hand of the operator (``dt`` the tick [s], ``rng`` its draws), its state row :attr:`row`
    of an :class:`OperatorState` (its own, or a batch's after :meth:`OperatorState.join`)."""

    def __init__(self, params: HumanParams, dt: float, rng: np.random.Generator):
        self.p, self.dt, self.rng = params, float(dt), rng
        self.n_prop = max(1, round(params.proprioceptive_delay_s / dt))
        self.s, self.row = OperatorState(1, self.n_prop), 0


class Human(_Hand):
    """The operator along the axis (see module docstring); :meth:`step` the kernel's tick of its
    row."""

    _io: tuple | None = None  # step's ports, made at its first call

    t = property(lambda self: float(self.s.st[self.row, H_T]))
    m_h = property(lambda self: float(self.s.st[self.row, H_MH]))
    b_h = property(lambda self: float(self.s.st[self.row, H_BH]))
    k_h = property(lambda self: float(self.s.st[self.row, H_KH]))
    phase = property(lambda self: Phase(self.s.ist[self.row, I_PHASE]))
    released = property(lambda self: bool(self.s.ist[self.row, I_REL]))

    @property
    def F_vol(self) -> float:
        """The voluntary force [N]."""
        return float(self.s.st[self.row, H_FVOL])

    @F_vol.setter
    def F_vol(self, value: float) -> None:
        self.s.st[self.row, H_FVOL] = value

    @property
    def easing_since(self) -> float | None:
        """When the pecking operator stopped pushing [s] (None: not easing off)."""
        easing = self.s.ist[self.row, I_EASING]
        return float(self.s.st[self.row, H_EASING]) if easing else None

    @property
    def _fluct(self) -> np.ndarray:
        return self.s.noise[self.row, N_FLUCT, : self.s.ist[self.row, I_NTR]]

    # --- episode -------------------------------------------------------------------------
    def reset(self, x0: float, x_surface: float) -> None:
        """Start of a trial: the hand at ``x0`` [m] at rest, the board surface at ``x_surface``."""
        p = self.p
        f = np.clip(1.0 + p.variability * self.rng.standard_normal(3), 0.5, 1.5)
        self.drive_T = p.drive_duration_s * f[0]
        push_force = p.push_force_N * f[1]
        self.n_delay = max(1, round(p.reaction_delay_s * f[2] / self.dt))
        self.s.grow(L=max(self.n_delay, self.n_prop))
        s, r = self.s, self.row
        st, ist, ring = s.st[r : r + 1], s.ist[r], s.ring[r]
        st[0, :LAT] = 0.0
        _params_block(st, 0, p, self.dt)
        # the scheduled release as two thresholds (inf: never), checked every tick
        rel = p.release
        st[0, H_VAPP : H_RATE_DT + 1] = (
            p.approach_speed_m_per_s, p.anticipation_s, p.target_depth_m, p.ease_off_s,
            p.depth_tolerance_m, p.withdraw_distance_m, p.withdraw_duration_s, p.push_ramp_s,
            push_force, rel.at if rel.mode == "time" else math.inf,
            rel.at if rel.mode == "depth" else math.inf, self.n_delay * self.dt,
        )  # fmt: skip
        st[0, H_PFROM], st[0, H_PTO] = x0, x_surface - p.approach_gap_m
        st[0, H_PT], st[0, H_CX] = self.drive_T, x_surface
        st[0, H_KH], st[0, H_BH], st[0, H_MH] = p.k_h, p.b_h, p.m_h
        n_tremor = ist[I_NTR]
        ist[:J_ON] = 0
        ist[I_PHASE], ist[I_NTR] = Phase.DRIVING, n_tremor
        ist[I_ND], ist[I_NP], ist[I_CONT] = self.n_delay, self.n_prop, p.penetration == "continuous"
        ring[:R_LF] = 0.0
        ring[R_FX] = x0  # felt: (x0, 0) for n_prop ticks; seen: (0, False), the history 0

    def prepare_tremor(self, n_ticks: int) -> None:
        """Draw the involuntary force of ``n_ticks`` ticks at once: tremor (8-12 Hz), then the
        fluctuation of F_vol (0.5-4 Hz) (docs/operator.md, "Involuntary force")."""
        self.s.grow(N=n_ticks)
        noise = self.s.noise[self.row]
        rng, dt = self.rng, self.dt
        noise[N_TREMOR, :n_ticks] = _band_noise(rng, dt, n_ticks, (8.0, 12.0), self.p.tremor_std_N)
        noise[N_FLUCT, :n_ticks] = _band_noise(rng, dt, n_ticks, (0.5, 4.0), self.p.force_cv)
        self.s.ist[self.row, I_NTR] = n_ticks

    def plan(self, t: float) -> tuple[float, float]:
        """Intended position [m] and velocity [m/s] at time ``t`` [s]."""
        return _plan(self.s.st, self.s.ist, self.row, float(t))

    def _tremor_now(self) -> float:
        """The involuntary force this tick [N]: tremor plus the fluctuation of F_vol."""
        return _tremor_now(self.s.st, self.s.ist, self.s.noise, self.row)

    def step(
        self, x: float, v: float, depth_display: float, in_contact: bool, hole_depth: float
    ) -> HumanOutput:
        """One tick (:func:`step_operators` on this row): the handle's ``x`` [m], ``v`` [m/s]
        (felt delayed), the displayed depth [m] and contact (seen delayed), the hole's depth [m]
        (a depth-scheduled release only)."""
        s, i = self.s, self.row
        B = s.st.shape[0]
        if self._io is None or self._io[1].shape[0] != B:  # the kernel's ports, made once
            obs, contact = np.zeros((2, B)), np.zeros(B, bool)
            ports = [a.view() for a in (obs[0], contact, obs[1])]
            for a in ports:  # read-only, as the bus's: the block's compiled signature
                a.flags.writeable = False
            out = (np.zeros(B, bool), np.zeros((B, 6)), np.zeros(B, np.int64), np.zeros(B, bool),
                   np.zeros(B))  # fmt: skip
            self._io = (obs, contact, *ports, *out)
        obs, contact, display, seen_contact, depth, live, w, phase, reached, x_plan = self._io
        s.st[i, X_IN], s.st[i, V_IN] = x, v
        obs[0, i], obs[1, i], contact[i] = depth_display, hole_depth, in_contact
        live[:] = False
        live[i] = True
        step_operators(
            s.st, s.ist, s.ring, s.noise, display, seen_contact, depth, live, w, phase, reached,
            x_plan, 0, True, False, False,
        )  # fmt: skip
        return HumanOutput(float(s.st[i, H_F]), self.phase, bool(reached[i]), self.released)


class LateralHand(_Hand):
    """The hand across the drilling axis in the hand-guiding task, at 1 kHz: per task axis 1, 2
    :func:`reach_effort` toward e_plan(t) = e_0 (1 − s(t)), e the tip's offset from the hole's
    axis [m]; F = F_vol + k_h (e_plan − e) + b_h (ė_plan − ė) + F_tremor [N] (docs/operator.md),
    the lateral columns of its row, stepped by :func:`step_operators` beside its :class:`Human`
    (:meth:`OperatorState.join`)."""

    def __init__(
        self, params: HumanParams, dt: float, rng: np.random.Generator, tremor_std_N: float
    ):
        super().__init__(params, dt, rng)
        self.tremor_std = float(tremor_std_N)

    t = property(lambda self: float(self.s.st[self.row, L_T]))
    released = property(lambda self: bool(self.s.ist[self.row, J_REL]))

    def reset(self, e0: tuple[float, float], drive_T: float) -> None:
        """Start at ``e0`` [m] off the hole's axis (task axes 1, 2) at rest; ``drive_T`` [s] the
        reach's duration (the axial :class:`Human`'s)."""
        s, r = self.s, self.row
        st, ist, ring = s.st[r : r + 1], s.ist[r], s.ring[r]
        st[0, LAT:X_IN] = 0.0
        _params_block(st, LAT, self.p, self.dt)
        st[0, L_E0 : L_E0 + 2], st[0, L_TT] = e0, drive_T
        n_tremor = ist[J_NTR]
        ist[J_ON:I_CHG] = 0
        ist[J_ON], ist[J_NTR], ist[J_NP] = 1, n_tremor, self.n_prop
        ring[R_LF:] = 0.0
        ring[R_LF], ring[R_LF + 1] = e0  # felt: (e0, 0) for n_prop ticks

    def prepare_tremor(self, n_ticks: int) -> None:
        """Draw both axes' tremor (8-12 Hz, ``tremor_std_N`` each) for ``n_ticks`` ticks."""
        self.s.grow(N=n_ticks)
        noise = self.s.noise[self.row]
        self.s.ist[self.row, J_NTR] = n_ticks
        noise[N_LAT:, :n_ticks] = _band_noise(
            self.rng, self.dt, (2, n_ticks), (8.0, 12.0), self.tremor_std
        )
