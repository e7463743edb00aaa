"""The scripted operator at the drill's handle, at 1 kHz: F_h = F_vol + k_h (x_plan - x) +
b_h (v_plan - v) + F_tremor [N] along base x (docs/operator.md; ``scenarios/human.toml``)."""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
from collections import deque

import mujoco
import numpy as np
from scipy import signal

from cobot_drill.analysis.settings import Bounds
from cobot_drill.config import check_params, load_sectioned, param


class Phase(enum.IntEnum):
    """Task phase as the operator perceives it."""

    DRIVING = 0
    PENETRATION = 1
    WITHDRAWAL = 2
    DONE = 3
    RELEASED = 4


# The members, for the 1 kHz step (a global is a cheaper lookup than a class attribute).
_DRIVING, _PENETRATION, _WITHDRAWAL, _DONE, _RELEASED = Phase


@dataclasses.dataclass(frozen=True)
class ReleaseParams:
    """Scheduled release of the handle."""

    mode: str = param("none", choices=("none", "time", "depth"))
    at: float = param(0.0, lo=0.0, unit="s or m")

    def __post_init__(self) -> None:
        check_params(self)


#: Physical ranges of the passive arm impedance (beyond them no human arm: an error; beyond the
#: analysis' bounds is allowed, docs/operator.md).
M_H_MAX_KG, B_H_MAX_N_S_PER_M, K_H_MAX_N_PER_M = 50.0, 1000.0, 1e4


@dataclasses.dataclass(frozen=True)
class HumanParams:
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

    def __post_init__(self) -> None:
        check_params(self)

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


def load_human(path: str = "human") -> HumanParams:
    """Read an operator file (``[human]``, optional ``[release]``; a name of ``scenarios/`` or a
    path, :func:`~cobot_drill.config.resolve_toml`); ConfigError for a bad file, key or value."""
    return load_sectioned(HumanParams, path, "human", ("release",))


def min_jerk(t: float, T: float) -> tuple[float, float]:
    """Normalised minimum-jerk profile s(t) in [0, 1] and its rate [1/s] over duration T."""
    if t <= 0.0:
        return 0.0, 0.0
    if t >= T:
        return 1.0, 0.0
    u = t / T
    return 10 * u**3 - 15 * u**4 + 6 * u**5, (30 * u**2 - 60 * u**3 + 30 * u**4) / T


def reach_effort(
    p: HumanParams, err: float, derr: float, integral: float, F_vol: float, dt: float
) -> tuple[float, float]:
    """One tick of the voluntary reach (docs/operator.md, "Driving"): PID on the felt error
    ``err`` [m], ``derr`` [m/s], saturated at max_force_N (tanh, no integration beyond it), the
    muscle's first-order lag; the new ``(integral [m*s], F_vol [N])``."""
    integral += err * dt
    F_pid = p.kp_N_per_m * err + p.ki_N_per_m_s * integral + p.kd_N_s_per_m * derr
    F_cmd = p.max_force_N * math.tanh(F_pid / p.max_force_N)
    if abs(F_pid) > p.max_force_N:  # anti-windup
        integral -= err * dt
    return integral, F_vol + (F_cmd - F_vol) * dt / p.muscle_time_constant_s


@dataclasses.dataclass(slots=True)
class HumanOutput:
    """What the operator does this tick."""

    F_x: float  # force on the handle along base x [N] (from the arm, without the weight support)
    phase: Phase
    target_reached: bool  # the operator decided the target depth is reached (this tick)
    released: bool


