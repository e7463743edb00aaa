"""A set of drilling trials (the paper's 4 repetitions per parameter set) and its outputs.

Repetition ``r`` drills hole ``r % 4`` of the board (a fresh board every 4 holes); its random
generator is ``np.random.default_rng([seed, r])``, so the same seed gives the same numbers.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np

from cobot_drill.admittance import AdmittanceConfig
from cobot_drill.human import HumanParams
from cobot_drill.metrics import TrialMetrics, compute_metrics
from cobot_drill.outputs import to_jsonable, write_json
from cobot_drill.robot import RobotModel
from cobot_drill.trial import DrillingTrial, TrialConfig, TrialOutcome
from cobot_drill.workpiece import Material


@dataclasses.dataclass(frozen=True, eq=False)
class SetResult:
    """The trials of one parameter set."""

    name: str
    admittance: AdmittanceConfig
    seed: int
    outcomes: tuple[TrialOutcome, ...]
    metrics: tuple[TrialMetrics, ...]


def run_set(
    robot: RobotModel,
    name: str,
    admittance: AdmittanceConfig,
    human: HumanParams,
    material: Material,
    config: TrialConfig,
    reps: int = 4,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    on_trial: Callable[[DrillingTrial, int, TrialOutcome], None] | None = None,
) -> SetResult:
    """Run ``reps`` trials of one admittance pair.

    Args:
        on_trial: called as ``on_trial(trial, rep, outcome)`` right after each trial, while the
            trial object still describes that trial's scene (e.g. to record it, see
            :class:`cobot_drill.recording.SetRecorder`).
    """
    if reps < 1:
        raise ValueError(f"reps must be >= 1, got {reps}")
    trial = DrillingTrial(robot, admittance, human, material, config)
    outcomes, metrics = [], []
    for rep in range(reps):
        hole = rep % trial.workpiece.n_holes
        if hole == 0:
            trial.workpiece.reset_board()
        outcome = trial.run(hole, np.random.default_rng([seed, rep]))
        if on_trial is not None:
            on_trial(trial, rep, outcome)
        m = compute_metrics(outcome, rep)
        outcomes.append(outcome)
        metrics.append(m)
        if progress is not None:
            stop = f", safety stop: {m.safety_stop}" if m.safety_stop else ""
            progress(
                f"  set {name} trial {rep + 1}/{reps} (hole {hole}): depth {m.depth_mm:.2f} mm, "
                f"A_V {m.A_V * 1e3:.3f} mm/s, {m.duration_s:.1f} s{stop}"
            )
    return SetResult(name, admittance, seed, tuple(outcomes), tuple(metrics))


def summary_dict(result: SetResult, extra: dict | None = None) -> dict:
    """The ``summary.json`` content of a set."""
    d = {
        "set": result.name,
        "m": result.admittance.m,
        "b": result.admittance.b,
        "seed": result.seed,
        "trials": [dataclasses.asdict(m) for m in result.metrics],
    }
    if extra:
        d.update(extra)
    return to_jsonable(d)


def write_set(result: SetResult, out_dir: Path, extra: dict | None = None) -> None:
    """``summary.json``, one ``trial_XX.npz`` of time series per trial, and figures."""
    from cobot_drill.trial_figures import plot_set_signals

    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / "summary.json", summary_dict(result, extra))
    for rep, outcome in enumerate(result.outcomes):
        arrays = outcome.log.as_dict()
        events = outcome.log.events
        np.savez_compressed(
            out_dir / f"trial_{rep:02d}.npz",
            event_t=np.array([e[0] for e in events]),
            event_text=np.array([e[1] for e in events]),
            **arrays,
        )
    plot_set_signals(result, out_dir / "signals.png")


def format_table(result: SetResult) -> str:
    """Console table of the trials' metrics."""
    head = (
        f"{'rep':>3} {'hole':>4} {'done':>5} {'depth':>7} {'eps':>6} {'A_V':>8} {'F_h drv':>8} "
        f"{'v drv':>7} {'E_h drv':>8} {'E_h pen':>8} {'F_int pk':>8} {'time':>6}  stop"
    )
    units = (
        f"{'':>3} {'':>4} {'':>5} {'[mm]':>7} {'[mm]':>6} {'[mm/s]':>8} {'[N]':>8} "
        f"{'[mm/s]':>7} {'[J]':>8} {'[J]':>8} {'[N]':>8} {'[s]':>6}"
    )
    rows = [head, units]
    for m in result.metrics:
        rows.append(
            f"{m.rep:>3} {m.hole:>4} {'yes' if m.completed else 'no':>5} {m.depth_mm:7.2f} "
            f"{m.depth_error_mm:6.2f} {m.A_V * 1e3:8.3f} {m.mean_F_h_drive:8.1f} "
            f"{m.mean_v_drive * 1e3:7.1f} {m.E_h_drive:8.2f} {m.E_h_pen:8.2f} {m.peak_F_int:8.1f} "
            f"{m.duration_s:6.1f}  {m.safety_stop or '-'}"
        )
    return "\n".join(rows)
