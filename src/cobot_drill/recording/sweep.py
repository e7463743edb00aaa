"""Record the identification sweeps (reference and response [rad] per joint and frequency) to an
``.rrd``: each experiment re-run, its DFT checked against the sweep's H (docs/recording.md)."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import multiprocessing
import os
from pathlib import Path

import numpy as np
import rerun as rr

from cobot_drill.config import DEFAULT_ROBOT
from cobot_drill.control.jpc import RATE_HZ, JointDynamics
from cobot_drill.identification.sweep import (
    Experiment,
    SweepArm,
    SweepResult,
    analyse,
    plan_experiments,
    simulate_experiment,
    torque_budget,
)
from cobot_drill.model.robots import load_named_robot
from cobot_drill.recording.blueprint import TIMELINE, sweep_blueprint
from cobot_drill.recording.palette import JOINT_COLORS, lighter
from cobot_drill.recording.scene import open_recording, send_series, time_column

SAMPLES_PER_PERIOD = 50


@dataclasses.dataclass(frozen=True, eq=False)
class ExperimentSeries:
    """Time series of one experiment at 1 kHz: reference and response deviations from q0 [rad]."""

    exp: Experiment
    reference: np.ndarray
    response: np.ndarray
    H: np.ndarray  # analyse() of this run at the experiment's lines


def experiment_series(exp: Experiment, arm: SweepArm) -> ExperimentSeries:
    """Simulate one experiment exactly as the sweep does
    (:func:`~cobot_drill.identification.sweep.simulate_experiment`), keeping its time series."""
    du, y, *_ = simulate_experiment(exp, arm)
    s = exp.measure_start
    _, H, _, _ = analyse(exp, y[s:], du[s:])
    return ExperimentSeries(exp, du, y, H)


def _shade(rgb, t: float):
    """``rgb`` from darker (``t = 0``) to lighter (``t = 1``)."""
    dark = tuple(round(0.6 * v) for v in rgb)
    return tuple(round(d + (lighter(rgb, 0.35)[k] - d) * t) for k, d in enumerate(dark))


def _label(exp: Experiment) -> str:
    f = exp.f0 * exp.lines[0]
    return f"{exp.kind}_{f:.4g}Hz".replace(".", "p")


def record_sweep(
    sweep: SweepResult,
    dynamics: JointDynamics,
    path: str | Path,
    *,
    mode: str = "computed_torque",
    q_lower: np.ndarray,
    q_upper: np.ndarray,
    recording_id: str = "identification_sweep",
    robot_name: str = DEFAULT_ROBOT,
) -> tuple[Path, float]:
    """Re-run the sweep's experiments into ``path``; returns ``(path, max_rel_dev)``, the largest
    relative deviation of the re-run's H from the sweep's (0: reproduced, as it should be)."""
    budget = torque_budget(load_named_robot(robot_name), sweep.q0)
    exps = plan_experiments(sweep.config, sweep.q0, dynamics, q_lower, q_upper, budget)
    workers = max(1, min(sweep.config.workers or (os.cpu_count() or 1), len(exps)))
    arm = SweepArm(sweep.q0, dynamics, mode, robot_name)
    if workers == 1:
        series = [experiment_series(e, arm) for e in exps]
    else:
        ctx = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            series = list(pool.map(experiment_series, exps, [arm] * len(exps)))
    joints = sorted({s.exp.joint for s in series})
    rec = open_recording(Path(path), recording_id, sweep_blueprint(joints))
    # per joint, its experiments from the lowest frequency (darkest) to the highest (lightest)
    rank = {}
    for j in joints:
        exps_j = sorted(
            (s.exp.f0 * s.exp.lines[0], i) for i, s in enumerate(series) if s.exp.joint == j
        )
        for r, (_, i) in enumerate(exps_j):
            rank[i] = r / max(1, len(exps_j) - 1)
    dev = 0.0
    try:
        for i, s in enumerate(series):
            e = s.exp
            frf = sweep.frf[e.joint]
            f_lines = e.f0 * np.asarray(e.lines)
            idx = [int(np.argmin(np.abs(frf.freqs_hz - f))) for f in f_lines]
            dev = max(dev, float(np.max(np.abs(s.H - frf.H[idx]) / np.abs(frf.H[idx]))))
            step = max(1, int(e.period_samples / (SAMPLES_PER_PERIOD * max(e.lines))))
            k = np.arange(0, e.n_samples, step)
            times = time_column(k * round(1e9 / RATE_HZ))
            base = f"/sweep/j{e.joint}/{_label(e)}"
            c = _shade(JOINT_COLORS[e.joint - 1], rank[i])
            f_hz = e.f0 * e.lines[0]
            for name, arr, color, width in (
                ("reference", s.reference, lighter(c, 0.55), 3.0),
                ("response", s.response, c, 1.5),
            ):
                label = f"j{e.joint} {name} {f_hz:.3g} Hz [rad]"
                lines = rr.SeriesLines(colors=[color], names=[label], widths=[width])
                send_series(rec, f"{base}/{name}", lines, times, rr.Scalars.columns(scalars=arr[k]))
            rec.set_time(TIMELINE, duration=np.timedelta64(0, "ns"))
            lines = ", ".join(
                f"{f:.4g} Hz: |H| {abs(h):.4f}, arg H {np.degrees(np.angle(h)):.2f}°"
                for f, h in zip(f_lines, s.H, strict=True)
            )
            rec.log("/events", rr.TextLog(f"joint {e.joint} {e.kind} {base}: {lines}"))
    finally:
        rec.flush()
        rec.disconnect()
    return Path(path), dev
