"""The paper's assumptions imposed in simulation (robot ``iiwa7_paper_ideal``): its worked
examples as episodes and its continuous boundary, against the paper's analysis (docs/report.md)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

from cobot_drill.analysis.loop import Corner
from cobot_drill.analysis.models import LoopModel, boundary_shift_table, dominant
from cobot_drill.control.spec import ControllerSpec, load_controller_spec
from cobot_drill.experiments.episodes import (
    EpisodeResult,
    EpisodeSettings,
    EpisodeSpec,
    run_episodes,
)
from cobot_drill.identification.plant import paper_loop, sim_loop, simulation_steps
from cobot_drill.model.robots import load_named_robot
from cobot_drill.resources import scenarios_dir
from cobot_drill.run.backends import Backend
from cobot_drill.validation.boundary import BoundaryPoint, lowest_b, simulated_boundary

#: The scenario's robot definition and controller (``scenarios/``).
ROBOT = "iiwa7_paper_ideal"
CONTROLLER_FILE = "controller_paper_ideal.toml"

#: The paper's board stiffness beside the hand's 401 N/m: k_eq = 17000 N/m.
K_H = 401.0
K_E = 16599.0

#: The goal of the boundary comparison: within 2 % of the paper's continuous boundary.
BOUNDARY_REL_TOL = 0.02


@dataclasses.dataclass(frozen=True)
class WorkedExample:
    """A worked example of the paper: the episode ``spec``, its verdict and ``quote``."""

    label: str
    spec: EpisodeSpec
    paper_stable: bool
    quote: str

    @property
    def corner(self) -> Corner:
        return Corner(self.spec.m_h, self.spec.b_h)

    @property
    def k_eq(self) -> float:
        return self.spec.k_h + self.spec.k_e


#: The paper's two worked examples, each a pair of episodes (Section "Stability maps").
WORKED_EXAMPLES = (
    WorkedExample(
        "m=50, b=780, m_h=5",
        EpisodeSpec(50.0, 780.0, 5.0, 0.0, K_H, K_E),
        True,
        "m = 50 kg, b = 780 Ns/m, selected for the upper limit of m_eq",
    ),
    WorkedExample(
        "m=50, b=780, hand released",
        EpisodeSpec(50.0, 780.0, 0.0, 0.0, K_H, K_E),
        False,
        "if a person completely releases her/his contact ... shifts to the unstable zone",
    ),
    WorkedExample(
        "k_e=0: m=0.5, b=17, b_h=0",
        EpisodeSpec(0.5, 17.0, 5.0, 0.0, K_H, 0.0),
        True,
        "m = 0.5 kg and b = 17 Ns/m considering only the lower bound b_eq = 0",
    ),
    WorkedExample(
        "k_e=0: m=0.5, b=17, b_h=41",
        EpisodeSpec(0.5, 17.0, 5.0, 41.0, K_H, 0.0),
        False,
        "the lowest allowable value for b is 23 Ns/m when b_eq increases to its maximum",
    ),
)

#: The boundary cases: (k_eq [N/m], masses [kg], corners); every mass at every corner. The
#: issue's m = 20 and 50 kg at the paper's two corners, and the soft case of the second example.
BOUNDARY_CASES: tuple[tuple[float, tuple[float, ...], tuple[Corner, ...]], ...] = (
    (K_H + K_E, (20.0, 50.0), (Corner(0.0, 0.0), Corner(5.0, 41.0))),
    (K_H, (0.5,), (Corner(5.0, 0.0), Corner(5.0, 41.0))),
)


@dataclasses.dataclass(frozen=True)
class ExampleOutcome:
    """A worked example's episode beside σ [1/s] of the paper's analysis and of the scenario's."""

    example: WorkedExample
    result: EpisodeResult
    sigma_paper: float
    sigma_sim_plant: float

    @property
    def reproduced(self) -> bool:
        """The episode's verdict is the paper's (an undecided or failed episode is not)."""
        return self.result.verdict.stable_side is self.example.paper_stable

    def as_dict(self) -> dict:
        r = self.result
        return {
            "example": self.example.label,
            "quote": self.example.quote,
            **dataclasses.asdict(self.example.spec),
            "paper_stable": self.example.paper_stable,
            "verdict": r.verdict.value,
            "sigma_sim_per_s": r.sigma_per_s,
            "sigma_ci_per_s": None if r.mode is None else [float(v) for v in r.mode.sigma_ci],
            "f_sim_hz": r.f_hz,
            "contact_fraction": r.contact_fraction,
            "sigma_paper_per_s": self.sigma_paper,
            "sigma_sim_plant_per_s": self.sigma_sim_plant,
            "reproduced": self.reproduced,
            "note": r.note,
        }


