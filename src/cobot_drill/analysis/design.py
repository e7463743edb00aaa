"""The design map (beyond the paper): worst-case gain margin against the parasitic cost C over (m,
b), its Pareto front and the recommended pair. docs/analysis.md, "Design"."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np
import scipy.interpolate

from cobot_drill.analysis.box import BOX_GRID, UncertaintyBox
from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.figures import axes_or_new, label_pair_axes
from cobot_drill.analysis.plant import Plant
from cobot_drill.analysis.rays import CAP_DB, Ray, RayEngine, RayGrid, ray
from cobot_drill.analysis.robustness import (
    Metric,
    WorstCase,
    WorstCaseMap,
    worst_case,
    worst_case_map,
)
from cobot_drill.analysis.settings import Bounds, CostSettings, FilterSettings
from cobot_drill.analysis.transparency import parasitic_cost
from cobot_drill.control.parameter_sets import AdmittanceSet
from cobot_drill.errors import RunError
from cobot_drill.run.quantities import REQUIRED_MARGIN

#: The design map labels its cost contours at this fraction of the mass range.
LABEL_AT_M_FRACTION = 0.7
#: Two margins closer than this [dB] count as equal.
MARGIN_TOL_DB = 0.01
#: At most this many heavier tries after the whole-box check of the recommendation.
MAX_CHECKS = 6
#: Narrowings of the scan in β that polishes the best ray (each: 3 new rays, a quarter of the
#: bracket kept around the best).
N_POLISH = 6


class DesignError(RunError):
    """No pair of the (m, b) range meets the required margin (the message gives the best one)."""


@dataclasses.dataclass(frozen=True)
class DesignMap:
    """Worst-case margin [dB] and cost C on a RayGrid, (n_β, n_m) each; ``pareto``: (k, 2) indices
    (i_β, i_m) of the non-dominated pairs by increasing C; ``front_*``: per margin level the lowest
    C over the rays that meets it, and its ray."""

    worst: WorstCaseMap
    cost: np.ndarray
    pareto: np.ndarray
    front_margin_db: np.ndarray
    front_cost: np.ndarray
    front_beta_per_s: np.ndarray
    cost_settings: CostSettings
    filt: FilterSettings

    @property
    def grid(self) -> RayGrid:
        return self.worst.grid

    @property
    def margin_db(self) -> np.ndarray:
        return self.worst.margin_db

    def front_cost_at(self, margin_db: float) -> float:
        """The front's C at ``margin_db`` (linear interpolation; NaN outside its range)."""
        x, y = self.front_margin_db, self.front_cost
        ok = np.isfinite(y)
        if ok.sum() < 2 or not x[ok][0] <= margin_db <= x[ok][-1]:
            return math.nan
        return float(np.interp(margin_db, x[ok], y[ok]))


