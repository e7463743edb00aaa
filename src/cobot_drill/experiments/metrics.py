"""Per-trial metrics of the paper's experiment: A_V, A_V_rms, A_V_broadband [m/s], ε [mm],
contact losses, E_h [J] and the driving means (definitions and sources: docs/report.md)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import signal

from cobot_drill.experiments.trial import TrialOutcome, TrialPhase

#: The operator's bandwidth [Hz]: intentional human arm motion is band-limited to about 2 Hz (the
#: paper, citing Brooks 1990 and Dimeas 2016); A_V counts the velocity above it.
OPERATOR_BANDWIDTH_HZ = 2.0
#: Order of A_V's band edges (Butterworth).
FILTER_ORDER = 4
#: Half-cycles of the band-passed velocity change sign only beyond this dead band [m/s] (a
#: numerical floor against round-off, 1 % of the smallest A_V of interest).
SIGN_DEADBAND_M_PER_S = 1e-5


def loop_band(force_filter_cutoff_hz: float) -> tuple[float, float]:
    """A_V's band [Hz]: from the operator's bandwidth to the controller's force-filter corner."""
    return OPERATOR_BANDWIDTH_HZ, float(force_filter_cutoff_hz)


@dataclasses.dataclass(frozen=True)
class TrialMetrics:
    """Metrics of one trial (field names are the keys of ``summary.json``)."""

    rep: int
    hole: int
    completed: bool
    safety_stop: str | None
    stop_time_s: float | None
    depth_mm: float
    depth_error_mm: float
    A_V: float
    A_V_rms: float
    A_V_broadband: float
    depth_overshoot_mm: float
    contact_losses: int
    E_h_drive: float
    E_h_pen: float
    mean_F_h_drive: float
    mean_v_drive: float
    peak_F_int: float
    duration_s: float
    duration_drive_s: float
    duration_pen_s: float
    duration_withdraw_s: float
    #: the hand-guiding task only (None otherwise)
    lateral_error_at_contact_mm: float | None = None  # tip off the hole's axis at touch (None: no)
    path_deviation_max_mm: float | None = None  # tip off TaskGeometry.planned_path, driving, max
    A_V_lateral: float | None = None  # A_V across d in penetration, the larger lateral axis' [m/s]
    mean_F_h_lateral_drive: float | None = None  # mean |F_h| across d while driving [N]


def band_passed(v: np.ndarray, rate_hz: float, band_hz: tuple[float, float | None]) -> np.ndarray:
    """``v`` high-passed above ``band_hz[0]`` and, unless ``band_hz[1]`` is None, low-passed below
    ``band_hz[1]`` (causal Butterworth edges of :data:`FILTER_ORDER`, from a zero state: the
    signal is taken to start at rest)."""
    out = np.asarray(v, dtype=float)
    lo, hi = band_hz
    out = signal.sosfilt(signal.butter(FILTER_ORDER, lo, "high", fs=rate_hz, output="sos"), out)
    if hi is not None:
        out = signal.sosfilt(signal.butter(FILTER_ORDER, hi, "low", fs=rate_hz, output="sos"), out)
    return out


def half_cycle_peaks(v_hp: np.ndarray, deadband: float = SIGN_DEADBAND_M_PER_S) -> np.ndarray:
    """Peak |v_hp| of every complete half-cycle of ``v_hp`` (the parts between sign changes; a
    sign changes only beyond ``±deadband``). The first and the last part are cut by the window and
    do not count."""
    v = np.asarray(v_hp, dtype=float)
    sgn = np.where(v > deadband, 1, np.where(v < -deadband, -1, 0))
    nz = np.flatnonzero(sgn)
    if nz.size == 0:
        return np.zeros(0)
    # Each sample takes the sign of the last sample beyond the dead band (before the first one:
    # the first one's).
    filled = sgn[nz][np.maximum(np.searchsorted(nz, np.arange(v.size), side="right") - 1, 0)]
    starts = np.flatnonzero(np.diff(filled)) + 1
    if starts.size < 2:
        return np.zeros(0)
    peaks = np.maximum.reduceat(np.abs(v), np.concatenate([[0], starts]))
    return peaks[1:-1]


def oscillation_amplitude(
    v: np.ndarray,
    rate_hz: float,
    window: np.ndarray | None = None,
    band_hz: tuple[float, float | None] = (OPERATOR_BANDWIDTH_HZ, 5.0),
) -> tuple[float, float]:
    """A_V and A_V_rms [m/s] of the velocity ``v`` sampled at ``rate_hz`` (see the module
    docstring): band-passed over the whole signal, then measured over ``window`` (a boolean mask
    of the samples of one phase; None: all samples). ``(0, 0)`` for an empty window."""
    v = np.asarray(v, dtype=float)
    sel = np.ones(v.size, dtype=bool) if window is None else np.asarray(window, dtype=bool)
    if v.size < 3 or not sel.any():
        return 0.0, 0.0
    bp = band_passed(v, rate_hz, band_hz)[sel]
    peaks = half_cycle_peaks(bp)
    a_v = float(np.mean(peaks)) if peaks.size else 0.0
    return a_v, float(math.sqrt(2.0 * np.mean(bp**2)))