@dataclasses.dataclass(frozen=True)
class PaperIdealReport:
    """What :func:`run_paper_ideal` measured; ``steps``: paper's analysis to scenario."""

    examples: tuple[ExampleOutcome, ...]
    boundary: tuple[BoundaryPoint, ...]
    steps: tuple[dict, ...]
    sim_plant_boundary: tuple[float, ...]

    @property
    def examples_reproduced(self) -> bool:
        return all(e.reproduced for e in self.examples)

    def boundary_within(self, p: BoundaryPoint) -> bool:
        return math.isfinite(p.offset) and abs(p.offset) <= BOUNDARY_REL_TOL * p.b_analytic

    @property
    def boundary_reproduced(self) -> bool:
        return all(self.boundary_within(p) for p in self.boundary)

    def as_dict(self) -> dict:
        return {
            "robot": ROBOT,
            "controller": CONTROLLER_FILE,
            "examples": [e.as_dict() for e in self.examples],
            "examples_reproduced": self.examples_reproduced,
            "boundary": [
                {
                    **p.as_dict(),
                    "b_sim_plant_N_s_per_m": bs,
                    "offset_rel": p.offset / p.b_analytic,
                    "within_2_percent": self.boundary_within(p),
                }
                for p, bs in zip(self.boundary, self.sim_plant_boundary, strict=True)
            ],
            "boundary_reproduced": self.boundary_reproduced,
            "steps": list(self.steps),
        }


def paper_ideal_controller() -> ControllerSpec:
    """The scenario's controller specification (``scenarios/controller_paper_ideal.toml``)."""
    return load_controller_spec(scenarios_dir() / CONTROLLER_FILE)


def run_paper_ideal(
    settings: EpisodeSettings | None = None,
    backend: Backend | None = None,
    cases: Sequence[tuple[float, tuple[float, ...], tuple[Corner, ...]]] = BOUNDARY_CASES,
    progress: Callable[[str], None] | None = None,
) -> PaperIdealReport:
    """The worked examples and the boundary search in the paper-ideal scenario (the settings'
    controller replaced by the scenario's); the step table is of the first case."""
    controller = paper_ideal_controller()
    settings = dataclasses.replace(settings or EpisodeSettings(), controller=controller)
    robot = load_named_robot(ROBOT)
    paper = paper_loop(controller)
    sim_plant = sim_loop(robot, controller=controller, label="paper-ideal as simulated")
    specs = [e.spec for e in WORKED_EXAMPLES]
    results = run_episodes(specs, settings, backend, robot=ROBOT)
    examples = tuple(
        ExampleOutcome(e, r, _sigma(paper, e), _sigma(sim_plant, e))
        for e, r in zip(WORKED_EXAMPLES, results, strict=True)
    )
    if progress is not None:
        progress(
            f"worked examples: {sum(e.reproduced for e in examples)}/{len(examples)} as the paper"
        )
    boundary: list[BoundaryPoint] = []
    for k_eq, masses, corners in cases:
        boundary += simulated_boundary(
            paper, masses, corners, k_eq, settings, backend, progress=progress, robot=ROBOT
        )
    sim_b = tuple(float(lowest_b(sim_plant, p.m, p.corner, p.k_eq)) for p in boundary)
    k_eq, masses, corners = cases[0]
    steps = boundary_shift_table(
        simulation_steps(robot, controller=controller), masses, corners, k_eq
    )
    return PaperIdealReport(examples, tuple(boundary), tuple(steps), sim_b)


def _sigma(model: LoopModel, e: WorkedExample) -> float:
    return dominant(model, e.spec.m, e.spec.b, e.corner, e.k_eq)[0]
