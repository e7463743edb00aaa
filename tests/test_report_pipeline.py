"""The report's pipeline: stages run in order, each section lands in its place, and the report
says how long each stage took (two stand-in stages; the real ones in test_reproduce*.py)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from cobot_drill.report.document import Paragraph
from cobot_drill.report.pipeline import ReproduceConfig, Reproduction
from cobot_drill.report.stages import STAGES, Context, Row, Section, Stage


def _stage(title: str, value: float) -> Stage:
    def compute(ctx: Context) -> float:
        return value

    def plot(res: float, ctx: Context) -> dict:
        png = ctx.out / f"{title}.png"
        png.write_bytes(b"\x89PNG\r\n\x1a\n")
        return {"only": ctx.figure(png, f"{title}.png", f"{title} figure")}

    def section(res: float, ctx: Context, figs: dict) -> Section:
        return Section(
            rows=(Row(f"{title} quantity", "1", f"{res:g}", "exact", res > 0),),
            figures=(figs["only"],),
            beyond=(Paragraph(f"{title} beyond"),),
        )

    return Stage(title, compute, plot, section)


def test_stages_in_order_and_timed(tmp_path):
    rep = Reproduction(tmp_path, ReproduceConfig.make(quick=True), progress=lambda s: None)
    rep.run((_stage("first", 2.0), _stage("second", 0.0)))
    assert [r.quantity for r in rep.rows] == ["first quantity", "second quantity"]
    assert rep.rows[0].passed is True and rep.rows[1].passed is False
    md = (tmp_path / "report.md").read_text()
    assert md.index("first figure") < md.index("second figure") < md.index("first beyond")
    assert "How long each stage took" in md and "| first |" in md and "| total |" in md
    assert list(rep.times) == ["first", "second"]
    assert all(t.compute_s >= 0 and t.output_s >= 0 for t in rep.times.values())
    doc = json.loads((tmp_path / "report.json").read_text())
    assert doc["stage_times_s"] == pytest.approx(rep.stage_times)
    assert (tmp_path / "figures" / "first.png").is_file()


def test_the_reports_stages():
    assert [s.title for s in STAGES] == [
        "identification of T2, T4, T6 and G",
        "stability, transparency and allowable maps",
        "drilling trials of sets I-III",
        "beyond the paper: simulation vs analysis, faults",
        "beyond the paper: design of the admittance",
        "beyond the paper: arm physics and workspace",
    ]


def test_row_is_frozen_and_says_its_verdict():
    r = Row("q", "1", "2", "±1", np.float64(3.0) <= 1.0, known="why")
    assert r.passed is False and r.cells()[-1] == "known deviation: why"
    assert Row("q", "1", "2", "±1", np.float64(0.5) <= 1.0).passed is True
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.passed = True  # type: ignore[misc]


def test_validation_section_names_its_robots_as_configured(tmp_path):
    """The theory-against-simulation text names the robots the stage runs (the ideal arm's
    episodes, the default robot's fault scenarios), not literal names (robots named: iiwa7)."""
    from types import SimpleNamespace

    from cobot_drill.report.stages import validation

    cfg = dataclasses.replace(ReproduceConfig.make(quick=True), ideal_robot="iiwa7")
    for default in ("iiwa7", "iiwa7_physical"):
        ctx = SimpleNamespace(cfg=cfg, robot=SimpleNamespace(name=default))
        text = validation._robots(ctx)
        assert "episodes run on iiwa7 " in text and f"default robot {default}." in text
    assert "iiwa7" not in validation.THREE_MODELS.replace("iiwa7_paper_ideal", "")
