"""The mechanism behind "A_V larger for III": Spearman's ρ between A_V and the damping ratio ζ =
-σ / sqrt(σ² + (2πf)²) of the loop's dominant pole over admittance pairs (docs/report.md)."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

from cobot_drill.analysis.loop import Corner
from cobot_drill.analysis.models import dominant
from cobot_drill.config import DEFAULT_ROBOT
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.experiments.metrics import TrialMetrics
from cobot_drill.experiments.trial import TrialConfig
from cobot_drill.identification.plant import SimPlantOptions, sim_loop
from cobot_drill.model.robots import load_named_robot
from cobot_drill.report.compare import mean_se
from cobot_drill.report.findings import SetTask, map_set_tasks, write_study
from cobot_drill.run.backends import Backend, LocalBackend
from cobot_drill.run.outputs import to_jsonable
from cobot_drill.world.human import HumanParams
from cobot_drill.world.workpiece import Material

#: The mechanism's sweep: b = 900 N·s/m and these masses [kg].
SWEEP_B = 900.0
SWEEP_MASSES = (10.0, 20.0, 35.0, 50.0, 65.0)


def default_pairs() -> tuple[tuple[str, float, float], ...]:
    """``(label, m, b)``: the b = 900 sweep, then the paper's sets not already in it."""
    labels = {(m, SWEEP_B): f"m={m:g}" for m in SWEEP_MASSES}
    for name, s in load_sets().items():
        at = (s.m, s.b)
        labels[at] = f"{name} (m={s.m:g})" if at in labels else f"{name} (m={s.m:g}, b={s.b:g})"
    return tuple((label, m, b) for (m, b), label in labels.items())


@dataclasses.dataclass(frozen=True)
class PairPoint:
    """One pair: the dominant pole of the analysis and the trials' A_V."""

    label: str
    m: float
    b: float
    sigma: float  # [1/s]
    f_hz: float
    zeta: float
    A_V: tuple[float, ...]  # per trial [m/s]
    A_V_rms: tuple[float, ...]
    A_V_broadband: tuple[float, ...]
    completed: int

    @property
    def mean_A_V(self) -> float:
        return float(np.mean(self.A_V))

    @property
    def se_A_V(self) -> float:
        return mean_se(self.A_V)[1] or 0.0


@dataclasses.dataclass(frozen=True)
class MechanismResult:
    """The sweep and its rank correlations (Spearman ρ and p between ζ and mean A_V)."""

    points: tuple[PairPoint, ...]
    corner: Corner
    k_eq: float
    rho: float
    p_value: float
    rho_rms: float
    rho_broadband: float
    rho_trials: float  # over every trial (ζ of its pair against its A_V)
    seed: int
    reps: int
    wall_s: float

    @property
    def holds(self) -> bool:
        """A_V rises as the damping falls: a negative rank correlation."""
        return self.rho < 0.0


def damping_ratio(sigma: float, f_hz: float) -> float:
    """ζ = -σ / sqrt(σ² + (2πf)²) of a complex pole pair σ ± j2πf."""
    return -sigma / math.hypot(sigma, 2.0 * math.pi * f_hz)


