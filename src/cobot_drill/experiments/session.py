"""A set of drilling trials (the paper's 4 per parameter set): repetition ``r`` drills hole
``r % 4`` (a fresh board every 4) and draws from ``np.random.default_rng([seed, r])``; several
sets side by side, one batched loop per repetition: :func:`run_sets`."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from cobot_drill.analysis.switching import Schedule
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.guide import GuideConfig
from cobot_drill.experiments.metrics import TrialMetrics, compute_metrics
from cobot_drill.experiments.trial import DrillingTrial, TrialBatch, TrialConfig, TrialOutcome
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
    guide: GuideConfig | None = None  # the hand-guiding task's (None: the paper's task)

    @property
    def n(self) -> int:
        """The number of trials."""
        return len(self.metrics)


@dataclasses.dataclass(frozen=True)
class SetPlan:
    """One set of :func:`run_sets`: its label, pair, operator and seed."""

    name: str
    admittance: AdmittancePair
    human: HumanParams
    seed: int = 0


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
    guide: GuideConfig | None = None,
) -> SetResult:
    """Run ``reps`` trials of one pair (or of a ``schedule`` whose first mode is ``admittance``;
    check it first, :func:`~cobot_drill.validation.schedule.check_schedule_on`); ``on_trial(trial,
    rep, outcome)`` runs right after each, while ``trial`` still holds its scene."""
    _check_reps(reps)
    trial = DrillingTrial(
        robot, admittance, human, material, config, controller, schedule=schedule, guide=guide
    )
    plan = SetPlan(name, admittance, human, seed)
    return _run(trial, [plan], reps, progress, on_trial)[0]


def run_sets(
    robot: RobotModel,
    plans: Sequence[SetPlan],
    material: Material,
    config: TrialConfig,
    reps: int = 4,
    progress: Callable[[str], None] | None = None,
    controller: ControllerSpec | None = None,
) -> list[SetResult]:
    """The sets of ``plans`` side by side: repetition ``r`` of every set is one
    :class:`~.trial.TrialBatch` run (B = len(plans)); each set's trials and metrics are bit for
    bit those :func:`run_set` gives it alone."""
    _check_reps(reps)
    if not plans:
        return []
    trial = TrialBatch(
        robot, [p.admittance for p in plans], [p.human for p in plans],
        [material] * len(plans), config, controller,
    )  # fmt: skip
    return _run(trial, plans, reps, progress, None)


def _check_reps(reps: int) -> None:
    if isinstance(reps, bool) or not isinstance(reps, int) or reps < 1:
        raise ConfigError(f"reps must be an integer >= 1, got {reps!r}")


def _run(
    trial: TrialBatch,
    plans: Sequence[SetPlan],
    reps: int,
    progress: Callable[[str], None] | None,
    on_trial: Callable[[TrialBatch, int, TrialOutcome], None] | None,
) -> list[SetResult]:
    """Repetition ``r`` of every plan at hole ``r % 4`` (module docstring)."""
    B = len(plans)
    outcomes: list[list[TrialOutcome]] = [[] for _ in range(B)]
    metrics: list[list[TrialMetrics]] = [[] for _ in range(B)]
    for rep in range(reps):
        hole = rep % trial.workpieces[0].n_holes
        if hole == 0:
            for wp in trial.workpieces:
                wp.reset_board()
        rngs = [np.random.default_rng([p.seed, rep]) for p in plans]
        for i, outcome in enumerate(trial.run_all([hole] * B, rngs)):
            if on_trial is not None:
                on_trial(trial, rep, outcome)
            m = compute_metrics(outcome, rep)
            outcomes[i].append(outcome)
            metrics[i].append(m)
            if progress is not None:
                stop = f", safety stop: {m.safety_stop}" if m.safety_stop else ""
                progress(
                    f"  set {plans[i].name} trial {rep + 1}/{reps} (hole {hole}): depth "
                    f"{m.depth_mm:.2f} mm, A_V {m.A_V * 1e3:.3f} mm/s, {m.contact_losses} "
                    f"contact losses, {m.duration_s:.1f} s{stop}"
                )

    def result(i: int, p: SetPlan) -> SetResult:
        return SetResult(p.name, p.admittance, p.seed, tuple(outcomes[i]), tuple(metrics[i]),
                         trial.robot.name, p.human, trial.workpieces[i].material, trial.config,
                         trial.controller, trial.guide)  # fmt: skip

    return [result(i, p) for i, p in enumerate(plans)]
