"""The design's recommendation checked in simulation: trials per pair, and the measured
worst-case gain margin 20 log10 κ* [dB] beside the predicted (docs/report.md, stage 5)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np

from cobot_drill.analysis.box import BoxPoint, UncertaintyBox
from cobot_drill.analysis.design import (
    DesignMap,
    DesignPoint,
    Recommendation,
    design_map,
    place,
    place_sets,
    recommend,
)
from cobot_drill.analysis.rays import RayEngine, RayGrid
from cobot_drill.analysis.robustness import worst_case
from cobot_drill.analysis.settings import load_analysis_config
from cobot_drill.analysis.switching import Schedule, load_schedule
from cobot_drill.config import DEFAULT_ROBOT, toml_source
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.control.parameter_sets import SETS_FILE, load_sets
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.episodes import EpisodeSettings, EpisodeSpec, run_episodes
from cobot_drill.experiments.metrics import TrialMetrics, compute_metrics
from cobot_drill.experiments.trial import DrillingTrial, load_trial_config
from cobot_drill.identification.plant import configured_plant
from cobot_drill.model.robots import load_named_robot
from cobot_drill.run.backends import Backend, LocalBackend
from cobot_drill.validation.boundary import episode_loop_model, episode_sigma, secant_zero
from cobot_drill.world.human import load_human
from cobot_drill.world.workpiece import load_material

#: The schedule checked beside the fixed pairs (scenarios/schedules/).
SCHEDULE = "schedules/transparent_robust"
#: Metrics of the table: (TrialMetrics field, label, unit, scale, better when lower).
METRICS = (
    ("mean_F_h_drive", "F_h driving", "N", 1.0, True),
    ("E_h_drive", "E_h driving", "J", 1.0, True),
    ("mean_v_drive", "v driving", "mm/s", 1e3, False),
    ("A_V", "A_V penetration", "mm/s", 1e3, True),
    ("depth_error_mm", "ε", "mm", 1.0, True),
)
#: Tolerance of "no loss of robustness" [dB].
MARGIN_TOL_DB = 0.1


@dataclasses.dataclass(frozen=True)
class Candidate:
    """A pair (a schedule: its first mode), the schedule if any, and the predicted worst-case
    margin [dB] (a schedule: its modes' least)."""

    name: str
    pair: AdmittancePair
    schedule: Schedule | None
    margin_db: float


@dataclasses.dataclass(frozen=True)
class MeasuredMargin:
    """One pair's simulated gain margin 20 log10 κ* [dB] at the box's worst case ``at`` (NaN:
    none bracketed, ± ``bracket_db``) beside ``predicted_db``; ``episodes``: (κ, σ [1/s],
    verdict)."""

    name: str
    m_kg: float
    b_N_s_per_m: float
    predicted_db: float
    measured_db: float
    bracket_db: float
    episodes: tuple[tuple[float, float, str], ...]
    at: BoxPoint | None = None


@dataclasses.dataclass(frozen=True)
class DesignCheck:
    """Everything :func:`check_design` measured (docs/report.md)."""

    candidates: tuple[Candidate, ...]
    trials: dict[str, tuple[TrialMetrics, ...]]
    margins: tuple[MeasuredMargin, ...]
    recommended: DesignPoint
    set_ii: DesignPoint
    design: DesignMap | None = None
    recommendation: Recommendation | None = None
    placed: tuple[DesignPoint, ...] = ()

    def stats(self, name: str, field: str) -> tuple[float, float, int]:
        """(mean, standard deviation, n) of a metric over a candidate's trials."""
        vals = np.array([getattr(t, field) for t in self.trials[name]], dtype=float)
        return float(vals.mean()), float(vals.std(ddof=1)) if vals.size > 1 else math.nan, vals.size

    def beats_set_ii(self, name: str = "recommended") -> tuple[bool, list[str]]:
        """Whether ``name`` beats set II on driving at no loss of robustness; the reasons if not."""
        why = []
        for field, label, _, _, lower in METRICS[:3]:
            (a, sa, na), (b, sb, nb) = self.stats(name, field), self.stats("II", field)
            se = math.sqrt((sa**2 / na if na > 1 else 0.0) + (sb**2 / nb if nb > 1 else 0.0))
            better = (a < b - se) if lower else (a > b + se)
            if not better:
                why.append(f"{label}: {a:.4g} vs set II's {b:.4g} (± {se:.2g})")
        cand = next(c for c in self.candidates if c.name == name)
        ii = next(c for c in self.candidates if c.name == "II")
        if cand.margin_db < ii.margin_db - MARGIN_TOL_DB:
            why.append(f"predicted margin {cand.margin_db:.2f} dB < set II's {ii.margin_db:.2f}")
        meas = {m.name: m.measured_db for m in self.margins}
        mine = [v for k, v in meas.items() if k == name or k.startswith(f"{name}:")]
        if mine and "II" in meas and min(mine) < meas["II"] - MARGIN_TOL_DB:
            why.append(f"measured margin {min(mine):.2f} dB < set II's {meas['II']:.2f}")
        return not why, why

    def to_dict(self) -> dict:
        rows = {}
        for c in self.candidates:
            rows[c.name] = {
                "m_kg": c.pair.m,
                "b_N_s_per_m": c.pair.b,
                "predicted_margin_db": c.margin_db,
                "schedule": None if c.schedule is None else c.schedule.to_dict(),
                "metrics": {
                    f: dict(zip(("mean", "std", "n"), self.stats(c.name, f), strict=True))
                    for f, *_ in METRICS
                },
            }
        ok, why = self.beats_set_ii()
        return {
            "candidates": rows,
            "measured_margins": [dataclasses.asdict(m) for m in self.margins],
            "recommended": self.recommended.to_dict(),
            "set_II": self.set_ii.to_dict(),
            "recommendation_beats_set_II": ok,
            "why_not": why,
        }


def _trial_task(task: tuple, threads: int) -> list[TrialMetrics]:
    """One candidate's trials of one seed (a runner task)."""
    del threads
    m, b, schedule_name, seed, reps, spec, robot_name = task
    robot = load_named_robot(robot_name)
    schedule = None if schedule_name is None else load_schedule(schedule_name)
    trial = DrillingTrial(
        robot, AdmittancePair(m, b), load_human(), load_material(), load_trial_config(), spec,
        schedule=schedule,
    )  # fmt: skip
    out = []
    for rep in range(reps):
        hole = rep % trial.workpiece.n_holes
        if hole == 0:
            trial.workpiece.reset_board()
        o = trial.run(hole, np.random.default_rng([seed, rep]))
        out.append(compute_metrics(o, rep))
    return out


@dataclasses.dataclass
class _MarginSearch:
    name: str
    m: float
    b: float
    pred: float
    at: BoxPoint
    lo: tuple[float, float] | None = None  # (κ, σ) stable, the largest
    hi: tuple[float, float] | None = None  # (κ, σ) unstable, the smallest
    pending: list[float] = dataclasses.field(default_factory=list)
    hist: list[tuple[float, float, str]] = dataclasses.field(default_factory=list)

    def secant(self) -> tuple[float, float, float]:
        """(x, ln κ_lo, ln κ_hi): σ = 0 on the secant in ln κ at x."""
        (k0, s0), (k1, s1) = self.lo, self.hi
        a, b = math.log(k0), math.log(k1)
        return secant_zero(a, s0, b, s1), a, b


def _measure_margins(
    pairs: Sequence[tuple[str, float, float, float, BoxPoint]],
    settings: EpisodeSettings,
    backend: Backend | None,
    rounds: int = 5,
    tol_db: float = 0.05,
    robot: str = DEFAULT_ROBOT,
) -> list[MeasuredMargin]:
    """Batched secant searches on ln κ for (name, m, b, predicted dB, the box's point)."""
    k_h = 401.0
    state = [_MarginSearch(*p) for p in pairs]
    for s in state:
        k0 = 10 ** (s.pred / 20.0)
        s.pending = [k0 * 0.97, k0 * 1.03]
    for _ in range(rounds):
        jobs = [(s, k) for s in state for k in s.pending]
        if not jobs:
            break
        specs = [
            EpisodeSpec(m=s.m / k, b=s.b / k, m_h=s.at.m_eq_kg, b_h=s.at.b_eq_N_s_per_m,
                        k_h=k_h, k_e=s.at.k_eq_N_per_m - k_h)
            for s, k in jobs
        ]  # fmt: skip
        res = run_episodes(specs, settings, backend, robot=robot)
        for (s, k), r in zip(jobs, res, strict=True):
            sig = episode_sigma(r)
            s.hist.append((float(k), float(sig), r.verdict.value))
            if not math.isfinite(sig):
                continue
            if sig > 0:  # unstable: κ beyond the margin (the loop gain too high)
                if s.hi is None or k < s.hi[0]:
                    s.hi = (k, sig)
            elif s.lo is None or k > s.lo[0]:
                s.lo = (k, sig)
        for s in state:
            s.pending = []
            if s.lo is None:
                s.pending = [min(k for k, *_ in s.hist) * 0.9]
            elif s.hi is None:
                s.pending = [max(k for k, *_ in s.hist) * 1.1]
            elif 20 * math.log10(s.hi[0] / s.lo[0]) > 2 * tol_db:
                x, a, b = s.secant()
                s.pending = [math.exp(min(max(x, a + 0.1 * (b - a)), b - 0.1 * (b - a)))]
    out = []
    for s in state:
        meas, half = math.nan, math.nan
        if s.lo is not None and s.hi is not None:
            x, a, b = s.secant()
            meas, half = 20 * x / math.log(10), 10 * (b - a) / math.log(10)
        out.append(MeasuredMargin(s.name, s.m, s.b, s.pred, meas, half, tuple(s.hist), s.at))
    return out


def check_design(
    seeds: Sequence[int] = (0, 1, 2),
    reps: int = 4,
    backend: Backend | None = None,
    schedule: str = SCHEDULE,
    progress: Callable[[str], None] | None = None,
    controller: ControllerSpec | None = None,
    robot_name: str = DEFAULT_ROBOT,
) -> DesignCheck:
    """Recommend on the robot as simulated (set II's margin required), then run the trials and
    measure the margins, all with ``controller`` (default controller.toml); ConfigError before any
    work: a set of paper_sets.toml named like a candidate ("recommended", "schedule")."""
    sets = load_sets()
    for own in ("recommended", "schedule"):  # the candidates' names: trials are kept by name
        if own in sets:
            raise ConfigError(
                f"{toml_source(SETS_FILE)}: a set named {own!r} has the name of one of "
                "check_design's own candidates; rename the set"
            )
    say = progress or (lambda _s: None)
    backend = backend or LocalBackend()
    robot = load_named_robot(robot_name)
    config = load_analysis_config(controller=controller)
    settings = EpisodeSettings(controller=config.controller)
    model = episode_loop_model(robot, settings, 17000.0, label=f"{robot.name} as simulated")
    engine = RayEngine(model)
    plant = configured_plant(robot, load_joint_dynamics(robot.joint_dynamics), site=robot.tcp_site)
    box = UncertaintyBox.from_bounds(config.bounds)
    grid = RayGrid.covering((1.0, 60.0), (10.0, 1600.0), 41, 41)
    dmap = design_map(engine, plant, grid, box, config.cost, engine.filt)
    placed = {p.name: p for p in place_sets(sets, engine, dmap, plant, box)}
    recommendation = recommend(box, max(0.0, placed["II"].margin_db), engine, plant, dmap)
    rec = recommendation.point
    rec = place("recommended", rec.m_kg, rec.b_N_s_per_m, engine, dmap, plant, box)
    say(
        f"design: recommended m = {rec.m_kg:.2f} kg, b = {rec.b_N_s_per_m:.1f} N*s/m "
        f"({rec.margin_db:.2f} dB, C {rec.cost:.3f}; set II {placed['II'].margin_db:.2f} dB, "
        f"C {placed['II'].cost:.3f})"
    )
    sch = load_schedule(schedule)
    sch_margin = min(worst_case(engine, md.m_kg, md.b_N_s_per_m, box).value for md in sch.modes)
    first = sch.modes[0]
    rows = [(n, sets[n].m, sets[n].b, None, placed[n].margin_db) for n in sets]
    rows.append(("recommended", rec.m_kg, rec.b_N_s_per_m, None, rec.margin_db))
    rows.append(("schedule", first.m_kg, first.b_N_s_per_m, sch, sch_margin))
    cands = [Candidate(n, AdmittancePair(m, b), sc, margin) for n, m, b, sc, margin in rows]
    tasks = [
        (c.pair.m, c.pair.b, None if c.schedule is None else schedule, int(s), int(reps),
         config.controller, robot_name)
        for c in cands for s in seeds
    ]  # fmt: skip
    owners = [c.name for c in cands for _ in seeds]
    say(f"trials: {len(tasks) * reps} ({len(cands)} candidates x {len(seeds)} seeds x {reps})")
    res = backend.map(_trial_task, tasks)
    trials: dict[str, list[TrialMetrics]] = {c.name: [] for c in cands}
    for name, ms in zip(owners, res, strict=True):
        trials[name] += ms
    named = [(c.name, c.pair.m, c.pair.b) for c in cands if c.schedule is None]
    named += [(f"schedule:{md.name}", md.m_kg, md.b_N_s_per_m) for md in sch.modes]
    wcs = [worst_case(engine, m, b, box) for _, m, b in named]
    pairs = [(*n, wc.value, wc.point) for n, wc in zip(named, wcs, strict=True)]
    say(f"measured margins: {len(pairs)} pairs, each at its worst case of the box")
    margins = _measure_margins(pairs, settings, backend, robot=robot_name)
    return DesignCheck(
        tuple(cands),
        {k: tuple(v) for k, v in trials.items()},
        tuple(margins),
        rec,
        placed["II"],
        dmap,
        recommendation,
        tuple(placed.values()),
    )