def spearman(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """Spearman's ρ and its p-value; (0, 1) when either input is constant (no rank order)."""
    if len(set(x)) < 2 or len(set(y)) < 2:
        return 0.0, 1.0
    r = stats.spearmanr(x, y)
    return float(r.statistic), float(r.pvalue)


def run_mechanism(
    human: HumanParams,
    trial: TrialConfig,
    material: Material,
    pairs: Sequence[tuple[str, float, float]] | None = None,
    seed: int = 0,
    reps: int = 4,
    backend: Backend | None = None,
    progress: Callable[[int, int], None] | None = None,
    robot: str = DEFAULT_ROBOT,
    controller: ControllerSpec | None = None,
) -> MechanismResult:
    """Trials and dominant poles of every pair (docs/report.md)."""
    pairs = tuple(pairs or default_pairs())
    backend = backend or LocalBackend()
    tasks = [
        SetTask(label, label, m, b, seed, reps, human, trial, material, robot, controller)
        for label, m, b in pairs
    ]
    t0 = time.perf_counter()
    results: list[tuple[TrialMetrics, ...]] = map_set_tasks(backend, tasks, progress)
    wall = time.perf_counter() - t0
    model = sim_loop(load_named_robot(robot), SimPlantOptions(), controller, k_e=material.k_e)
    corner = Corner(human.m_h, human.b_h)
    k_eq = material.k_e + human.k_h
    points = []
    for (label, m, b), ms in zip(pairs, results, strict=True):
        sigma, f = dominant(model, m, b, corner, k_eq)
        A_V = tuple(x.A_V for x in ms)
        A_V_rms = tuple(x.A_V_rms for x in ms)
        A_V_broadband = tuple(x.A_V_broadband for x in ms)
        done = sum(x.completed for x in ms)
        zeta = damping_ratio(sigma, f)
        points.append(PairPoint(label, m, b, sigma, f, zeta, A_V, A_V_rms, A_V_broadband, done))
    z = [p.zeta for p in points]
    rho, p_value = spearman(z, [p.mean_A_V for p in points])
    rho_rms = spearman(z, [float(np.mean(p.A_V_rms)) for p in points])[0]
    rho_broadband = spearman(z, [float(np.mean(p.A_V_broadband)) for p in points])[0]
    z_trials = [p.zeta for p in points for _ in p.A_V]
    rho_trials = spearman(z_trials, [a for p in points for a in p.A_V])[0]
    return MechanismResult(tuple(points), corner, k_eq, rho, p_value, rho_rms, rho_broadband,
                           rho_trials, seed, reps, wall)  # fmt: skip


def plot_mechanism(result: MechanismResult, path: Path) -> None:
    """A_V (mean ± standard error), A_V_rms and broadband A_V (with the spindle's vibration)
    against the dominant pole's ζ, each pair labelled."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    pts = sorted(result.points, key=lambda p: p.zeta)
    z = np.array([p.zeta for p in pts])
    mean, se = [1e3 * p.mean_A_V for p in pts], [1e3 * p.se_A_V for p in pts]
    label = f"A_V (2 Hz to H's corner), ρ = {result.rho:+.2f}"
    ax.errorbar(z, mean, yerr=se, fmt="o-", capsize=3, label=label)
    for key, fmt, what, rho in (
        ("A_V_rms", "s--", "A_V_rms", result.rho_rms),
        ("A_V_broadband", "^:", "A_V broadband (> 2 Hz)", result.rho_broadband),
    ):
        y = [1e3 * float(np.mean(getattr(p, key))) for p in pts]
        ax.plot(z, y, fmt, ms=4, label=f"{what}, ρ = {rho:+.2f}")
    for i, p in enumerate(pts):  # labels alternately above and below the line
        at = {"xytext": (5, 8 if i % 2 else -24), "textcoords": "offset points"}
        ax.annotate(f"{p.label}\n{p.f_hz:.1f} Hz", (p.zeta, 1e3 * p.mean_A_V), fontsize=7, **at)
    ax.set_xlabel(
        "damping ratio ζ of the loop's dominant pole (analysis of the robot as simulated)"
    )
    ax.set_ylabel("A_V in penetration [mm/s]")
    ax.set_title(
        f"A_V against the loop's damping (k_eq = {result.k_eq:g} N/m, corner m_h = "
        f"{result.corner.m_eq:g} kg, b_h = {result.corner.b_eq:g} N·s/m; "
        f"{result.reps} trials, seed {result.seed})",
        fontsize=8,
    )
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def mechanism_dict(result: MechanismResult) -> dict:
    """The JSON content of a mechanism check."""
    return to_jsonable(
        {
            "k_eq": result.k_eq,
            "corner": dataclasses.asdict(result.corner),
            "spearman_rho_zeta_vs_mean_A_V": result.rho,
            "p_value": result.p_value,
            "spearman_rho_zeta_vs_A_V_rms": result.rho_rms,
            "spearman_rho_zeta_vs_A_V_broadband": result.rho_broadband,
            "spearman_rho_zeta_vs_A_V_per_trial": result.rho_trials,
            "holds": result.holds,
            "seed": result.seed,
            "reps": result.reps,
            "wall_time_s": result.wall_s,
            "points": [
                dataclasses.asdict(p) | {"mean_A_V": p.mean_A_V, "se_A_V": p.se_A_V}
                for p in result.points
            ],
        }
    )


def write_mechanism(
    result: MechanismResult, folder: Path, configuration: Mapping[str, Any] | None = None
) -> Path:
    """``mechanism.json`` and ``mechanism.png`` into ``folder``; returns the figure's path."""
    doc = mechanism_dict(result)
    return write_study(folder, "mechanism", doc, configuration, lambda p: plot_mechanism(result, p))
