"""One-call experiments for a researcher's script: a trial or a set with any pair and inputs (a
name of ``scenarios/``, an own file or an object), e.g. ``run_trial(35.0, 1100.0,
material="my_study/mdf.toml", seed=0).metrics.A_V``; ``run_trial(m, b, seed=s)`` is the first
trial of ``run_drill.py --m M --b B --seed S``."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from cobot_drill.config import DEFAULT_ROBOT, toml_source
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.spec import CONTROLLER_FILE, ControllerSpec, load_controller_spec
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.guide import GuideConfig, check_drilling_frame, load_guide_config
from cobot_drill.experiments.metrics import TrialMetrics, compute_metrics
from cobot_drill.experiments.session import SetResult, run_set
from cobot_drill.experiments.trial import TrialBatch, TrialConfig, TrialOutcome, load_trial_config
from cobot_drill.model.robot import RobotModel
from cobot_drill.model.robots import check_drilling_robot, load_named_robot
from cobot_drill.run.quantities import (
    ADMITTANCE_DAMPING,
    ADMITTANCE_MASS,
    BATCH,
    BOARD_TILT,
    REPS,
    SEED,
)
from cobot_drill.world.human import HumanParams, load_human
from cobot_drill.world.workpiece import Material, load_material


@dataclasses.dataclass(frozen=True, eq=False)
class TrialResult:
    """One trial, its metrics and the resolved inputs it ran with (``default_rng([seed, 0])``)."""

    outcome: TrialOutcome
    metrics: TrialMetrics
    pair: AdmittancePair
    material: Material
    human: HumanParams
    config: TrialConfig
    controller: ControllerSpec
    seed: int
    guide: GuideConfig | None = None  # the hand-guiding task's (None: the paper's task)

    @property
    def completed(self) -> bool:
        return self.outcome.completed

    def summary(self) -> str:
        """One line: the pair, the outcome and the main metrics."""
        m = self.metrics
        stop = f", safety stop {m.safety_stop}" if m.safety_stop else ""
        return (
            f"m = {self.pair.m:g} kg, b = {self.pair.b:g} N·s/m on {self.material.name}: "
            f"{'completed' if m.completed else 'NOT completed'}{stop}; depth {m.depth_mm:.2f} "
            f"mm, A_V {m.A_V * 1e3:.3f} mm/s, {m.contact_losses} contact losses, "
            f"{m.duration_s:.1f} s"
        )


def resolve_inputs(
    material: str | Material | None = None,
    human: str | HumanParams = "human",
    trial: str | Path | TrialConfig = "trial",
    controller: str | Path | ControllerSpec | None = None,
    robot: str | RobotModel = DEFAULT_ROBOT,
) -> tuple[Material, HumanParams, TrialConfig, ControllerSpec, RobotModel]:
    """The configuration objects a trial runs with, from names, own files or objects (module
    docstring); ``material`` None: the trial settings' material. ConfigError: an unknown name,
    a bad file, a target depth not less than the board's thickness, a controller whose task frame
    a trial cannot run (:func:`~.guide.check_drilling_frame`)."""
    cfg = trial if isinstance(trial, TrialConfig) else load_trial_config(str(trial))
    hum = human if isinstance(human, HumanParams) else load_human(str(human))
    mat = material
    if not isinstance(mat, Material):
        mat = load_material(cfg.material if material is None else str(material))
    spec, source = controller, "controller"
    if not isinstance(spec, ControllerSpec):
        spec = load_controller_spec(None if controller is None else str(controller))
        source = toml_source(CONTROLLER_FILE if controller is None else str(controller))
    check_drilling_frame(spec, source)
    if not isinstance(robot, RobotModel):
        check_drilling_robot(str(robot))
    rob = robot if isinstance(robot, RobotModel) else load_named_robot(str(robot))
    if isinstance(material, str) and material != cfg.material:
        cfg = dataclasses.replace(cfg, material=material)  # the records name what was drilled
    elif isinstance(material, Material) and material.name != cfg.material:
        cfg = dataclasses.replace(cfg, material=f"{material.name} (given in code)")
    if hum.target_depth_m >= mat.thickness:
        raise ConfigError(
            f"target depth {hum.target_depth_m * 1e3:g} mm is not less than the board "
            f"thickness {mat.thickness * 1e3:g} mm of {mat.name}"
        )
    return mat, hum, cfg, spec, rob


def run_trial(
    m: float,
    b: float,
    *,
    material: str | Material | None = None,
    human: str | HumanParams = "human",
    trial: str | Path | TrialConfig = "trial",
    controller: str | Path | ControllerSpec | None = None,
    robot: str | RobotModel = DEFAULT_ROBOT,
    seed: int = 0,
    guide: str | Path | GuideConfig | None = None,
    tilt_deg: float | None = None,
) -> TrialResult:
    """One drilling trial with Y = 1/(m s + b) (m [kg], b [N*s/m]) at hole 0 of a fresh board;
    each input a name of ``scenarios/``, an own file or an object (:func:`resolve_inputs`);
    ``guide``: the hand-guiding task (a guide file or object), ``tilt_deg``: the board turned
    [deg] (default the trial settings').

    InputError: bad inputs (before anything runs); SimulationError: the state went non-finite.
    """
    inputs = dict(material=material, human=human, trial=trial, controller=controller, robot=robot)
    return run_batch([(m, b)], [seed], **inputs, batch=1, guide=guide, tilt_deg=tilt_deg)[0]


def run_batch(
    pairs: Sequence[tuple[float, float]],
    seeds: Sequence[int],
    *,
    material: str | Material | None = None,
    human: str | HumanParams = "human",
    trial: str | Path | TrialConfig = "trial",
    controller: str | Path | ControllerSpec | None = None,
    robot: str | RobotModel = DEFAULT_ROBOT,
    batch: int = 32,
    guide: str | Path | GuideConfig | None = None,
    tilt_deg: float | None = None,
) -> list[TrialResult]:
    """``run_trial(m, b, seed=s)`` for every ``(m, b)`` of ``pairs`` with its seed, ``batch`` at a
    time through one loop (:class:`~.trial.TrialBatch`): each result bit for bit run_trial's.

    InputError: bad inputs (before anything runs); SimulationError: a state went non-finite.
    """
    if len(pairs) != len(seeds):
        raise ConfigError(f"{len(pairs)} pairs and {len(seeds)} seeds: give one seed per pair")
    BATCH.check(batch, "batch")
    checked = [AdmittancePair(*check_pair(m, b)) for m, b in pairs]
    for s in seeds:
        SEED.check(s, "seed")
    mat, hum, cfg, spec, rob = resolve_inputs(material, human, trial, controller, robot)
    cfg, g = _task(cfg, guide, tilt_deg)
    out: list[TrialResult] = []
    for lo in range(0, len(checked), batch):
        part, part_seeds = checked[lo : lo + batch], seeds[lo : lo + batch]
        B = len(part)
        t = TrialBatch(rob, part, [hum] * B, [mat] * B, cfg, spec, guide=g)
        rngs = [np.random.default_rng([s, 0]) for s in part_seeds]
        for pair, s, o in zip(part, part_seeds, t.run_all([0] * B, rngs), strict=True):
            out.append(TrialResult(o, compute_metrics(o, 0), pair, mat, hum, cfg, spec, s, g))
    return out


def _task(
    cfg: TrialConfig, guide: str | Path | GuideConfig | None, tilt_deg: float | None
) -> tuple[TrialConfig, GuideConfig | None]:
    """The trial settings with ``tilt_deg`` (None: theirs) and the guide task's (None: none)."""
    if tilt_deg is not None:
        cfg = dataclasses.replace(cfg, board_tilt_deg=BOARD_TILT.check(tilt_deg, "tilt_deg"))
    if guide is not None and not isinstance(guide, GuideConfig):
        guide = load_guide_config(str(guide))
    return cfg, guide


def run_trials(
    m: float,
    b: float,
    reps: int = 4,
    *,
    name: str | None = None,
    material: str | Material | None = None,
    human: str | HumanParams = "human",
    trial: str | Path | TrialConfig = "trial",
    controller: str | Path | ControllerSpec | None = None,
    robot: str | RobotModel = DEFAULT_ROBOT,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    guide: str | Path | GuideConfig | None = None,
    tilt_deg: float | None = None,
) -> SetResult:
    """``reps`` trials of one pair as ``run_drill.py`` runs them (:func:`~cobot_drill.
    experiments.session.run_set`: hole ``r % 4``, generator ``default_rng([seed, r])``); inputs
    as :func:`run_trial`'s. ``name`` labels the set (default ``"M,B"``)."""
    pair = AdmittancePair(*check_pair(m, b))
    REPS.check(reps, "reps")
    SEED.check(seed, "seed")
    mat, hum, cfg, spec, rob = resolve_inputs(material, human, trial, controller, robot)
    cfg, g = _task(cfg, guide, tilt_deg)
    label = name or f"{pair.m:g},{pair.b:g}"
    return run_set(rob, label, pair, hum, mat, cfg, reps, seed, progress, None, spec, guide=g)


def check_pair(m: float, b: float) -> tuple[float, float]:
    """(m [kg], b [N*s/m]) as floats within the command line's ranges (:mod:`~.run.quantities`;
    InputError naming the argument and its range)."""
    return ADMITTANCE_MASS.check(m, "m"), ADMITTANCE_DAMPING.check(b, "b")
