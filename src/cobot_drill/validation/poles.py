"""Pole for pole: the episodes' dominant mode (σ [1/s], f [Hz]) beside the analysis of the robot
as simulated; goal |Δσ| ≤ 0.05 /s and |Δf| ≤ 2 % (docs/report.md)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from cobot_drill.analysis.loop import Corner
from cobot_drill.analysis.models import LoopModel, dominant
from cobot_drill.analysis.settings import Bounds
from cobot_drill.analysis.stability import corners_from_bounds
from cobot_drill.config import DEFAULT_ROBOT
from cobot_drill.experiments.episodes import (
    EpisodeResult,
    EpisodeSettings,
    EpisodeSpec,
    run_episodes,
)
from cobot_drill.model.robots import load_named_robot
from cobot_drill.run.backends import Backend
from cobot_drill.run.outputs import to_jsonable, write_json
from cobot_drill.run.provenance import with_provenance
from cobot_drill.validation.boundary import corner_episode, episode_loop_model, verdict_counts

#: The issue's agreement goals.
SIGMA_TOL_PER_S = 0.05
F_TOL_REL = 0.02


@dataclasses.dataclass(frozen=True)
class PolePoint:
    """One point: the pair, the corner and the stiffness, and the episode that realises it."""

    m: float
    b: float
    corner: Corner
    k_eq: float
    k_h: float
    group: str  # e.g. "k_eq=17000, m_eq=0, b_eq=0, m=20" (for tables and figures)
    case: str = "contact"  # "contact" (a board, the feed force) or "soft" (no board)

    def episode(self, band_hz: tuple[float, float] | None = None) -> EpisodeSpec:
        """The episode that realises this point, its mode looked for in ``band_hz``."""
        return corner_episode(self.corner, self.k_eq, self.m, self.b, self.k_h, band_hz=band_hz)


@dataclasses.dataclass(frozen=True)
class PoleComparison:
    """One point's episode beside the analysis' dominant pole (σ [1/s], f [Hz])."""

    point: PolePoint
    episode: EpisodeResult
    sigma_analytic: float
    f_analytic_hz: float

    @property
    def d_sigma(self) -> float:
        """σ_sim − σ_analysis [1/s] (nan when the episode gave no mode)."""
        return self.episode.sigma_per_s - self.sigma_analytic

    @property
    def d_f_rel(self) -> float:
        """(f_sim − f_analysis)/f_analysis [-]."""
        return (self.episode.f_hz - self.f_analytic_hz) / self.f_analytic_hz

    @property
    def within_goal(self) -> bool:
        return (
            math.isfinite(self.d_sigma)
            and abs(self.d_sigma) <= SIGMA_TOL_PER_S
            and abs(self.d_f_rel) <= F_TOL_REL
        )

    def as_dict(self) -> dict:
        e, p = self.episode, self.point
        ci = e.mode.sigma_ci if e.mode is not None else (math.nan, math.nan)
        fci = e.mode.f_ci if e.mode is not None else (math.nan, math.nan)
        return {
            "group": p.group,
            "m_kg": p.m,
            "b_N_s_per_m": p.b,
            "m_eq_kg": p.corner.m_eq,
            "b_eq_N_s_per_m": p.corner.b_eq,
            "k_eq_N_per_m": p.k_eq,
            "k_h_N_per_m": p.k_h,
            "verdict": e.verdict.value,
            "sigma_sim_per_s": e.sigma_per_s,
            "sigma_sim_ci_per_s": list(ci),
            "f_sim_hz": e.f_hz,
            "f_sim_ci_hz": list(fci),
            "sigma_analysis_per_s": self.sigma_analytic,
            "f_analysis_hz": self.f_analytic_hz,
            "d_sigma_per_s": self.d_sigma,
            "d_f_rel": self.d_f_rel,
            "within_goal": self.within_goal,
            "contact_fraction": e.contact_fraction,
            "note": e.note,
        }


def pole_points(
    model: LoopModel,
    k_eq: float = 17000.0,
    masses: Sequence[float] = (10.0, 20.0, 35.0, 50.0),
    offsets: Sequence[float] = (-40.0, 0.0, 40.0),
    bounds: Bounds | None = None,
    soft_model: LoopModel | None = None,
) -> list[PolePoint]:
    """The default points (docs/report.md), b placed around ``model``'s boundaries."""
    bounds = bounds or Bounds()
    out: list[PolePoint] = []
    k_h = min(bounds.k_h_max, k_eq)
    for corner in corners_from_bounds(bounds):
        for m in masses:
            b0 = model.lowest_stable_b(m, (corner,), k_eq)
            if b0 is None:
                continue
            group = f"k_eq={k_eq:g}, m_eq={corner.m_eq:g}, b_eq={corner.b_eq:g}, m={m:g}"
            out += [PolePoint(m, round(b0 + d, 1), corner, k_eq, k_h, group) for d in offsets]
    if soft_model is not None:
        k_soft = bounds.k_h_max
        for b_h in (0.0, bounds.b_h_max):
            corner = Corner(bounds.m_h_max, b_h)
            b0 = soft_model.lowest_stable_b(0.5, (corner,), k_soft)
            if b0 is None:
                continue
            group = f"soft: k_e=0, m=0.5, m_eq={corner.m_eq:g}, b_eq={b_h:g}"
            out += [
                PolePoint(0.5, round(b0 + d, 2), corner, k_soft, k_soft, group, "soft")
                for d in (-2.0, 0.0, 2.0)
            ]
    return out