class Human:
    """Discrete-time operator model (see module docstring); ``dt`` the tick [s], ``rng`` draws."""

    def __init__(self, params: HumanParams, dt: float, rng: np.random.Generator):
        self.p = params
        self.dt = dt
        self.rng = rng
        self.n_prop = max(1, round(params.proprioceptive_delay_s / dt))
        self._continuous = params.penetration == "continuous"
        self._tremor: list[float] = []  # [N] per tick (a list: one float read per tick)
        self._fluct: list[float] = []  # relative fluctuation of F_vol per tick [-]

    # --- episode -------------------------------------------------------------------------
    def reset(self, x0: float, x_surface: float) -> None:
        """Start of a trial: the hand at ``x0`` [m] at rest, the board surface at ``x_surface``."""
        p = self.p
        f = np.clip(1.0 + p.variability * self.rng.standard_normal(3), 0.5, 1.5)
        self.drive_T = p.drive_duration_s * f[0]
        self.push_force = p.push_force_N * f[1]
        self.reaction_delay = p.reaction_delay_s * f[2]
        self.n_delay = max(1, round(self.reaction_delay / self.dt))
        self.t = 0.0
        self.x0 = x0
        self.x_surface = x_surface
        self.phase = Phase.DRIVING
        self.released = False
        self.m_h, self.b_h, self.k_h = self.p.m_h, self.p.b_h, self.p.k_h
        self.F_vol = 0.0
        self.integral = 0.0
        self.seen: deque[tuple[float, bool]] = deque(
            [(0.0, False)] * self.n_delay, maxlen=self.n_delay
        )
        self.felt: deque[tuple[float, float]] = deque([(x0, 0.0)] * self.n_prop, maxlen=self.n_prop)
        self.plan_start_t = 0.0
        self.plan_from = x0
        self.plan_to = x_surface - self.p.approach_gap_m
        self.plan_T = self.drive_T
        self.contact_x = x_surface
        self.pen_start_t = 0.0
        self.easing_since: float | None = None
        self.depth_hist: deque[float] = deque([0.0] * self.n_delay, maxlen=self.n_delay)
        self._k = 0
        # the scheduled release as two thresholds (inf: never), checked every tick
        rel = p.release
        self._release_t = rel.at if rel.mode == "time" else math.inf
        self._release_depth = rel.at if rel.mode == "depth" else math.inf
        self._depth_rate_dt = self.n_delay * self.dt

    def prepare_tremor(self, n_ticks: int) -> None:
        """Draw the involuntary force of ``n_ticks`` ticks at once: tremor (8-12 Hz), then the
        fluctuation of F_vol (0.5-4 Hz) (docs/operator.md, "Involuntary force")."""
        self._tremor = self._band_noise(n_ticks, (8.0, 12.0), self.p.tremor_std_N)
        self._fluct = self._band_noise(n_ticks, (0.5, 4.0), self.p.force_cv)

    def _band_noise(self, n: int, band_hz: tuple[float, float], std: float) -> list[float]:
        if not std:
            return [0.0] * n
        sos, unit = _band_filter(band_hz, 1.0 / self.dt)
        return (std * unit * signal.sosfilt(sos, self.rng.standard_normal(n))).tolist()

    def plan(self, t: float) -> tuple[float, float]:
        """Intended position and velocity at time ``t``."""
        phase = self.phase
        if phase is _PENETRATION:
            return self.contact_x, 0.0
        if phase is _DRIVING and t > self.plan_T:
            v = self.p.approach_speed_m_per_s
            return self.plan_to + v * (t - self.plan_T), v
        s, ds = min_jerk(t - self.plan_start_t, self.plan_T)
        span = self.plan_to - self.plan_from
        return self.plan_from + span * s, span * ds

    def _tremor_now(self) -> float:
        """The involuntary force this tick [N]: tremor plus the fluctuation of F_vol."""
        k = self._k
        self._k = k + 1
        if k >= len(self._tremor):
            return 0.0
        F = self.F_vol
        return self._tremor[k] + self._fluct[k] * (F if F > 0.0 else -F)

    def _withdraw(self, t: float, x_from: float) -> None:
        """Start the pull-back from ``x_from`` [m] at time ``t`` [s]."""
        p = self.p
        self.phase = _WITHDRAWAL
        self.plan_start_t = t
        self.plan_from = x_from
        self.plan_to = x_from - p.withdraw_distance_m
        self.plan_T = p.withdraw_duration_s
        self.integral = 0.0

    def release_now(self) -> None:
        """The hand lets go of the handle."""
        self.released = True
        self.phase = Phase.RELEASED
        self.m_h = self.b_h = self.k_h = 0.0
        self.F_vol = 0.0

    def step(
        self, x: float, v: float, depth_display: float, in_contact: bool, hole_depth: float
    ) -> HumanOutput:
        """One tick: the handle's ``x`` [m], ``v`` [m/s] (felt delayed), the displayed depth [m]
        and contact (seen delayed), the hole's depth [m] (a depth-scheduled release only)."""
        p = self.p
        dt = self.dt
        t = self.t
        reached = False
        if not self.released and (t >= self._release_t or hole_depth >= self._release_depth):
            self.release_now()
        # What the operator sees now was on the display reaction_delay_s ago; what the hand feels
        # happened proprioceptive_delay_s ago.
        seen, felt, hist = self.seen, self.felt, self.depth_hist
        depth_seen, contact_seen = seen[0]
        seen.append((depth_display, in_contact))
        x_seen, v_seen = felt[0]
        felt.append((x, v))
        depth_rate = (depth_seen - hist[0]) / self._depth_rate_dt
        hist.append(depth_seen)

        phase = self.phase
        if phase is _DRIVING and contact_seen:
            self.phase = _PENETRATION
            self.pen_start_t = t
            self.contact_x = x_seen
            self.integral *= 0.5  # re-plan: keep part of the effort already built up
        elif phase is _PENETRATION and self.easing_since is None:
            predicted = depth_seen + max(depth_rate, 0.0) * p.anticipation_s
            if predicted >= p.target_depth_m:
                if self._continuous:  # target reached: stop pushing, withdraw
                    reached = True
                    self._withdraw(t, x_seen)
                else:  # pecking: stop pushing, watch the readout settle
                    self.easing_since = t
                    self.hold_x = x_seen
                    self.integral = 0.0
        elif phase is _PENETRATION and t - self.easing_since >= p.ease_off_s:
            if depth_seen >= p.target_depth_m - p.depth_tolerance_m:
                reached = True
                self.easing_since = None
                self._withdraw(t, x_seen)
            else:  # not deep enough: push again from here
                self.easing_since = None
                self.pen_start_t = t
                self.contact_x = x_seen
        elif phase is _WITHDRAWAL and t - self.plan_start_t >= p.withdraw_duration_s + 0.5:
            self.phase = _DONE

        if self.released:
            self.t = t + dt
            return HumanOutput(0.0, _RELEASED, False, True)

        x_plan, v_plan = self.plan(t)
        if self.easing_since is not None:  # relaxed: no voluntary force, the arm just holds on
            self.F_vol += -self.F_vol * dt / p.muscle_time_constant_s
            F = self.F_vol + self.k_h * (self.hold_x - x) - self.b_h * v + self._tremor_now()
            self.t = t + dt
            return HumanOutput(F, self.phase, False, False)
        if self.phase is _PENETRATION:  # force-led drilling, spring follows the hand
            ramp = 1.0 if p.push_ramp_s == 0 else min(1.0, (t - self.pen_start_t) / p.push_ramp_s)
            self.F_vol += (ramp * self.push_force - self.F_vol) * dt / p.muscle_time_constant_s
            F = self.F_vol + self.k_h * (x_seen - x) - self.b_h * v + self._tremor_now()
            self.t = t + dt
            return HumanOutput(F, self.phase, False, False)
        x_plan_seen, v_plan_seen = self.plan(t - p.proprioceptive_delay_s)
        self.integral, self.F_vol = reach_effort(
            p, x_plan_seen - x_seen, v_plan_seen - v_seen, self.integral, self.F_vol, dt
        )
        F = self.F_vol + self.k_h * (x_plan - x) + self.b_h * (v_plan - v) + self._tremor_now()
        self.t = t + dt
        return HumanOutput(F, self.phase, reached, False)


