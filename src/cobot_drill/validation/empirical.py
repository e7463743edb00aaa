"""The empirical stability boundary b_min(m) per corner from MuJoCo contact episodes (m_h = m_eq,
b_h = b_eq, k_h = min(k_h_max, k_eq), k_e = k_eq − k_h), beside the analyses (docs/report.md)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cobot_drill.analysis import Corner, FilterSettings, Sampling, corners_from_bounds
from cobot_drill.analysis.models import ScalarLoop
from cobot_drill.analysis.plant import paper_plant
from cobot_drill.config import DEFAULT_ROBOT
from cobot_drill.control.spec import load_controller_spec
from cobot_drill.experiments.episodes import EpisodeSettings
from cobot_drill.model.robots import load_named_robot
from cobot_drill.run.backends import Backend
from cobot_drill.run.outputs import to_jsonable, write_json
from cobot_drill.validation.boundary import (
    ABS_TOL_N_S_PER_M,
    REL_TOL,
    BoundaryPoint,
    episode_loop_model,
    latency_samples,
    lowest_b,
    simulated_boundary,
    verdict_counts,
)

#: The issue's masses: 20 values over 1..60 kg.
DEFAULT_MASSES = tuple(float(m) for m in np.linspace(1.0, 60.0, 20))

_STYLES = ("-", "--", "-.", ":")


@dataclasses.dataclass(frozen=True, eq=False)
class BoundaryMap:
    """The simulated boundary per corner and mass (``points[i * n_m + j]``: corner i, mass j) and
    the analytic ``curves`` (label -> (n_corner, n_fine) b_min [N·s/m]) at ``curve_m``."""

    robot: str
    k_eq: float
    k_h_max: float
    masses: np.ndarray
    corners: tuple[Corner, ...]
    points: tuple[BoundaryPoint, ...]
    curve_m: np.ndarray
    curves: dict[str, np.ndarray]
    reference: str
    settings: EpisodeSettings
    delay_samples: int

    def _grid(self, attr: str) -> np.ndarray:
        vals = np.array([getattr(p, attr) for p in self.points], dtype=float)
        return vals.reshape(len(self.corners), len(self.masses))

    @property
    def b_sim(self) -> np.ndarray:
        """(n_corner, n_m) simulated b_min [N·s/m] (NaN where no bracket was found)."""
        return self._grid("b_sim")

    @property
    def b_sim_halfwidth(self) -> np.ndarray:
        return self._grid("b_sim_halfwidth")

    @property
    def b_analytic(self) -> np.ndarray:
        """(n_corner, n_m) the reference analysis' b_min at the same masses [N·s/m]."""
        return self._grid("b_analytic")

    @property
    def episodes(self) -> int:
        return sum(len(p.episodes) for p in self.points)

    def summary(self) -> dict[str, Any]:
        """How many points meet the goal; the largest and the median offset."""
        off = np.array([p.offset for p in self.points])
        fin = off[np.isfinite(off)]
        worst = max(self.points, key=lambda p: abs(p.offset) if np.isfinite(p.offset) else np.inf)
        return {
            "points": len(self.points),
            "within_goal": sum(p.within_goal for p in self.points),
            "without_a_bracket": int(np.sum(~np.isfinite(off))),
            "goal": {
                "rel": REL_TOL,
                "abs_N_s_per_m": ABS_TOL_N_S_PER_M,
                "reference": self.reference,
            },
            "offset_median_N_s_per_m": float(np.median(fin)) if fin.size else None,
            "offset_max_abs_N_s_per_m": float(np.max(np.abs(fin))) if fin.size else None,
            "worst": {
                "m_kg": worst.m,
                "m_eq_kg": worst.corner.m_eq,
                "b_eq_N_s_per_m": worst.corner.b_eq,
                "offset_N_s_per_m": worst.offset,
            },
            "episodes": self.episodes,
            "episode_verdicts": verdict_counts(e[2] for p in self.points for e in p.episodes),
        }


def boundary_map(
    masses: Sequence[float] = DEFAULT_MASSES,
    corners: Sequence[Corner] | None = None,
    k_eq: float = 17000.0,
    settings: EpisodeSettings | None = None,
    backend: Backend | None = None,
    robot: str = DEFAULT_ROBOT,
    k_h_max: float = 401.0,
    n_curve: int = 60,
    progress: Callable[[str], None] | None = None,
) -> BoundaryMap:
    """Search the simulated boundary at every mass and corner (default the paper's four); the
    hand's share of k_eq is min(k_h_max, k_eq); ``progress`` gets one line per search round."""
    settings = settings or EpisodeSettings()
    corners = tuple(corners) if corners is not None else corners_from_bounds()
    delay = latency_samples(settings)
    model = episode_loop_model(
        load_named_robot(robot), settings, k_eq, k_h_max, label=f"{robot} as simulated"
    )
    points = simulated_boundary(
        model, masses, corners, k_eq, settings, backend, k_h_max, progress=progress, robot=robot
    )
    spec = settings.controller or load_controller_spec()
    filt, sampling = FilterSettings.of(spec), Sampling.of(spec, delay)
    rate = f"{spec.admittance_rate_hz:g} Hz" + (f" +{delay} samples" if delay else "")
    references = {  # the robot as simulated (the reference), the paper's G continuous and sampled
        model.label: model,
        "paper's G, continuous": ScalarLoop(paper_plant(), filt=filt, label="paper continuous"),
        f"paper's G, sampled {rate}": ScalarLoop(paper_plant(), filt=filt, sampling=sampling),
    }
    curve_m = np.linspace(min(masses), max(masses), n_curve)
    curves = {
        label: np.array([[lowest_b(lm, float(m), c, k_eq) for m in curve_m] for c in corners])
        for label, lm in references.items()
    }
    m_kg = np.asarray(masses, dtype=float)
    return BoundaryMap(robot, float(k_eq), float(k_h_max), m_kg, corners, tuple(points), curve_m,
                       curves, model.label, settings, delay)  # fmt: skip


