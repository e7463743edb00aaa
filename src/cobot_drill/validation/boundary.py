"""The simulated stability boundary b_min(m) [N·s/m] per corner: the zero crossing of the MuJoCo
episodes' σ(b) [1/s], by a bracketing secant search (Illinois; docs/report.md); the episode of a
corner (:func:`corner_episode`) and the loop model the episodes run (:func:`episode_loop_model`)."""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence

from cobot_drill.analysis.loop import Corner
from cobot_drill.analysis.models import LoopModel
from cobot_drill.config import DEFAULT_ROBOT
from cobot_drill.control.spec import load_controller_spec
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.episodes import (
    EpisodeResult,
    EpisodeSettings,
    EpisodeSpec,
    run_episodes,
)
from cobot_drill.identification.plant import episode_loop_at
from cobot_drill.model.robot import RobotModel
from cobot_drill.run.backends import Backend

#: σ [1/s] given to an episode that grew but could not be fitted (for the secant only).
UNFITTED_GROWTH = 1.0

#: The issue's agreement goal: within 2 % or 10 N·s/m, whichever is larger.
REL_TOL = 0.02
ABS_TOL_N_S_PER_M = 10.0


@dataclasses.dataclass(frozen=True)
class BoundaryPoint:
    """Simulated ``b_sim`` ± ``b_sim_halfwidth`` (NaN: no bracket) beside the model's
    ``b_analytic`` [N·s/m] at one (m, corner); ``episodes``: (b, σ, verdict) in order."""

    m: float
    corner: Corner
    k_eq: float
    b_sim: float
    b_sim_halfwidth: float
    b_analytic: float
    episodes: tuple[tuple[float, float, str], ...]

    @property
    def offset(self) -> float:
        """b_sim − b_analytic [N·s/m]."""
        return self.b_sim - self.b_analytic

    @property
    def within_goal(self) -> bool:
        tol = max(REL_TOL * self.b_analytic, ABS_TOL_N_S_PER_M)
        return math.isfinite(self.offset) and abs(self.offset) <= tol

    def as_dict(self) -> dict:
        return {
            "m_kg": self.m,
            "m_eq_kg": self.corner.m_eq,
            "b_eq_N_s_per_m": self.corner.b_eq,
            "k_eq_N_per_m": self.k_eq,
            "b_sim_N_s_per_m": self.b_sim,
            "b_sim_halfwidth_N_s_per_m": self.b_sim_halfwidth,
            "b_analytic_N_s_per_m": self.b_analytic,
            "offset_N_s_per_m": self.offset,
            "within_goal": self.within_goal,
            "episodes": [
                {"b_N_s_per_m": b, "sigma_per_s": s, "verdict": v} for b, s, v in self.episodes
            ],
        }


def latency_samples(settings: EpisodeSettings) -> int:
    """The episodes' command latency in whole controller samples (the nearest)."""
    spec = settings.controller or load_controller_spec()
    return round(settings.faults.command.latency_ms * 1e-3 * spec.admittance_rate_hz)


def episode_loop_model(
    robot: RobotModel, settings: EpisodeSettings, k_eq: float, k_h_max: float = 401.0,
    label: str = "",
) -> LoopModel:  # fmt: skip
    """``robot``'s loop model as the episodes at ``k_eq`` run it: multibody, sampled, linearised
    where the feed force holds the bit (no board: nominal pose), with the command latency."""
    return episode_loop_at(
        robot, k_eq=k_eq, preload_N=settings.preload_N, k_h_max=k_h_max,
        controller=settings.controller, label=label, delay_samples=latency_samples(settings),
    )  # fmt: skip


def corner_episode(
    corner: Corner, k_eq: float, m: float, b: float, k_h_max: float = 401.0, **kw
) -> EpisodeSpec:
    """The episode of (m, b) at a corner: m_h = m_eq, b_h = b_eq, k_h = min(k_h_max, k_eq)."""
    k_h = min(k_h_max, k_eq)
    return EpisodeSpec(m=m, b=b, m_h=corner.m_eq, b_h=corner.b_eq, k_h=k_h, k_e=k_eq - k_h, **kw)


def episode_sigma(r: EpisodeResult) -> float:
    """σ [1/s] for a search: the fitted one, UNFITTED_GROWTH for an unfitted growth, else NaN."""
    if r.mode is not None:
        return r.sigma_per_s
    return UNFITTED_GROWTH if r.verdict.stable_side is False else math.nan


def secant_zero(x0: float, s0: float, x1: float, s1: float) -> float:
    """Where the line through (x0, σ0) and (x1, σ1) crosses σ = 0."""
    return x0 + s0 * (x1 - x0) / (s0 - s1)


