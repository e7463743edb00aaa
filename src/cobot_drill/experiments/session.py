"""A set of drilling trials (the paper's 4 per parameter set): repetition ``r`` drills hole
``r % 4`` (a fresh board every 4) and draws from ``np.random.default_rng([seed, r])``."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from cobot_drill.analysis.switching import Schedule
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.metrics import TrialMetrics, compute_metrics
from cobot_drill.experiments.trial import DrillingTrial, TrialConfig, TrialOutcome
from cobot_drill.model.robot import RobotModel
from cobot_drill.world.human import HumanParams
from cobot_drill.world.workpiece import Material


@dataclasses.dataclass(frozen=True, eq=False)
class SetResult:
    """The trials of one parameter set in order, and the resolved inputs they ran with (None when
    not known; for the records)."""

    name: str  # "II", or a pair's "35,1100"
    admittance: AdmittancePair
    seed: int
    outcomes: tuple[TrialOutcome, ...]
    metrics: tuple[TrialMetrics, ...]
    robot: str | None = None
    human: HumanParams | None = None
    material: Material | None = None
    config: TrialConfig | None = None
    controller: ControllerSpec | None = None

    @property
    def n(self) -> int:
        """The number of trials."""
        return len(self.metrics)


def run_set(
    robot: RobotModel,
    name: str,
    admittance: AdmittancePair,
    human: HumanParams,
    material: Material,
    config: TrialConfig,
    reps: int = 4,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    on_trial: Callable[[DrillingTrial, int, TrialOutcome], None] | None = None,
    controller: ControllerSpec | None = None,
    schedule: Schedule | None = None,
) -> SetResult:
    """Run ``reps`` trials of one pair (or of a ``schedule`` whose first mode is ``admittance``;
    check it first, :func:`~cobot_drill.validation.schedule.check_schedule_on`); ``on_trial(trial,
    rep, outcome)`` runs right after each, while ``trial`` still holds its scene."""
    if isinstance(reps, bool) or not isinstance(reps, int) or reps < 1:
        raise ConfigError(f"reps must be an integer >= 1, got {reps!r}")
    trial = DrillingTrial(robot, admittance, human, material, config, controller, schedule=schedule)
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
                f"A_V {m.A_V * 1e3:.3f} mm/s, {m.contact_losses} contact losses, "
                f"{m.duration_s:.1f} s{stop}"
            )
    return SetResult(name, admittance, seed, tuple(outcomes), tuple(metrics), robot.name, human,
                     material, config, trial.controller)  # fmt: skip