def boundary_report(bmap: BoundaryMap) -> dict[str, Any]:
    """The ``empirical_map.json`` content."""
    st = bmap.settings
    skip = ("faults", "safety", "controller")
    episode = {k: v for k, v in dataclasses.asdict(st).items() if k not in skip}
    episode["faults"] = dataclasses.asdict(st.faults)
    episode["controller"] = None if st.controller is None else dataclasses.asdict(st.controller)
    return to_jsonable(
        {
            "robot": bmap.robot,
            "k_eq_N_per_m": bmap.k_eq,
            "k_h_max_N_per_m": bmap.k_h_max,
            "method": "secant search on the zero crossing of the episodes' fitted sigma(b)",
            "episode": episode,
            "delay_samples": bmap.delay_samples,
            "summary": bmap.summary(),
            "masses_kg": bmap.masses,
            "corners": [{"m_eq_kg": c.m_eq, "b_eq_N_s_per_m": c.b_eq} for c in bmap.corners],
            "points": [p.as_dict() for p in bmap.points],
            "curves": {
                "m_kg": bmap.curve_m,
                "index_order": ["corner", "m"],
                "b_min_N_s_per_m": bmap.curves,
            },
        }
    )


def plot_boundary_map(
    bmap: BoundaryMap, path: str | Path | None = None, mark: Callable[[Axes], None] | None = None
) -> tuple[Axes, Axes]:
    """The two Axes: simulated b_min(m) with brackets over the analytic curves, below the offset
    from the reference with the goal band; ``mark(ax)`` adds marks before the legend."""
    fig = Figure(figsize=(8.5, 7.5))
    ax, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    b_sim, hw, b_ref, m = bmap.b_sim, bmap.b_sim_halfwidth, bmap.b_analytic, bmap.masses
    for i, c in enumerate(bmap.corners):
        col, lab = f"C{i}", f"simulated, {c.label}"
        for k, curve in enumerate(bmap.curves.values()):
            w = {"lw": 1.8, "alpha": 1.0} if k == 0 else {"lw": 1.2, "alpha": 0.6}
            ax.plot(bmap.curve_m, curve[i], _STYLES[k % 4], color=col, **w)
        ax.errorbar(m, b_sim[i], yerr=hw[i], fmt="o", ms=4, color=col, capsize=2, label=lab)
        ax2.plot(m, b_sim[i] - b_ref[i], "o-", ms=3, color=col, lw=0.8)
    for k, label in enumerate(bmap.curves):  # the curves' styles, in grey
        ax.plot([], [], _STYLES[k % 4], color="0.3", lw=1.8 if k == 0 else 1.2, label=label)
    if mark is not None:
        mark(ax)
    tol = np.maximum(REL_TOL * np.nanmax(b_ref, axis=0), ABS_TOL_N_S_PER_M)
    ax2.fill_between(bmap.masses, -tol, tol, color="0.85", label="goal: 2 % or 10 N·s/m")
    ax2.axhline(0.0, color="0.4", lw=0.6)
    s = bmap.summary()
    ax.set_title(
        f"{bmap.robot}, k_eq = {bmap.k_eq:g} N/m: simulated boundary (secant on σ(b), "
        f"{s['episodes']} episodes); {s['within_goal']}/{s['points']} within the goal",
        fontsize=9,
    )
    ax.set_ylabel("lowest stable b [N·s/m]")
    y0, y1 = ax.get_ylim()
    ax.set_ylim(y0, y1 + 0.3 * (y1 - y0))  # room for the legend above the curves and marks
    ax.legend(fontsize=7, loc="upper left", ncol=2)
    ax2.set_xlabel("admittance mass m [kg]")
    ax2.set_ylabel(f"simulated − {bmap.reference}\n[N·s/m]", fontsize=8)
    ax2.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return ax, ax2


def write_boundary_map(bmap: BoundaryMap, folder: Path) -> dict[str, Any]:
    """Write ``empirical_map.json`` and ``empirical_map.png`` into ``folder`` (which exists)."""
    rep = boundary_report(bmap)
    write_json(folder / "empirical_map.json", rep)
    plot_boundary_map(bmap, folder / "empirical_map.png")
    return rep
