"""The report's "Theory against simulation" tables: the worked examples and the step-by-step
boundary, formatted from :mod:`cobot_drill.validation`'s results (docs/report.md)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from cobot_drill.analysis.loop import Corner
from cobot_drill.analysis.models import LoopModel, dominant
from cobot_drill.experiments.episodes import EpisodeResult
from cobot_drill.report.document import Block, Paragraph, Table
from cobot_drill.validation.boundary import BoundaryPoint
from cobot_drill.validation.paper_ideal import PaperIdealReport, WorkedExample


def _f(x: float, fmt: str = "+.2f") -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, fmt)


def _verdict(r: EpisodeResult) -> str:
    return f"{r.verdict.value} (σ {_f(r.sigma_per_s)} /s)"


def worked_examples_table(
    examples: Sequence[WorkedExample],
    paper: LoopModel,
    sim_plant: LoopModel,
    default_results: Sequence[EpisodeResult],
    ideal: PaperIdealReport,
) -> tuple[Table, list[tuple[str, str, str, str, bool]]]:
    """(table, check rows (quantity, paper, ours, tolerance, passed)) of the worked examples."""
    rows, checks = [], []
    for e, r, o in zip(examples, default_results, ideal.examples, strict=True):
        s_paper = dominant(paper, e.spec.m, e.spec.b, e.corner, e.k_eq)[0]
        s_sim = dominant(sim_plant, e.spec.m, e.spec.b, e.corner, e.k_eq)[0]
        word = "stable" if e.paper_stable else "unstable"
        v_ideal, v_ours = _verdict(o.result), _verdict(r)
        rows.append((e.label, word, _f(s_paper), _f(s_sim), v_ours, _f(o.sigma_sim_plant), v_ideal))
        q = f"worked example, paper-ideal scenario: {e.label}"
        checks.append((q, word, v_ideal, "same verdict", o.reproduced))
        q = f"worked example, robot as simulated: {e.label}"
        like = r.verdict.stable_side is (s_sim < 0)
        said = f"analysis of the robot: σ {_f(s_sim)} /s"
        checks.append((q, said, v_ours, "same sign of σ", like))
    table = Table(
        (
            "example",
            "paper",
            "paper's analysis σ [1/s]",
            "iiwa7 analysis σ [1/s]",
            "iiwa7 simulation",
            "paper-ideal analysis σ [1/s]",
            "paper-ideal simulation",
        ),
        tuple(rows),
    )
    return table, checks


def _point_key(m: float, c: Corner) -> str:
    return f"m={m:g}, {c.label}"


def step_table(
    steps: Sequence[dict], simulated: Sequence[BoundaryPoint], title: str
) -> list[Block]:
    """The step-by-step boundary table (docs/report.md): b_min [N·s/m] (shift) per step and
    (m, corner), last the simulated boundary (offset from the last step)."""
    per: dict[str, dict[str, tuple[float, float]]] = {}  # (m, corner) -> step -> (b_min, shift)
    for r in steps:
        k = _point_key(r["m_kg"], Corner(r["m_eq_kg"], r["b_eq_N_s_per_m"]))
        per.setdefault(k, {})[r["step"]] = (r["b_min_N_s_per_m"], r["shift_N_s_per_m"])
    keys, labels = list(per), list(dict.fromkeys(r["step"] for r in steps))
    sim = {_point_key(p.m, p.corner): p for p in simulated}
    rows = []
    for lab in labels:
        cells = []
        for k in keys:
            b, d = per[k].get(lab, (math.nan, math.nan))
            cells.append(f"{b:.1f}" + ("" if not math.isfinite(d) else f" ({d:+.1f})"))
        rows.append((lab, *cells))
    last = labels[-1]
    cells = []
    for k in keys:
        p = sim.get(k)
        if p is None or not math.isfinite(p.b_sim):
            cells.append("-")
            continue
        d = p.b_sim - per[k][last][0]
        cells.append(f"{p.b_sim:.1f} ± {p.b_sim_halfwidth:.1f} ({d:+.1f})")
    rows.append(("simulation (episodes, σ = 0)", *cells))
    return [Paragraph(title), Table(("step", *[f"b_min, {k}" for k in keys]), tuple(rows))]
