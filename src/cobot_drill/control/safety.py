"""The safety layer: watches each loop at the admittance rate and stops it like a cobot would
(stop conditions and limits: docs/episodes.md "Safety layer", ``scenarios/trial.toml``)."""

from __future__ import annotations

import dataclasses
import enum

import numpy as np
from scipy import signal

from cobot_drill.config import Checked, param
from cobot_drill.errors import ConfigError

#: The oscillation measure: the RMS over windows of the TCP velocity high-passed at this cutoff
#: (2nd-order Butterworth: the intended motion removed), online and offline alike.
OSC_HIGHPASS_HZ = 3.0


def oscillation_highpass(fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """(b, a) of the oscillation measure's high pass at ``fs_hz``."""
    return signal.butter(2, OSC_HIGHPASS_HZ, btype="high", fs=fs_hz)


def oscillation_window_rms(
    v: np.ndarray, fs_hz: float, window_s: float, start: int = 0
) -> np.ndarray:
    """RMS [m/s] of the high-passed velocity ``v`` (sampled at ``fs_hz``) over consecutive whole
    windows of ``window_s`` from sample ``start`` on (offline form of the monitor's measure)."""
    hp = signal.lfilter(*oscillation_highpass(fs_hz), v)
    n = round(window_s * fs_hz)
    k = max(0, (len(hp) - start) // n)
    seg = hp[start : start + k * n].reshape(k, n)
    return np.sqrt(np.mean(seg * seg, axis=1))


class StopReason(enum.StrEnum):
    TCP_SPEED = "tcp_speed"
    INTERACTION_FORCE = "interaction_force"
    TORQUE_LIMIT = "torque_limit"
    JOINT_SPEED = "joint_speed_limit"
    OSCILLATION = "growing_oscillation"
    SUSTAINED_OSCILLATION = "sustained_oscillation"
    NON_FINITE = "non_finite_state"


@dataclasses.dataclass(frozen=True)
class Stop:
    """Why a loop was stopped."""

    reason: StopReason
    detail: str  # the value against its limit, e.g. "j2 commanded torque 181.2 N*m beyond ..."


@dataclasses.dataclass(frozen=True)
class SafetyLimits(Checked):
    """Limits of the safety layer (see module docstring); the joint limits are the robot's."""

    max_tcp_speed_m_per_s: float = param(0.25, lo=0.0, lo_open=True, hi=2.0, unit="m/s")
    max_F_int_N: float = param(150.0, lo=0.0, lo_open=True, hi=1000.0, unit="N")
    osc_window_s: float = param(0.2, lo=0.01, hi=5.0, unit="s")
    osc_rms_floor_m_per_s: float = param(0.004, lo=0.0, lo_open=True, hi=1.0, unit="m/s")
    osc_growth_factor: float = param(1.3, lo=1.0, lo_open=True, hi=100.0)
    osc_rms_limit_m_per_s: float = param(0.010, lo=0.0, lo_open=True, hi=1.0, unit="m/s")
    sustained_windows: int = param(2, lo=1, hi=100)
    growth_windows: int = param(3, lo=1, hi=100)


def check_limits_within_the_arm(
    limits: SafetyLimits, J_tcp: np.ndarray, axis: int | np.ndarray, tau_max: np.ndarray,
    qd_max: np.ndarray | None, where: str = "",
) -> None:  # fmt: skip
    """ConfigError for limits that never fire at the pose ``where`` of ``J_tcp`` (6×n) along
    ``axis`` (a base axis or a unit 3-vector e_a): ``max_F_int_N`` above min_i τ_max,i / |J_a,i|,
    the TCP speed above min_i q̇_max,i / |u_i| (the IK's direction u = J⁺ e_a)."""
    J = np.asarray(J_tcp, dtype=float)
    e = np.zeros(J.shape[0])
    if isinstance(axis, (int, np.integer)):
        e[axis] = 1.0
    else:  # a unit direction
        e[:3] = axis
    f_arm, i = _weakest_joint(tau_max, e @ J)
    if limits.max_F_int_N > f_arm:
        raise ConfigError(
            f"[safety].max_F_int_N = {limits.max_F_int_N:g} N is more than the arm can push along "
            f"the axis {where}: {f_arm:.0f} N (joint {i + 1}'s torque limit); the torque stop "
            "would fire first"
        )
    if qd_max is None:
        return
    v_arm, i = _weakest_joint(qd_max, np.linalg.pinv(J) @ e)
    if limits.max_tcp_speed_m_per_s > v_arm:
        raise ConfigError(
            f"[safety].max_tcp_speed_m_per_s = {limits.max_tcp_speed_m_per_s:g} m/s is faster "
            f"than the joints allow along the axis {where}: {v_arm:.3f} m/s (joint {i + 1}'s "
            "speed limit)"
        )


def _weakest_joint(limit: np.ndarray, per_unit: np.ndarray) -> tuple[float, int]:
    """``(min_i limit_i / |per_unit_i|, i)``: the bound of the weakest joint (a still one: none)."""
    d = np.abs(per_unit)
    with np.errstate(divide="ignore"):
        bound = np.where(d > 1e-9, np.asarray(limit, dtype=float) / d, np.inf)
    i = int(np.argmin(bound))
    return float(bound[i]), i


def _fill(rows: np.ndarray, a: np.ndarray, r: int) -> np.ndarray:
    """``rows`` (B·r, ...) from ``a``: (B, r) one value per axis, or (B, n) on each axis's row."""
    rows.reshape((-1, r) + rows.shape[1:])[...] = a if rows.ndim == 1 else a[:, None, :]
    return rows


#: Stops of the joints' limits: the same on every task axis's row (no axis to name).
_JOINT_REASONS = (StopReason.TORQUE_LIMIT, StopReason.JOINT_SPEED)


class SafetyMonitor:
    """B loops, a sample at a time (``fs_hz``); ``tau_max`` [N*m], ``qd_max`` [rad/s] (n,) or None;
    ``axes`` r: loop i's axes rows i·r … i·r + r − 1, each checked, and their norms. One
    comparison of all rows with their limits per sample (NaN fails it), per-row checks on a fail;
    the oscillation windows as :func:`oscillation_window_rms`."""

    def __init__(
        self,
        limits: SafetyLimits,
        fs_hz: float,
        tau_max: np.ndarray | None = None,
        qd_max: np.ndarray | None = None,
        joint_names: tuple[str, ...] = (),
        batch: int = 1,
        axes: int = 1,
    ):
        self.limits = limits
        self.batch, self.axes = int(batch), int(axes)
        R = self.batch * self.axes  # rows
        self.window_n = max(1, round(limits.osc_window_s * fs_hz))
        self.tau_max = None if tau_max is None else np.asarray(tau_max, dtype=float)
        self.qd_max = None if qd_max is None else np.asarray(qd_max, dtype=float)
        self.joint_names = tuple(joint_names)
        self._hp_b, self._hp_a = oscillation_highpass(fs_hz)
        self._window = np.zeros((self.window_n, R))  # the window's TCP speeds [m/s]
        # The watched values of a sample side by side, (R, 2 + 2n): v, F_int, |tau|, |qd|.
        n = max([len(x) for x in (self.tau_max, self.qd_max) if x is not None], default=0)
        inf = np.full(n, np.inf)
        joint_limits = [inf if x is None else x for x in (self.tau_max, self.qd_max)]
        limit_row = [[limits.max_tcp_speed_m_per_s, limits.max_F_int_N], *joint_limits]
        self._limit = np.tile(np.concatenate(limit_row), (R, 1))
        self._watch, self._watch_abs = np.zeros((R, 2 + 2 * n)), np.zeros((R, 2 + 2 * n))
        self._within = np.zeros((R, 2 + 2 * n), dtype=bool)
        self._zero_joints = np.zeros((R, n))
        self._inputs: tuple = ()  # the arrays of the last call and their (R, k) views
        self._rows = (np.zeros(R), np.zeros(R), np.zeros((R, n)), np.zeros((R, n)))
        #: What :meth:`step` returns when no loop stopped: a shared, read-only mask of zeros.
        self.no_stop = np.zeros(self.batch, dtype=bool)
        self.no_stop.setflags(write=False)
        self.reset()

    def reset(self) -> None:
        B, R = self.batch, self.batch * self.axes
        self._zi = np.zeros((len(self._hp_a) - 1, R))
        self._n = 0
        self._last_rms = np.full(R, np.inf)
        self._growing = np.zeros(R, dtype=int)
        self._loud = np.zeros(R, dtype=int)
        self.osc_rms = np.zeros(R)
        self.stopped = np.zeros(B, dtype=bool)
        self.stops: list[Stop | None] = [None] * B
        self._row_stopped, self._row_stops = self.stopped, self.stops
        if self.axes > 1:
            self._row_stopped = np.zeros(R, dtype=bool)
            self._row_stops = [None] * R

    def _stop(self, i: int, reason: StopReason, detail: str, new: np.ndarray, loops=False) -> None:
        """Row ``i`` (``loops``: loop ``i``) stopped now, unless it already was."""
        stopped, stops = (
            (self.stopped, self.stops) if loops else (self._row_stopped, self._row_stops)
        )
        if not stopped[i] and not new[i]:
            stops[i] = Stop(reason, detail)
            new[i] = True

    def _speed_force(self, v: np.ndarray, F: np.ndarray, new: np.ndarray, loops=False) -> None:
        """The TCP speed and F_int stops of the rows (``loops``: the loops' norms over r axes)."""
        lim, over = self.limits, f" over the {self.axes} axes" if loops else ""
        for i in np.flatnonzero(np.abs(v) > lim.max_tcp_speed_m_per_s):
            detail = f"TCP speed {v[i]:.3f} m/s beyond {lim.max_tcp_speed_m_per_s:g} m/s{over}"
            self._stop(i, StopReason.TCP_SPEED, detail, new, loops)
        for i in np.flatnonzero(np.abs(F) > lim.max_F_int_N):
            detail = f"|F_int| {abs(F[i]):.1f} N beyond {lim.max_F_int_N:g} N{over}"
            self._stop(i, StopReason.INTERACTION_FORCE, detail, new, loops)

    def step(
        self,
        v_tcp: np.ndarray,
        F_int: np.ndarray,
        tau_abs: np.ndarray | None = None,
        qd_abs: np.ndarray | None = None,
    ) -> np.ndarray:
        """One sample: ``v_tcp``, ``F_int`` (B,), with r > 1 (B, r); ``tau_abs``, ``qd_abs``
        (B, n): the largest since the last. Returns the mask (B,) of the loops that stopped now
        (:attr:`stops`), or the shared read-only :attr:`no_stop`."""
        x = (v_tcp, F_int, tau_abs, qd_abs)
        if self.axes > 1:  # a row per axis, the joints' values on every row
            rows = zip(x, self._rows, strict=True)
            x = tuple(
                None if a is None or not row.size else _fill(row, a, self.axes) for a, row in rows
            )
        new = None
        if self._all_within(x):
            self._window[self._n] = x[0]
        else:
            new = self._instantaneous(x)
        self._n += 1
        if self._n == self.window_n:
            if new is None:
                new = np.zeros(len(self._row_stopped), dtype=bool)
            self._window_end(new)
        if new is not None:
            self._row_stopped |= new
        if self.axes > 1:
            new = self._loops(new, v_tcp, F_int)
        return self.no_stop if new is None else new

    def _loops(self, rows: np.ndarray | None, v: np.ndarray, F: np.ndarray) -> np.ndarray | None:
        """The loops (B,) stopped now (None: none) by their rows (the first row stopped names the
        stop) or by the TCP speed and |F_int| (B, r) over the r axes (each axis within its
        limit, obliquely up to √r times them; summed in one order in any batch)."""
        B, r = self.batch, self.axes
        new = np.zeros(B, dtype=bool)
        if rows is not None:
            for i in np.flatnonzero(rows.reshape(B, r).any(axis=1) & ~self.stopped):
                a = int(np.flatnonzero(rows[i * r : (i + 1) * r])[0])
                stop = self._row_stops[i * r + a]
                if stop.reason not in _JOINT_REASONS:
                    stop = Stop(stop.reason, f"{stop.detail} along task axis {a + 1} of {r}")
                self.stops[i] = stop
                new[i] = True
        speed = np.sqrt(sum(v[:, a] * v[:, a] for a in range(r)))
        force = np.sqrt(sum(F[:, a] * F[:, a] for a in range(r)))
        self._speed_force(speed, force, new, loops=True)
        if not new.any():
            return None
        self.stopped |= new
        return new

    def _all_within(self, x: tuple) -> bool:
        """Every row of ``x`` (:meth:`step`'s inputs) finite and within every limit."""
        v_tcp, F_int, tau_abs, qd_abs = x
        c = self._inputs
        if not (c and c[0] is v_tcp and c[1] is F_int and c[2] is tau_abs and c[3] is qd_abs):
            # other input arrays than last time: their (R, k) views, made once per array
            R, zero = len(self._row_stopped), self._zero_joints
            joints = [zero if a is None or lim is None else a
                      for a, lim in ((tau_abs, self.tau_max), (qd_abs, self.qd_max))]  # fmt: skip
            c = (v_tcp, F_int, tau_abs, qd_abs, (v_tcp.reshape(R, 1), F_int.reshape(R, 1), *joints))
            self._inputs = c
        np.concatenate(c[4], axis=1, out=self._watch)
        np.abs(self._watch, self._watch_abs)
        np.less_equal(self._watch_abs, self._limit, self._within)
        return np.count_nonzero(self._within) == self._within.size

    def _instantaneous(self, x: tuple) -> np.ndarray:
        """The per-row checks, in the order of precedence of their reasons; a non-finite TCP
        speed enters the oscillation window as 0."""
        v_tcp, F_int, tau_abs, qd_abs = x
        new = np.zeros(len(self._row_stopped), dtype=bool)
        bad = ~(np.isfinite(v_tcp) & np.isfinite(F_int))
        for i in np.flatnonzero(bad):
            self._stop(i, StopReason.NON_FINITE, "non-finite TCP speed or F_int", new)
        self._speed_force(v_tcp, F_int, new)
        for arr, limit, reason, what, unit in (
            (tau_abs, self.tau_max, StopReason.TORQUE_LIMIT, "commanded torque", "N*m"),
            (qd_abs, self.qd_max, StopReason.JOINT_SPEED, "speed", "rad/s"),
        ):
            if arr is None or limit is None:
                continue
            over = arr > limit
            for i in np.flatnonzero(over.any(axis=1)):
                j = int(np.argmax(arr[i] / limit))
                value = f"{arr[i, j]:.4g} {unit} beyond its limit {limit[j]:.4g} {unit}"
                name = self.joint_names[j] if j < len(self.joint_names) else f"joint {j + 1}"
                self._stop(i, reason, f"{name} {what} {value}", new)
        self._window[self._n] = np.where(bad, 0.0, v_tcp)
        return new

    def _window_end(self, new: np.ndarray) -> None:
        """The oscillation rules at the end of a window of ``window_n`` samples."""
        lim = self.limits
        hp, self._zi = signal.lfilter(self._hp_b, self._hp_a, self._window, axis=0, zi=self._zi)
        # Sum of squares in sample order (as accumulated sample by sample).
        rms = np.sqrt(np.add.accumulate(hp * hp, axis=0)[-1] / self._n)
        self.osc_rms = rms
        grows = (rms > lim.osc_rms_floor_m_per_s) & (rms >= lim.osc_growth_factor * self._last_rms)
        self._growing = np.where(grows, self._growing + 1, 0)
        self._loud = np.where(rms > lim.osc_rms_limit_m_per_s, self._loud + 1, 0)
        self._last_rms = rms
        self._n = 0
        growing = f"growing x{lim.osc_growth_factor:g} per window for {lim.growth_windows} windows"
        loud = f"above {1e3 * lim.osc_rms_limit_m_per_s:g} mm/s for {lim.sustained_windows} windows"
        for i in np.flatnonzero(self._growing >= lim.growth_windows):
            detail = f"oscillation RMS {1e3 * rms[i]:.1f} mm/s {growing}"
            self._stop(i, StopReason.OSCILLATION, detail, new)
        for i in np.flatnonzero(self._loud >= lim.sustained_windows):
            detail = f"oscillation RMS {1e3 * rms[i]:.1f} mm/s {loud}"
            self._stop(i, StopReason.SUSTAINED_OSCILLATION, detail, new)
