"""The worst-case gain margin [dB] over the uncertainty box (m_eq, b_eq, k_eq) (beyond the paper):
signed, capped at ±CAP_DB, by a coarse grid and a bounded Nelder-Mead search; the candidates
compared and why the gain margin: docs/analysis.md, "Robustness"."""

from __future__ import annotations

import collections
import dataclasses
import enum
import math
import time
from collections.abc import Callable, Sequence

import numpy as np
import scipy.optimize

from cobot_drill.analysis.box import BOX_GRID, BoxPoint, UncertaintyBox
from cobot_drill.analysis.loop import check_pair
from cobot_drill.analysis.models import LoopModel
from cobot_drill.analysis.rays import (
    CAP_DB,
    Ray,
    RayEngine,
    RayGrid,
    rays,
    set_margin_db,
    stable_sets,
)

#: Two worst-case values closer than this [dB] count as equal (corners "are the worst").
TIE_DB = 0.01


class Metric(enum.Enum):
    """The robustness candidates (docs/analysis.md); values name the unit."""

    GAIN_MARGIN = "gain_margin_db"
    DECAY_RATE = "decay_rate_per_s"
    DELAY_MARGIN = "delay_margin_ms"
    DAMPING_MARGIN = "damping_margin"

    @property
    def unit(self) -> str:
        return {"gain_margin_db": "dB", "decay_rate_per_s": "1/s", "delay_margin_ms": "ms",
                "damping_margin": "-"}[self.value]  # fmt: skip


# --- the candidates at one pair and box point ----------------------------------------------------
def _gain_margin(engine: RayEngine, m: float, b: float, p: BoxPoint) -> float:
    return float(set_margin_db(stable_sets(engine, p, m, np.array([b / m]))[0]))


def _decay_rate(engine: RayEngine, m: float, b: float, p: BoxPoint) -> float:
    return float(-np.max(engine.poles(p, m, b).real))


def _delay_margin(engine: RayEngine, m: float, b: float, p: BoxPoint, n_w: int = 1500) -> float:
    """Smallest destabilising extra delay [ms]: min over crossovers ω_c of (∠L(jω_c) + π mod
    2π)/ω_c; 0: unstable; 1000·CAP_DB where |L| never crosses 1."""
    if np.max(engine.poles(p, m, b).real) >= 0.0:
        return 0.0
    w_hi = 0.999 * math.pi / engine.sampling.dt_s if engine.sampling is not None else 2e4
    w = np.geomspace(1e-2, w_hi, n_w)

    def logmag(x):
        return np.log(np.abs(engine.loop_response(p, m, b, np.atleast_1d(x))))

    lm = logmag(w)
    cross = np.flatnonzero(np.sign(lm[:-1]) != np.sign(lm[1:]))
    if cross.size == 0:
        return 1e3 * CAP_DB  # no crossover in range: capped at CAP_DB s
    taus = []
    for i in cross:
        wc = scipy.optimize.brentq(lambda x: float(logmag(x)[0]), w[i], w[i + 1], xtol=1e-10)
        phase = float(np.angle(engine.loop_response(p, m, b, np.array([wc]))[0]))
        taus.append(((phase + math.pi) % (2 * math.pi)) / wc)
    return 1e3 * min(taus)


def _damping_margin(engine: RayEngine, m: float, b: float, p: BoxPoint) -> float:
    """b/b_min − 1 with b_min the lowest stable damping at this mass and box point."""
    bmin = engine.model.lowest_stable_b(m, (p.corner,), p.k_eq)
    if bmin is None:
        return -1.0
    return b / bmin - 1.0


def margin_at(engine: RayEngine, metric: Metric, m: float, b: float, p: BoxPoint) -> float:
    """The value of ``metric`` at pair (m [kg], b [N·s/m]) and box point ``p`` (lower: worse)."""
    fn: dict[Metric, Callable[..., float]] = {
        Metric.GAIN_MARGIN: _gain_margin, Metric.DECAY_RATE: _decay_rate,
        Metric.DELAY_MARGIN: _delay_margin, Metric.DAMPING_MARGIN: _damping_margin,
    }  # fmt: skip
    return float(fn[metric](engine, m, b, p))


