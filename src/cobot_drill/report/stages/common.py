"""What every stage of the report shares: its inputs (:class:`Context`), the paper-beside-ours
:class:`Row` and the :class:`Section` a stage adds to the report."""

from __future__ import annotations

import dataclasses
import shutil
from collections.abc import Callable
from pathlib import Path

from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.experiments.session import SetPlan
from cobot_drill.experiments.trial import TrialConfig, load_trial_config
from cobot_drill.model.robot import RobotModel
from cobot_drill.report.document import Block, Figure
from cobot_drill.report.settings import ReproduceConfig
from cobot_drill.world.human import HumanParams, load_human
from cobot_drill.world.workpiece import Material, load_material


@dataclasses.dataclass(frozen=True)
class Context:
    """A stage's inputs: the report's folder, what to run, the default robot, a progress sink."""

    out: Path
    cfg: ReproduceConfig
    robot: RobotModel
    progress: Callable[[str], None]

    def folder(self, *parts: str) -> Path:
        """The new folder ``out/parts`` (FileExistsError if it exists)."""
        (path := self.out.joinpath(*parts)).mkdir(parents=True)
        return path

    def figure(self, src: Path, name: str, caption: str) -> Figure:
        """``src`` copied to ``out/figures/name``, as a report figure."""
        dst = self.out / "figures" / name
        dst.parent.mkdir(exist_ok=True)
        shutil.copyfile(src, dst)
        return Figure(dst.relative_to(self.out), caption)


@dataclasses.dataclass(frozen=True)
class Row:
    """One line of the report's table: a quantity, the paper's value, ours, and the verdict."""

    quantity: str
    paper: str
    ours: str
    tolerance: str
    passed: bool | None  # None: informational
    known: str = ""  # a failed row's known explanation (where the report explains it)

    def __post_init__(self) -> None:
        if self.passed is not None:  # a NumPy bool is stored as the verdict it is
            object.__setattr__(self, "passed", bool(self.passed))

    def cells(self) -> tuple[str, ...]:
        verdict = "-" if self.passed is None else ("pass" if self.passed else "FAIL")
        if self.passed is False and self.known:
            verdict = f"known deviation: {self.known}"
        return (self.quantity, self.paper, self.ours, self.tolerance, verdict)


def paper_experiment(seed: int) -> tuple[HumanParams, TrialConfig, Material, list[SetPlan]]:
    """The default operator, trial configuration and its material, and sets I-III
    (``paper_sets.toml``) as that operator's trial plans."""
    human, trial = load_human(), load_trial_config()
    plans = [SetPlan(n, AdmittancePair(m=s.m, b=s.b), human, seed) for n, s in load_sets().items()]
    return human, trial, load_material(trial.material), plans


def info(quantity: str, paper: str, ours: str) -> Row:
    """An informational row (no verdict)."""
    return Row(quantity, paper, ours, "informational", None)


@dataclasses.dataclass(frozen=True)
class Section:
    """What a stage adds: rows of the table, the paper's figures, blocks beyond the paper."""

    rows: tuple[Row, ...] = ()
    figures: tuple[Block, ...] = ()
    beyond: tuple[Block, ...] = ()


#: A stage's figures, by their name under ``figures/``.
Figures = dict[str, Figure]
