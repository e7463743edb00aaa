"""Stage 2: the paper's analytic results from its G: phase margin, the worked stability cases, the
sets' robust stability, and the stability, parasitic-cost and allowable maps."""

from __future__ import annotations

import dataclasses

from cobot_drill.analysis import Corner, MapGrid, load_analysis_config, paper_plant
from cobot_drill.analysis.loop import ScalarLoop
from cobot_drill.analysis.plant import paper_phase_margin_deg
from cobot_drill.analysis.stability import corners_from_bounds
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.report.maps import run_stability_map, run_transparency_map
from cobot_drill.report.stages.common import Context, Figures, Row, Section

TITLE = "stability, transparency and allowable maps"
MAPS = (  # k_eq [N/m], folder, what
    (17000.0, "stability_17000", "k_eq = 17000 N/m"),
    (401.0, "stability_401", "k_e = 0 (k_eq = 401 N/m)"),
)


@dataclasses.dataclass(frozen=True)
class Result:
    phase_margin_deg: float  # of the paper's G
    m50_b780: tuple[bool, bool]  # stable at k_eq = 17000 with m_eq = 5, with m_eq = 0
    b_min_401: float | None  # lowest stable b [N·s/m], m = 0.5, k_eq = 401, b_eq = 41
    m05_b17: tuple[bool, bool]  # stable at k_eq = 401 with b_eq = 0, with b_eq = 41
    sets: dict[str, tuple[float, float, bool]]  # name → (m, b, robustly stable at 17000)


def compute(ctx: Context) -> Result:
    G = paper_plant()
    loop = ScalarLoop(G)
    s5 = loop.stable(50.0, 780.0, Corner(5.0, 0.0), 17000.0)
    s0 = loop.stable(50.0, 780.0, Corner(0.0, 0.0), 17000.0)
    bmin = loop.lowest_stable_b(0.5, (Corner(0.0, 41.0), Corner(5.0, 41.0)), 401.0)
    a = loop.stable(0.5, 17.0, Corner(5.0, 0.0), 401.0)
    b = loop.stable(0.5, 17.0, Corner(5.0, 41.0), 401.0)
    corners = corners_from_bounds()
    sets = {
        n: (s.m, s.b, all(loop.stable(s.m, s.b, c, 17000.0) for c in corners))
        for n, s in load_sets().items()
    }
    return Result(G.phase_margin_deg(), (s5, s0), bmin, (a, b), sets)


def plot(res: Result, ctx: Context) -> Figures:
    G, cfg = paper_plant(), load_analysis_config()
    grid = MapGrid(n_m=ctx.cfg.grid_n, n_b=ctx.cfg.grid_n)
    figs = {}
    for k_eq, name, what in MAPS:
        d = run_stability_map(G, k_eq, grid, cfg, ctx.out / name, sampling=cfg.discrete)
        figs[name] = ctx.figure(
            d / "stability_map.png",
            f"{name}.png",
            f"Stability map, {what}: the paper's Figure (boundary per corner, robust region "
            "shaded, sets marked), from the paper's G.",
        )
        figs[f"{name}_sampled"] = ctx.figure(
            d / "stability_continuous_vs_sampled.png",
            f"{name}_sampled.png",
            f"Beyond the paper, {what}: continuous-time boundaries with the 500 Hz sampled "
            "loop's (H, Y discretised as the controller runs them, ZOH).",
        )
    d = run_transparency_map(G, 17000.0, grid, cfg, ctx.out / "transparency")
    for png in sorted(d.glob("*.png")):
        figs[f"transparency_{png.stem}"] = ctx.figure(
            png,
            f"transparency_{png.name}",
            f"{png.stem}: the paper's parasitic-impedance cost map / allowable-parameter map "
            "(cost where robustly stable). C is the W-weighted mean of log10|ΔZ| (the paper's sum "
            "over Σ W); the paper gives neither the log base nor the number of frequencies, so "
            "its absolute values cannot be compared with the paper's figure.",
        )
    return figs


def _word(stable: bool) -> str:
    return "stable" if stable else "unstable"


def section(res: Result, ctx: Context, figs: Figures) -> Section:
    pm, pm_paper = res.phase_margin_deg, paper_phase_margin_deg()
    (s5, s0), (a, b), bmin = res.m50_b780, res.m05_b17, res.b_min_401
    ok = abs(pm - pm_paper) <= 1.0
    rows = [
        Row("phase margin of the paper's G", f"{pm_paper:g}°", f"{pm:.2f}°", "±1°", ok),
        Row(
            "m=50, b=780, k_eq=17000: stable with m_eq=5, unstable with m_eq=0",
            "stable / unstable",
            f"{_word(s5)} / {_word(s0)}",
            "exact",
            s5 and not s0,
        ),
        Row(
            "k_eq=401, m=0.5: lowest allowable b with b_eq=41",
            "23 N·s/m",
            f"{bmin:.2f} N·s/m",
            "±1",
            bmin is not None and abs(bmin - 23.0) <= 1.0,
        ),
        Row(
            "k_eq=401, m=0.5, b=17: stable with b_eq=0, unstable with b_eq=41",
            "stable / unstable",
            f"{_word(a)} / {_word(b)}",
            "exact",
            a and not b,
        ),
    ]
    for name, (m, b_, ok) in res.sets.items():
        q = f"set {name} (m={m:g}, b={b_:g}) robustly stable at k_eq=17000"
        rows.append(Row(q, "yes", "yes" if ok else "no", "exact", ok))
    sampled = tuple(figs[f"{name}_sampled"] for _, name, _ in MAPS)
    main = tuple(f for key, f in figs.items() if not key.endswith("_sampled"))
    return Section(rows=tuple(rows), figures=main, beyond=sampled)