def pareto_indices(cost: np.ndarray, margin: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(k, 2) indices of mask's points not dominated in (lower cost, higher margin), by cost."""
    idx = np.argwhere(mask)
    if idx.size == 0:
        return idx.reshape(0, 2)
    c = cost[mask]
    g = margin[mask]
    order = np.lexsort((-g, c))  # by cost, ties: highest margin first
    keep, best = [], -np.inf
    for k in order:
        if g[k] > best:
            keep.append(k)
            best = g[k]
    return idx[keep]


def _s_range(grid: RayGrid, beta: float) -> tuple[float, float]:
    """The positions s on ray β whose pair lies within the grid's (m, b) rectangle."""
    (m_lo, m_hi), (b_lo, b_hi) = grid.m_range_kg, grid.b_range_N_s_per_m
    lo_m, hi_m = max(m_lo, b_lo / beta), min(m_hi, b_hi / beta)
    if lo_m > hi_m:
        return math.inf, -math.inf
    return float(grid.s(hi_m)), float(grid.s(lo_m))


def _best_on_rays(
    rays: Sequence[Ray],
    grid: RayGrid,
    margin_db: float,
    plant: Plant,
    cost: CostSettings,
    filt: FilterSettings,
) -> tuple[tuple[float, float, float], Ray] | None:
    """((C, m, b), ray) of the lowest-C pair in the range meeting ``margin_db`` (None: none)."""
    best = None
    for r in rays:
        s = r.highest_s(margin_db, *_s_range(grid, r.beta_per_s))
        if s is None:
            continue
        m = grid.m_ref_kg * 10.0 ** (-s)
        b = r.beta_per_s * m
        c = float(parasitic_cost(plant, m, b, cost, filt))
        if best is None or c < best[0][0]:
            best = ((c, float(m), float(b)), r)
    return best


def design_map(
    model: RayEngine,
    cost_plant: Plant,
    grid: RayGrid,
    box: UncertaintyBox | None = None,
    cost: CostSettings | None = None,
    filt: FilterSettings | None = None,
    box_grid: tuple[int, int, int] = BOX_GRID,
    front_levels_db: Sequence[float] | None = None,
) -> DesignMap:
    """The worst-case margin and C on grid (model a RayEngine), the Pareto set and front;
    defaults: the paper's box (Bounds()), the model's H, front levels 0 to 20 dB by 1."""
    cost = cost or CostSettings()
    filt = filt or model.filt
    wmap = worst_case_map(model, grid, box, box_grid)
    c = parasitic_cost(cost_plant, grid.m, grid.b, cost, filt)
    inside = grid.inside
    pareto = pareto_indices(c, wmap.margin_db, inside & (wmap.margin_db > -CAP_DB))
    levels = np.asarray(front_levels_db if front_levels_db is not None else np.arange(0.0, 20.5),
                        dtype=float)  # fmt: skip
    f_cost = np.full(levels.size, np.nan)
    f_beta = np.full(levels.size, np.nan)
    for k, lvl in enumerate(levels):
        best = _best_on_rays(wmap.rays, grid, float(lvl), cost_plant, cost, filt)
        if best is not None:
            f_cost[k], f_beta[k] = best[0][0], best[1].beta_per_s
    return DesignMap(wmap, c, pareto, levels, f_cost, f_beta, cost, filt)


@dataclasses.dataclass(frozen=True)
class DesignPoint:
    """A pair on the design map: its C, refined worst-case margin [dB] over the box and where;
    ``front_cost``: the front's C at that margin; ``dominated``: by more than 1e-3 in C."""

    name: str
    m_kg: float
    b_N_s_per_m: float
    beta_per_s: float
    cost: float
    margin_db: float
    worst: WorstCase
    front_cost: float
    dominated: bool

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "worst"}
        d["front_cost"] = None if math.isnan(self.front_cost) else self.front_cost
        d["worst"] = self.worst.to_dict()
        return d


def place(
    name: str, m: float, b: float, model: RayEngine, design: DesignMap, cost_plant: Plant,
    box: UncertaintyBox | None = None, refine: bool = True,
) -> DesignPoint:  # fmt: skip
    """A pair on the map: its C, its worst case over the whole box (refined), the front's C."""
    wc = worst_case(model, m, b, box, Metric.GAIN_MARGIN, refine=refine)
    c = float(parasitic_cost(cost_plant, m, b, design.cost_settings, design.filt))
    fc = design.front_cost_at(wc.value)
    return DesignPoint(name, float(m), float(b), float(b / m), c, wc.value, wc, fc,
                       bool(np.isfinite(fc) and c > fc + 1e-3))  # fmt: skip


def place_sets(
    sets: Mapping[str, AdmittanceSet], model: RayEngine, design: DesignMap, cost_plant: Plant,
    box: UncertaintyBox | None = None,
) -> tuple[DesignPoint, ...]:  # fmt: skip
    """The paper's sets I–III (or any) on the map (:func:`place`)."""
    return tuple(place(n, s.m, s.b, model, design, cost_plant, box) for n, s in sets.items())


@dataclasses.dataclass(frozen=True)
class Recommendation:
    """The lowest-C pair meeting ``required_margin_db``; ``grid_beta_per_s`` before the polish in β,
    ``checks`` the whole-box checks made."""

    required_margin_db: float
    point: DesignPoint
    grid_beta_per_s: float
    checks: int

    def to_dict(self) -> dict:
        return {"required_margin_db": self.required_margin_db, "point": self.point.to_dict(),
                "grid_beta_per_s": self.grid_beta_per_s, "checks": self.checks}  # fmt: skip