def lowest_b(model: LoopModel, m: float, corner: Corner, k_eq: float) -> float:
    """``model``'s lowest stable b [N·s/m] at (m, corner, k_eq); NaN: none."""
    b = model.lowest_stable_b(m, (corner,), k_eq)
    return math.nan if b is None else b


def verdict_counts(verdicts: Iterable[str]) -> dict[str, int]:
    """How many of each verdict, in the verdicts' alphabetical order."""
    return dict(sorted(collections.Counter(verdicts).items()))


@dataclasses.dataclass
class _Search:
    m: float
    corner: Corner
    b_analytic: float
    lo: tuple[float, float] | None = None  # (b, σ) with σ > 0 (unstable side)
    hi: tuple[float, float] | None = None  # (b, σ) with σ < 0 (stable side)
    kept: str = ""
    done: bool = False
    history: list[tuple[float, float, str]] = dataclasses.field(default_factory=list)

    def next_b(self, tol_rel: float) -> float | None:
        if self.done:
            return None
        if self.lo is None:
            return 0.9 * self.hi[0] if self.hi is not None else 0.95 * self.b_analytic
        if self.hi is None:
            return 1.1 * self.lo[0]
        (b0, s0), (b1, s1) = self.lo, self.hi
        if abs(b1 - b0) <= tol_rel * b1:
            self.done = True
            return None
        return secant_zero(b0, s0, b1, s1)

    def take(self, b: float, r: EpisodeResult) -> None:
        s = episode_sigma(r)
        self.history.append((b, s, r.verdict.value))
        if math.isnan(s):
            self.done = True  # nothing to say: stop (reported with the bracket so far)
            return
        half = 0.0 if r.mode is None else 0.5 * (r.mode.sigma_ci[1] - r.mode.sigma_ci[0])
        if s > 0:  # replaces the unstable end; the stable end is kept
            if self.kept == "hi" and self.hi is not None:
                self.hi = (self.hi[0], 0.5 * self.hi[1])  # Illinois: an end kept twice, σ halved
            self.lo, self.kept = (b, s), "hi"
        else:
            if self.kept == "lo" and self.lo is not None:
                self.lo = (self.lo[0], 0.5 * self.lo[1])
            self.hi, self.kept = (b, s), "lo"
        if self.lo is not None and self.hi is not None and abs(s) <= max(half, 1e-4):
            self.done = True

    def result(self, k_eq: float) -> BoundaryPoint:
        b, hw = math.nan, math.nan
        if self.lo is not None and self.hi is not None:
            (b0, s0), (b1, s1) = self.lo, self.hi
            b = secant_zero(b0, s0, b1, s1) if s0 != s1 else 0.5 * (b0 + b1)
            hw = 0.5 * abs(b1 - b0)
        return BoundaryPoint(self.m, self.corner, k_eq, b, hw, self.b_analytic, tuple(self.history))


def simulated_boundary(
    model: LoopModel,
    masses: Sequence[float],
    corners: Sequence[Corner],
    k_eq: float = 17000.0,
    settings: EpisodeSettings | None = None,
    backend: Backend | None = None,
    k_h_max: float = 401.0,
    tol_rel: float = 0.005,
    max_rounds: int = 8,
    chunk_size: int = 40,
    progress: Callable[[str], None] | None = None,
    robot: str = DEFAULT_ROBOT,
) -> list[BoundaryPoint]:
    """The simulated b_min(m) per corner beside ``model``'s; ConfigError: no mass or corner,
    ``tol_rel`` outside (0, 0.5)."""
    if not masses or not corners:
        raise ConfigError("the boundary search needs at least one mass and one corner")
    if not 0 < tol_rel < 0.5:
        raise ConfigError(f"tol_rel = {tol_rel!r} must be in (0, 0.5)")
    settings = settings or EpisodeSettings()
    searches = []
    for c in corners:
        for m in masses:
            ba = lowest_b(model, m, c, k_eq)
            searches.append(_Search(float(m), c, ba, done=not math.isfinite(ba)))
    # Round 0: both ends of the ±5 % bracket.
    pending = [(s, f * s.b_analytic) for s in searches if not s.done for f in (0.95, 1.05)]
    for rnd in range(max_rounds):
        if not pending:
            break
        specs = [corner_episode(s.corner, k_eq, s.m, b, k_h_max) for s, b in pending]
        res = run_episodes(specs, settings, backend, chunk_size, robot=robot)
        for (s, b), r in zip(pending, res, strict=True):
            s.take(b, r)
        if progress is not None:
            open_ = sum(not s.done for s in searches)
            progress(f"round {rnd + 1}: {len(specs)} episodes, {open_} boundaries still open")
        pending = [(s, b) for s in searches if (b := s.next_b(tol_rel)) is not None]
    return [s.result(k_eq) for s in searches]
