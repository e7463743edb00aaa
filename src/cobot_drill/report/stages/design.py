"""Stage 5, beyond the paper (its future work): the robustness metric, the design map, the
recommended pair and a variable schedule, checked in simulation."""

from __future__ import annotations

from matplotlib.figure import Figure as MplFigure

from cobot_drill.analysis.design import plot_design
from cobot_drill.report.document import Heading, Paragraph, Table
from cobot_drill.report.stages.common import Context, Figures, Row, Section
from cobot_drill.run.backends import make_backend
from cobot_drill.run.outputs import write_json
from cobot_drill.validation.design_check import METRICS, DesignCheck, check_design

TITLE = "beyond the paper: design of the admittance"
ABOUT = (
    "The paper's future work. The robustness metric is the worst-case gain margin over the whole "
    "uncertainty box (m_eq ∈ [0, 5] kg, b_eq ∈ [0, 41] N·s/m, k_eq ∈ [401, 17000] N/m), searched "
    "beyond the corners; {worst}. The recommendation is the pair with the lowest parasitic cost C "
    "that keeps set II's margin, on the robot as simulated; the schedule is light while driving "
    "and robust from "
    "contact on (its switching checked stable by a common quadratic Lyapunov function). The "
    "measured margin is the scale of (m, b) at which contact episodes at the worst case lose "
    "stability."
)


Result = DesignCheck


def compute(ctx: Context) -> Result:
    backend, cfg = make_backend("process", 0), ctx.cfg
    return check_design(cfg.design_seeds, cfg.design_reps, backend, progress=ctx.progress)


def plot(dc: Result, ctx: Context) -> Figures:
    folder = ctx.folder("design")
    write_json(folder / "design_check.json", dc.to_dict())
    fig = MplFigure(figsize=(8.0, 5.6))
    title = f"Design map, {ctx.robot.name} as simulated: worst-case gain margin over the box"
    plot_design(dc.design, dc.recommendation, dc.placed, ax=fig.subplots(), title=title)
    fig.tight_layout()
    fig.savefig(folder / "design_map.png", dpi=110)
    caption = (
        "The design map: worst-case gain margin over the box (filled), the parasitic cost C "
        "(lines), the Pareto set, the recommended pair and sets I–III."
    )
    return {"design_map": ctx.figure(folder / "design_map.png", "design_map.png", caption)}


def _worst_points(dc: DesignCheck) -> str:
    """Where each pair's worst case lies (the point its margin is predicted and measured at)."""

    def point(m) -> str:
        a = m.at
        return (f"m_eq = {a.m_eq_kg:.3g} kg, b_eq = {a.b_eq_N_s_per_m:.3g} N·s/m, "
                f"k_eq = {a.k_eq_N_per_m:.5g} N/m")  # fmt: skip

    placed = [m for m in dc.margins if m.at is not None]
    if not placed:
        return "the measured margins name no point"
    if len({point(m) for m in placed}) == 1:
        return f"for every pair here the worst case is {point(placed[0])}"
    return "the worst case of each pair: " + "; ".join(f"{m.name} at {point(m)}" for m in placed)


def _candidates(dc: DesignCheck) -> Table:
    rows = []
    for c in dc.candidates:
        cells = [c.name, f"{c.pair.m:.3g}", f"{c.pair.b:.4g}", f"{c.margin_db:.2f}"]
        meas = [m for m in dc.margins if m.name == c.name or m.name.startswith(c.name + ":")]
        cells.append(" / ".join(f"{m.measured_db:.2f}" for m in meas) or "-")
        for f, _, _, scale, _ in METRICS:
            mean, sd, n = dc.stats(c.name, f)
            cells.append(f"{mean * scale:.3g}" + (f" ± {sd * scale:.2g}" if n > 1 else ""))
        rows.append(tuple(cells))
    head = (
        "pair",
        "m [kg]",
        "b [N·s/m]",
        "predicted margin [dB]",
        "measured margin [dB]",
        *[f"{label} [{unit}]" for _, label, unit, _, _ in METRICS],
    )
    return Table(head, tuple(rows))


def section(dc: Result, ctx: Context, figs: Figures) -> Section:
    n = len(ctx.cfg.design_seeds) * ctx.cfg.design_reps
    ok, why = dc.beats_set_ii()
    rec = dc.recommended
    rows = [
        Row(
            "design: the recommended pair beats set II on driving at no loss of robustness",
            "(future work)",
            f"m = {rec.m_kg:.2f} kg, b = {rec.b_N_s_per_m:.1f} N·s/m: "
            + ("yes" if ok else "no: " + "; ".join(why)),
            "F_h, E_h lower, v higher; margin ≥ set II's",
            ok if n > 1 else None,
        ),
    ]
    for m in dc.margins:
        q = f"design: measured vs predicted worst-case gain margin, {m.name}"
        ok = abs(m.measured_db - m.predicted_db) <= 0.2
        rows.append(Row(q, f"{m.predicted_db:.2f} dB", f"{m.measured_db:.2f} dB", "±0.2 dB", ok))
    spread = ")." if n > 1 else "; one trial: no spread)."
    beyond = (
        Heading("Design: a robustness metric and an optimal admittance", 3),
        Paragraph(ABOUT.format(worst=_worst_points(dc))),
        _candidates(dc),
        Paragraph(f"Trials per pair: {n} (mean ± standard deviation" + spread),
        figs["design_map"],
    )
    return Section(rows=tuple(rows), beyond=beyond)