# --- the worst case over the box -----------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class WorstCase:
    """The lowest ``metric`` (unit metric.unit) over the box for one pair; ``location``: vertex,
    edge, face or interior; ``grid_value`` before the local search; ``corners_*``: over the 8
    corners, ``corners_are_worst`` within TIE_DB."""

    metric: Metric
    m_kg: float
    b_N_s_per_m: float
    value: float
    point: BoxPoint
    location: str
    grid_value: float
    corners_value: float
    corners_point: BoxPoint
    corners_are_worst: bool
    n_evaluations: int

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["metric"] = self.metric.value
        d["unit"] = self.metric.unit
        d["point"] = self.point.to_dict()
        d["corners_point"] = self.corners_point.to_dict()
        return d


@dataclasses.dataclass(frozen=True)
class BoxSearch:
    """The lowest value of a function over the box and where; ``grid_*`` on the coarse grid."""

    value: float
    point: BoxPoint
    grid_value: float
    grid_point: BoxPoint
    n_evaluations: int


def search_box(
    fun: Callable[[BoxPoint], float],
    box: UncertaintyBox,
    grid: tuple[int, int, int] = BOX_GRID,
    refine: bool = True,
    n_starts: int = 2,
) -> BoxSearch:
    """Minimise fun over the box: the coarse grid, then a bounded Nelder-Mead over the free axes
    (normalised, k_eq log) from the n_starts lowest grid points, one cell wide."""
    pts = box.grid(grid)
    vals = np.array([fun(p) for p in pts])
    order = np.argsort(vals, kind="stable")
    g_val, g_pt = float(vals[order[0]]), pts[order[0]]
    best_val, best_pt = g_val, g_pt
    n_eval = len(pts)
    free = list(box.free_axes)
    if refine and free:
        step = 0.5 / max(1, max(grid) - 1)
        for i in order[:n_starts]:
            u0 = box.coords(pts[i])

            def f(x: np.ndarray, u0: np.ndarray = u0) -> float:
                u = u0.copy()
                u[free] = x
                return fun(box.point(u))

            x0 = u0[free]
            eye = np.eye(len(free))
            simplex = [x0] + [np.clip(x0 + step * eye[k] * (1.0 if x0[k] < 0.5 else -1.0), 0, 1)
                              for k in range(len(free))]  # fmt: skip
            res = scipy.optimize.minimize(
                f, x0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * len(free),
                options={"initial_simplex": np.array(simplex), "xatol": 1e-3, "fatol": 1e-3,
                         "maxfev": 120},
            )  # fmt: skip
            n_eval += int(res.nfev)
            if res.fun < best_val:
                u = u0.copy()
                u[free] = res.x
                best_val, best_pt = float(res.fun), box.point(u)
    return BoxSearch(best_val, best_pt, g_val, g_pt, n_eval)


def worst_case(
    model: LoopModel | RayEngine,
    m: float,
    b: float,
    box: UncertaintyBox | None = None,
    metric: Metric = Metric.GAIN_MARGIN,
    grid: tuple[int, int, int] = BOX_GRID,
    refine: bool = True,
    n_starts: int = 2,
) -> WorstCase:
    """The worst point of the box for (m [kg], b [N·s/m]) and ``metric``, and the worst corner."""
    m, b = (float(x) for x in check_pair(m, b))
    box = box or UncertaintyBox.from_bounds()
    engine = model if isinstance(model, RayEngine) else RayEngine(model)
    seen: dict[BoxPoint, float] = {}

    def fun(p: BoxPoint) -> float:
        if p not in seen:
            seen[p] = margin_at(engine, metric, m, b, p)
        return seen[p]

    res = search_box(fun, box, grid, refine, n_starts)
    verts = box.vertices()
    cvals = [fun(p) for p in verts]
    ci = int(np.argmin(cvals))
    return WorstCase(
        metric=metric, m_kg=m, b_N_s_per_m=b, value=res.value, point=res.point,
        location=box.where(res.point), grid_value=res.grid_value,
        corners_value=float(cvals[ci]), corners_point=verts[ci],
        corners_are_worst=bool(cvals[ci] - res.value <= TIE_DB), n_evaluations=len(seen),
    )  # fmt: skip