def recommend(
    bounds: Bounds | UncertaintyBox | None,
    required_margin_db: float,
    model: RayEngine,
    cost_plant: Plant,
    design: DesignMap,
) -> Recommendation:
    """The lowest-C pair of the map's range with worst-case margin >= required_margin_db;
    AnalysisError: a margin outside [0, CAP_DB); DesignError: none meets it (names the most robust
    pair). ``bounds`` None: the paper's (Bounds())."""
    if isinstance(required_margin_db, bool) or not (
        isinstance(required_margin_db, (int, float)) and REQUIRED_MARGIN.within(required_margin_db)
    ):
        raise AnalysisError(
            f"required_margin_db = {required_margin_db!r} must be a number in "
            f"{REQUIRED_MARGIN.bounds}"
        )
    box = bounds if isinstance(bounds, UncertaintyBox) else UncertaintyBox.from_bounds(bounds)
    grid, pts = design.grid, design.worst.points
    cost, filt = design.cost_settings, design.filt
    req = float(required_margin_db)
    best = _best_on_rays(design.worst.rays, grid, req, cost_plant, cost, filt)
    if best is None:
        i = np.unravel_index(np.argmax(np.where(grid.inside, design.margin_db, -np.inf)),
                             design.margin_db.shape)  # fmt: skip
        raise DesignError(
            f"no pair in m {grid.m_range_kg} kg x b {grid.b_range_N_s_per_m} N*s/m meets "
            f"{req:g} dB; the most robust is m = {grid.m[i]:.3g} kg, b = {grid.b[i]:.4g} N*s/m "
            f"with {design.margin_db[i]:.2f} dB (widen the range or lower the margin)"
        )
    beta0 = best[1].beta_per_s
    # Polish in β: a scan of the bracket of the neighbouring rays, narrowed N_POLISH times (C
    # along the best pairs is not smooth where the range's bound starts to bind).
    betas = grid.beta_per_s
    j = int(np.searchsorted(betas, beta0))
    lo, hi = math.log(betas[max(j - 1, 0)]), math.log(betas[min(j + 1, betas.size - 1)])
    for _ in range(N_POLISH if hi > lo else 0):
        xs = np.linspace(lo, hi, 5)[1:-1]
        scan = [ray(model, math.exp(x), pts, grid.m_ref_kg, grid.span) for x in xs]
        got = _best_on_rays(scan, grid, req, cost_plant, cost, filt)
        if got is not None and got[0][0] < best[0][0]:
            best = got
        step = (hi - lo) / 4.0
        lo, hi = math.log(best[1].beta_per_s) - step, math.log(best[1].beta_per_s) + step
    _, m, b = best[0]
    for checks in range(1, MAX_CHECKS + 1):  # noqa: B007 (reported)
        pt = place("recommended", m, b, model, design, cost_plant, box)
        short = req - pt.margin_db
        if short <= MARGIN_TOL_DB:
            break
        # The refined worst case lies below the grid's: move up the ray by the shortfall.
        scale = 10.0 ** ((short + MARGIN_TOL_DB) / 20.0)
        m, b = m * scale, b * scale
        if m > grid.m_range_kg[1] or b > grid.b_range_N_s_per_m[1]:
            raise DesignError(
                f"the whole-box check of m = {m / scale:.3g} kg, b = {b / scale:.4g} N*s/m found "
                f"{pt.margin_db:.2f} dB < {req:g} dB, and the heavier pair leaves the range"
            )
    else:
        raise DesignError(f"no pair met {req:g} dB after {MAX_CHECKS} whole-box checks")
    return Recommendation(req, pt, float(beta0), checks)


