"""Record the identification sweeps (reference and response [rad] per joint and frequency) to an
``.rrd``: each experiment re-run as the sweep runs it, its H checked (docs/recording.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr

from cobot_drill.config import DEFAULT_ROBOT
from cobot_drill.control.jpc import RATE_HZ, JointDynamics
from cobot_drill.identification.sweep import (
    SweepArm,
    SweepResult,
    plan_experiments,
    run_experiment_task,
    torque_budget,
)
from cobot_drill.model.robot import RobotModel
from cobot_drill.model.robots import load_named_robot
from cobot_drill.recording.blueprint import TIMELINE, sweep_blueprint
from cobot_drill.recording.palette import JOINT_COLORS, lighter
from cobot_drill.recording.scene import open_recording, send_series, time_column
from cobot_drill.run.backends import ProcessBackend

SAMPLES_PER_PERIOD = 50


def _shade(rgb, t: float):
    """``rgb`` from darker (``t = 0``) to lighter (``t = 1``)."""
    dark = tuple(round(0.6 * v) for v in rgb)
    return tuple(round(d + (lighter(rgb, 0.35)[k] - d) * t) for k, d in enumerate(dark))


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
    robot: RobotModel | None = None,
) -> tuple[Path, float]:
    """Re-run the sweep's experiments into ``path`` on ``robot`` (None: ``robot_name``'s); returns
    ``(path, max_rel_dev)``, the largest relative deviation of the re-run's H from the sweep's
    (0: reproduced, as it should be)."""
    budget = torque_budget(robot or load_named_robot(robot_name), sweep.q0)
    exps = plan_experiments(sweep.config, sweep.q0, dynamics, q_lower, q_upper, budget)
    arm = SweepArm(sweep.q0, dynamics, mode, robot_name, robot=robot)
    tasks = [(e, arm, True) for e in exps]  # as the sweep runs them, with the time series
    results = ProcessBackend(workers=sweep.config.workers).map(run_experiment_task, tasks)
    joints = sorted({e.joint for e in exps})
    rec = open_recording(Path(path), recording_id, sweep_blueprint(joints))
    # per joint, its experiments from the lowest frequency (darkest) to the highest (lightest)
    rank = {}
    for j in joints:
        exps_j = sorted((e.f0 * e.lines[0], i) for i, e in enumerate(exps) if e.joint == j)
        for r, (_, i) in enumerate(exps_j):
            rank[i] = r / max(1, len(exps_j) - 1)
    dev = 0.0
    try:
        for i, (e, s) in enumerate(zip(exps, results, strict=True)):
            frf = sweep.frf[e.joint]
            f_lines = e.f0 * np.asarray(e.lines)
            idx = [int(np.argmin(np.abs(frf.freqs_hz - f))) for f in f_lines]
            dev = max(dev, float(np.max(np.abs(s.H - frf.H[idx]) / np.abs(frf.H[idx]))))
            step = max(1, int(e.period_samples / (SAMPLES_PER_PERIOD * max(e.lines))))
            k = np.arange(0, e.n_samples, step)
            times = time_column(k * round(1e9 / RATE_HZ))
            f_hz = e.f0 * e.lines[0]
            base = f"/sweep/j{e.joint}/" + f"{e.kind}_{f_hz:.4g}Hz".replace(".", "p")
            c = _shade(JOINT_COLORS[e.joint - 1], rank[i])
            for name, arr, color, width in (
                ("reference", s.u, lighter(c, 0.55), 3.0),
                ("response", s.y, c, 1.5),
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