@dataclasses.dataclass(frozen=True)
class WorstCaseMap:
    """The worst-case margin [dB] (n_β, n_m) over the box's grid ``points`` on a RayGrid (< 0:
    unstable somewhere, capped ±CAP_DB); ``worst`` indexes the worst point, ``rays`` per β."""

    grid: RayGrid
    margin_db: np.ndarray
    worst: np.ndarray
    points: tuple[BoxPoint, ...]
    rays: tuple[Ray, ...]
    seconds: float

    def worst_locations(self, box: UncertaintyBox) -> dict[str, int]:
        """How many pairs inside the rectangle have their worst case at a vertex, edge, ..."""
        where = [box.where(p) for p in self.points]
        return dict(collections.Counter(where[i] for i in self.worst[self.grid.inside]))


def worst_case_map(
    model: LoopModel | RayEngine,
    grid: RayGrid,
    box: UncertaintyBox | None = None,
    box_grid: tuple[int, int, int] = BOX_GRID,
) -> WorstCaseMap:
    """The worst-case margin at every pair of grid over the box_grid points, exact per ray."""
    t0 = time.perf_counter()
    engine = model if isinstance(model, RayEngine) else RayEngine(model)
    box = box or UncertaintyBox.from_bounds()
    pts = box.grid(box_grid)
    rs = rays(engine, grid.beta_per_s, pts, grid.m_ref_kg, grid.span)
    s = grid.s(grid.m_kg)
    margin = np.empty((grid.beta_per_s.size, grid.m_kg.size))
    worst = np.empty(margin.shape, dtype=int)
    for i, r in enumerate(rs):
        margin[i], worst[i] = r.worst_db(s)
    return WorstCaseMap(grid, margin, worst, pts, tuple(rs), time.perf_counter() - t0)


# --- the comparison of the candidates ------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class CandidateScore:
    """A candidate metric over a grid of pairs (worst case on the coarse box grid):
    ``monotone_in_b``, the fraction of masses where it does not fall with b; ``sign_agreement``,
    of pairs where "above its threshold" agrees with "stable at every box grid point"."""

    metric: Metric
    values: np.ndarray
    monotone_in_b: float
    sign_agreement: float
    seconds_per_pair: float

    def to_dict(self) -> dict:
        return {"metric": self.metric.value, "unit": self.metric.unit,
                "monotone_in_b": self.monotone_in_b, "sign_agreement": self.sign_agreement,
                "seconds_per_pair": self.seconds_per_pair}  # fmt: skip


def compare_candidates(
    model: LoopModel,
    m_kg: Sequence[float],
    b_N_s_per_m: Sequence[float],
    box: UncertaintyBox | None = None,
    metrics: Sequence[Metric] = tuple(Metric),
    box_grid: tuple[int, int, int] = BOX_GRID,
) -> tuple[CandidateScore, ...]:
    """Score the candidates on m × b: monotone in b, agreement with stability, cost per pair."""
    box = box or UncertaintyBox.from_bounds()
    engine = RayEngine(model)
    pts = box.grid(box_grid)
    m_arr, b_arr = (np.asarray(x, dtype=float) for x in (m_kg, b_N_s_per_m))
    check_pair(m_arr[:, None], b_arr[None, :])
    stable = np.ones((m_arr.size, b_arr.size), dtype=bool)
    for p in pts:
        for i, m in enumerate(m_arr):
            stable[i] &= engine.stable(p, m, b_arr / m, np.zeros((b_arr.size, 1)))[:, 0]
    out = []
    for metric in metrics:
        t0 = time.perf_counter()
        vals = np.array([[min(margin_at(engine, metric, m, b, p) for p in pts) for b in b_arr]
                         for m in m_arr])  # fmt: skip
        dt = (time.perf_counter() - t0) / vals.size
        agree = float(np.mean((vals > 0.0) == stable))  # every candidate's threshold is 0
        mono = []
        for i in range(m_arr.size):
            v = vals[i, stable[i]]
            if v.size >= 2:
                tol = 1e-6 * max(1.0, float(np.max(np.abs(v))))
                mono.append(bool(np.all(np.diff(v) >= -tol)))
        out.append(CandidateScore(metric, vals, float(np.mean(mono)) if mono else math.nan,
                                  agree, dt))  # fmt: skip
    return tuple(out)