def compare_poles(
    points: Sequence[PolePoint],
    models: dict[str, LoopModel],
    settings: EpisodeSettings | None = None,
    backend: Backend | None = None,
    band_hz: tuple[float, float] = (0.5, 20.0),
    chunk_size: int = 16,
    progress=None,
    robot: str = DEFAULT_ROBOT,
    runner: Callable[..., list[EpisodeResult]] = run_episodes,
) -> list[PoleComparison]:
    """Every point simulated beside its analysis' dominant pole (``models``: case -> loop model),
    the mode sought within 0.7-1.4x the analysis' frequency; ``runner`` runs the episodes."""
    settings = settings or EpisodeSettings()
    analytic = [dominant(models[p.case], p.m, p.b, p.corner, p.k_eq, band_hz) for p in points]
    specs = [
        p.episode((0.7 * f, 1.4 * f) if math.isfinite(f) else None)
        for p, (_, f) in zip(points, analytic, strict=True)
    ]
    res = runner(specs, settings, backend, chunk_size, robot=robot, progress=progress)
    return [PoleComparison(p, r, s, f) for p, r, (s, f) in zip(points, res, analytic, strict=True)]


def summary(comparisons: Sequence[PoleComparison]) -> dict:
    """Counts and the largest deviations."""
    ok = [c for c in comparisons if math.isfinite(c.d_sigma)]
    return {
        "points": len(comparisons),
        "with_a_simulated_mode": len(ok),
        "within_goal": sum(c.within_goal for c in comparisons),
        "max_abs_d_sigma_per_s": max((abs(c.d_sigma) for c in ok), default=math.nan),
        "max_abs_d_f_rel": max((abs(c.d_f_rel) for c in ok), default=math.nan),
        "goal": {"abs_d_sigma_per_s": SIGMA_TOL_PER_S, "abs_d_f_rel": F_TOL_REL},
        "verdict_counts": verdict_counts(c.episode.verdict.value for c in comparisons),
    }


def by_group(comparisons: Sequence[PoleComparison]) -> dict[str, list[PoleComparison]]:
    """The comparisons per point group, in order."""
    groups: dict[str, list[PoleComparison]] = {}
    for c in comparisons:
        groups.setdefault(c.point.group, []).append(c)
    return groups


def run_poles(
    robot: str = DEFAULT_ROBOT,
    k_eq: float = 17000.0,
    masses: Sequence[float] = (10.0, 20.0, 35.0, 50.0),
    settings: EpisodeSettings | None = None,
    backend: Backend | None = None,
    bounds: Bounds | None = None,
    soft: bool = True,
    progress: Callable[[str], None] | None = None,
) -> list[PoleComparison]:
    """The default points (docs/report.md) of ``robot``, simulated and analysed."""
    settings = settings or EpisodeSettings()
    bounds = bounds or Bounds()
    r = load_named_robot(robot)
    models = {"contact": episode_loop_model(r, settings, k_eq, bounds.k_h_max)}
    if soft:
        models["soft"] = episode_loop_model(r, settings, bounds.k_h_max, bounds.k_h_max)
    points = pole_points(
        models["contact"], k_eq, masses, bounds=bounds, soft_model=models.get("soft")
    )
    return compare_poles(points, models, settings, backend, progress=progress, robot=robot)


def plot_sigma_curves(comparisons: Sequence[PoleComparison], path: Path) -> None:
    """σ against b: simulation (markers) and analysis (lines), a panel per corner and case."""
    panels: dict[str, list[tuple[str, list[PoleComparison]]]] = {}
    for g, cs in by_group(comparisons).items():
        key = g.rsplit(", m=", 1)[0] if not g.startswith("soft") else "soft: k_e=0, m=0.5"
        panels.setdefault(key, []).append((g, sorted(cs, key=lambda c: c.point.b)))
    n = len(panels)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.8 * rows), squeeze=False)
    for k, (key, groups) in enumerate(panels.items()):
        ax = axes[k // cols][k % cols]
        for i, (g, cs) in enumerate(groups):
            col = f"C{i}"
            lab = g.rsplit(", ", 1)[-1] if not g.startswith("soft") else g.split(", ", 2)[-1]
            b, s = np.array([c.point.b for c in cs]), np.array([c.episode.sigma_per_s for c in cs])
            ax.plot(b, [c.sigma_analytic for c in cs], "-", color=col, lw=1.2)
            ci = np.array(
                [c.episode.mode.sigma_ci if c.episode.mode else (np.nan,) * 2 for c in cs]
            )
            err = np.vstack([s - ci[:, 0], ci[:, 1] - s])
            ax.errorbar(b, s, yerr=err, fmt="o", ms=4, color=col, capsize=2, label=lab)
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_title(key, fontsize=8)
        ax.set(xlabel="admittance damping b [N·s/m]", ylabel="growth rate σ [1/s]")
        ax.legend(fontsize=6, title="markers: simulation; lines: analysis", title_fontsize=6)
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    sm = summary(comparisons)
    fig.suptitle(
        f"Dominant mode, simulation vs the analysis of the robot as simulated: "
        f"{sm['within_goal']}/{sm['points']} within |Δσ| ≤ {SIGMA_TOL_PER_S} /s and "
        f"|Δf| ≤ {F_TOL_REL:.0%}; max |Δσ| {sm['max_abs_d_sigma_per_s']:.3f} /s",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_poles(
    comparisons: Sequence[PoleComparison],
    folder: Path,
    robot: str,
    configuration: Mapping[str, Any] | None = None,
    name: str = "poles",
    doc: Mapping[str, Any] | None = None,
) -> dict:
    """Write ``<name>.json`` (``doc``, default summary and points) and ``<name>.png``."""
    if doc is None:
        doc = {"summary": summary(comparisons), "points": [c.as_dict() for c in comparisons]}
    doc = to_jsonable(with_provenance({"robot": robot, **doc}, configuration))
    write_json(folder / f"{name}.json", doc)
    plot_sigma_curves(comparisons, folder / f"{name}.png")
    return doc