def contact_losses(F_contact: np.ndarray, window: np.ndarray) -> int:
    """How often the contact force drops back to 0 within ``window`` after it was positive."""
    F = np.asarray(F_contact, dtype=float)[np.asarray(window, dtype=bool)]
    on = F > 0.0
    return int(np.count_nonzero(on[:-1] & ~on[1:]))


def compute_metrics(outcome: TrialOutcome, rep: int) -> TrialMetrics:
    """Metrics of one trial from its log (see module docstring)."""
    log = outcome.log
    dt = 1.0 / outcome.rate_hz
    phase = log["phase"]
    drive = phase == TrialPhase.DRIVING
    pen = phase == TrialPhase.PENETRATION
    E_h = log["E_h"]
    E_drive = float(E_h[drive][-1]) if drive.any() else 0.0
    E_pen = float(E_h[pen][-1] - E_drive) if pen.any() else 0.0
    depth_mm = outcome.final_depth * 1e3
    band = loop_band(outcome.force_filter_cutoff_hz)
    a_v, a_v_rms = oscillation_amplitude(log["v"], outcome.rate_hz, pen, band)
    a_v_bb, _ = oscillation_amplitude(log["v"], outcome.rate_hz, pen, (band[0], None))
    geo = outcome.geometry
    guided = geo is not None and geo.guided  # not a paper's task with free axes of its own
    guide = _guide_metrics(outcome, drive, pen, band) if guided else {}
    return TrialMetrics(
        rep=rep,
        hole=outcome.hole,
        completed=outcome.completed,
        safety_stop=None if outcome.safety_stop is None else outcome.safety_stop.value,
        stop_time_s=outcome.stop_time,
        depth_mm=depth_mm,
        depth_error_mm=abs(depth_mm - outcome.target_depth * 1e3),
        A_V=a_v,
        A_V_rms=a_v_rms,
        A_V_broadband=a_v_bb,
        depth_overshoot_mm=depth_mm - outcome.target_depth * 1e3,
        contact_losses=contact_losses(log["F_contact"], pen),
        E_h_drive=E_drive,
        E_h_pen=E_pen,
        mean_F_h_drive=float(np.mean(np.abs(log["F_h"][drive]))) if drive.any() else 0.0,
        mean_v_drive=float(np.mean(log["v"][drive])) if drive.any() else 0.0,
        peak_F_int=float(np.max(np.abs(log["F_int"]))) if len(log["t"]) else 0.0,
        duration_s=float(log["t"][-1]) if len(log["t"]) else 0.0,
        duration_drive_s=float(np.count_nonzero(drive) * dt),
        duration_pen_s=float(np.count_nonzero(pen) * dt),
        duration_withdraw_s=float(np.count_nonzero(phase == TrialPhase.WITHDRAWAL) * dt),
        **guide,
    )


def _guide_metrics(
    outcome: TrialOutcome, drive: np.ndarray, pen: np.ndarray, band: tuple[float, float]
) -> dict[str, float | None]:
    """The hand-guiding task's fields of :class:`TrialMetrics` (see there)."""
    log, geo = outcome.log, outcome.geometry
    p = log.axes["x_axes"] @ geo.frame  # the tip, base frame (the task axes are orthonormal)
    touch = np.flatnonzero(log["F_contact"] > 0.5)
    lat_err = float(np.linalg.norm(geo.lateral(p[touch[0]]))) * 1e3 if touch.size else None
    dev = 0.0
    if drive.any():  # the distance to the plan: the reach's segment, then the hole's axis
        start, p_app, _ = geo.planned_path(outcome.approach_gap_m)
        q = p[drive]
        u = p_app - start
        s = np.clip((q - start) @ u / (u @ u), 0.0, 1.0)
        to_reach = np.linalg.norm(q - start - np.outer(s, u), axis=1)
        to_axis = np.linalg.norm(geo.lateral(q), axis=1)
        past = (q - p_app) @ geo.direction >= 0.0  # beyond the reach's end: the axis too
        dist = np.where(past, np.minimum(to_reach, to_axis), to_reach)
        dev = float(np.max(dist)) * 1e3
    v_lat = log.axes["v_axes"][:, 1:]
    a_v = max(oscillation_amplitude(v_lat[:, a], outcome.rate_hz, pen, band)[0] for a in (0, 1))
    F_lat = np.linalg.norm(log.axes["F_h_axes"][:, 1:][drive], axis=1)
    return {
        "lateral_error_at_contact_mm": lat_err,
        "path_deviation_max_mm": dev,
        "A_V_lateral": a_v,
        "mean_F_h_lateral_drive": float(np.mean(F_lat)) if drive.any() else 0.0,
    }