# --- figure --------------------------------------------------------------------------------------
def plot_design(
    design: DesignMap,
    recommendation: Recommendation | None = None,
    sets: Sequence[DesignPoint] = (),
    ax=None,
    title: str = "",
):
    """ax (default a new figure's) with the margin [dB] filled, C as contours, the Pareto set,
    the chosen pair and the sets; returns ax."""
    ax = axes_or_new(ax, (7.0, 5.2))
    g = design.grid  # the rays reach beyond the range's rectangle: the axes clip to it
    levels = np.arange(-20.0, 20.1, 2.0)
    cs = ax.contourf(g.m, g.b, design.margin_db, levels=levels, cmap="RdYlGn", extend="both")
    ax.figure.colorbar(cs, ax=ax, label="worst-case gain margin over the box [dB]")
    ax.contour(g.m, g.b, design.margin_db, levels=[0.0], colors="k", linewidths=1.5)
    # cost levels of evenly spaced b at one mass, each labelled there: labels a b-step apart
    # (C grows like log b, so levels evenly spaced in C crowd at low b and their labels overlap)
    m_lab = g.m_range_kg[0] + LABEL_AT_M_FRACTION * (g.m_range_kg[1] - g.m_range_kg[0])
    b_lab = np.linspace(*g.b_range_N_s_per_m, 9)[1:-2]  # the top eighth: the legend's
    pts = (g.m[g.inside], g.b[g.inside])
    c_lab = scipy.interpolate.griddata(
        pts, design.cost[g.inside], (np.full_like(b_lab, m_lab), b_lab)
    )
    ok = np.isfinite(c_lab)
    if np.count_nonzero(ok) >= 2 and np.all(np.diff(c_lab[ok]) > 0):
        cc = ax.contour(
            g.m, g.b, design.cost, levels=c_lab[ok], colors="0.3", linewidths=0.7, linestyles="--"
        )
        at = [(m_lab, float(b)) for b in b_lab[ok]]
        ax.clabel(cc, fontsize=6, fmt="C=%.2f", manual=at)
    if design.pareto.size:
        i, j = design.pareto.T
        ax.plot(g.m[i, j], g.b[i, j], ".", color="navy", ms=3, label="Pareto set (grid)")
    for p in sets:
        ax.plot(p.m_kg, p.b_N_s_per_m, "k*", ms=11)
        ax.annotate(f"{p.name} ({p.margin_db:.1f} dB, C={p.cost:.2f})", (p.m_kg, p.b_N_s_per_m),
                    textcoords="offset points", xytext=(5, 5), fontsize=7)  # fmt: skip
    if recommendation is not None:
        p = recommendation.point
        ax.plot(p.m_kg, p.b_N_s_per_m, "o", mfc="none", mec="blue", mew=2, ms=11,
                label=f"recommended ({p.margin_db:.1f} dB, C={p.cost:.2f})")  # fmt: skip
        xs = np.array(g.m_range_kg)
        ax.plot(
            xs, p.beta_per_s * xs, ":", color="blue", lw=1, label=f"b/m = {p.beta_per_s:.3g} /s"
        )
    ax.set_xlim(*g.m_range_kg)
    ax.set_ylim(*g.b_range_N_s_per_m)
    label_pair_axes(ax)
    ax.set_title(title or "Design map: robustness vs parasitic cost C", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    return ax


def plot_tradeoff(
    design: DesignMap,
    recommendation: Recommendation | None = None,
    sets: Sequence[DesignPoint] = (),
    ax=None,
):
    """C against the worst-case margin: the pairs, Pareto set, front, chosen pair and sets."""
    ax = axes_or_new(ax, (5.5, 4.5))
    inside = design.grid.inside & (design.margin_db > -CAP_DB)
    ax.plot(design.margin_db[inside], design.cost[inside], ".", color="0.8", ms=2, label="pairs")
    if design.pareto.size:
        i, j = design.pareto[:, 0], design.pareto[:, 1]
        ax.plot(design.margin_db[i, j], design.cost[i, j], ".", color="navy", ms=4,
                label="Pareto set (grid)")  # fmt: skip
    ax.plot(design.front_margin_db, design.front_cost, "-", color="navy", lw=1,
            label="front along the rays")  # fmt: skip
    for p in sets:  # the name centred above its star: the sets lie above the front, close
        ax.plot(p.margin_db, p.cost, "k*", ms=10)
        ax.annotate(
            p.name, (p.margin_db, p.cost), textcoords="offset points", xytext=(0, 7), ha="center"
        )
    if recommendation is not None:
        p = recommendation.point
        ax.plot(p.margin_db, p.cost, "o", mfc="none", mec="blue", mew=2, ms=10, label="recommended")
    ax.set_xlabel("worst-case gain margin [dB]")
    ax.set_ylabel("parasitic cost C [log10(N·s/m)]")
    fin = np.isfinite(design.front_cost)
    top = float(design.front_margin_db[fin].max()) if fin.any() else 20.0
    ax.set_xlim(-10.0, top + 2.0)
    ax.legend(fontsize=7)
    return ax