class LateralHand:
    """The hand across the drilling axis in the hand-guiding task, at 1 kHz: per task axis 1, 2
    :func:`reach_effort` toward e_plan(t) = e_0 (1 − s(t)), e the tip's offset from the hole's
    axis [m]; F = F_vol + k_h (e_plan − e) + b_h (ė_plan − ė) + F_tremor [N] (docs/operator.md)."""

    def __init__(
        self, params: HumanParams, dt: float, rng: np.random.Generator, tremor_std_N: float
    ):
        self.p, self.dt, self.rng = params, float(dt), rng
        self.tremor_std = float(tremor_std_N)
        self.n_prop = max(1, round(params.proprioceptive_delay_s / dt))
        self._tremor: tuple[list[float], list[float]] = ([], [])

    def reset(self, e0: tuple[float, float], drive_T: float) -> None:
        """Start at ``e0`` [m] off the hole's axis (task axes 1, 2) at rest; ``drive_T`` [s] the
        reach's duration (the axial :class:`Human`'s)."""
        self.e0, self.T = (float(e0[0]), float(e0[1])), float(drive_T)
        self.t, self._k, self.released = 0.0, 0, False
        self.integral, self.F_vol = [0.0, 0.0], [0.0, 0.0]
        rest = (self.e0[0], self.e0[1], 0.0, 0.0)
        self.felt: deque[tuple[float, float, float, float]] = deque(
            [rest] * self.n_prop, maxlen=self.n_prop
        )

    def prepare_tremor(self, n_ticks: int) -> None:
        """Draw both axes' tremor (8-12 Hz, ``tremor_std_N`` each) for ``n_ticks`` ticks."""
        if not self.tremor_std:
            self._tremor = ([0.0] * n_ticks, [0.0] * n_ticks)
            return
        sos, unit = _band_filter((8.0, 12.0), 1.0 / self.dt)
        w = self.rng.standard_normal((2, n_ticks))
        a, b = (self.tremor_std * unit * signal.sosfilt(sos, w, axis=1)).tolist()
        self._tremor = (a, b)

    def plan(self, t: float) -> tuple[float, float, float, float]:
        """Intended ``(e_1, e_2 [m], ė_1, ė_2 [m/s])`` at time ``t``."""
        s, ds = min_jerk(t, self.T)
        (a, b), r = self.e0, 1.0 - s
        return a * r, b * r, -a * ds, -b * ds

    def release_now(self) -> None:
        """The hand lets go of the handle."""
        self.released = True

    def step(self, e1: float, e2: float, de1: float, de2: float) -> tuple[float, float]:
        """One tick: the handle's offsets from the hole's axis [m] and their rates [m/s] (felt
        delayed); the force along task axes 1, 2 [N] (0 once released)."""
        p, dt, t = self.p, self.dt, self.t
        felt = self.felt[0]
        self.felt.append((e1, e2, de1, de2))
        self.t = t + dt
        k = self._k
        self._k = k + 1
        if self.released:
            return 0.0, 0.0
        seen = self.plan(t - p.proprioceptive_delay_s)
        now = self.plan(t)
        out = [0.0, 0.0]
        for a, (e, de) in enumerate(((e1, de1), (e2, de2))):
            self.integral[a], self.F_vol[a] = reach_effort(
                p, seen[a] - felt[a], seen[2 + a] - felt[2 + a], self.integral[a], self.F_vol[a], dt
            )
            tremor = self._tremor[a][k] if k < len(self._tremor[a]) else 0.0
            out[a] = self.F_vol[a] + p.k_h * (now[a] - e) + p.b_h * (now[2 + a] - de) + tremor
        return out[0], out[1]
