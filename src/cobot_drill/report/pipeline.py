"""``scripts/reproduce_paper.py``: run the report's stages (:mod:`.stages`) into one folder, time
each, and write report.md, report.html and report.json (docs/report.md says what it checks)."""

from __future__ import annotations

import dataclasses
import importlib.metadata
import platform
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from cobot_drill import load_robot
from cobot_drill.report.document import Block, Heading, Paragraph, Table, to_html, to_markdown
from cobot_drill.report.settings import QUICK_TASK_POSES, ReproduceConfig
from cobot_drill.report.stages import STAGES, Context, Row, Stage
from cobot_drill.run.outputs import write_json
from cobot_drill.run.provenance import with_provenance

__all__ = ["QUICK_TASK_POSES", "ReproduceConfig", "Reproduction", "Row", "StageTime"]

TITLE = (
    "Reproduction of Aydin, Sirintuna, Basdogan: collaborative drilling with a cobot using an "
    "admittance controller"
)
VERSIONS = ("mujoco", "pin", "numpy", "scipy", "control", "rerun-sdk", "matplotlib")


@dataclasses.dataclass(frozen=True)
class StageTime:
    """A stage's wall time [s]: computing its result, then its files, figures and section."""

    compute_s: float
    output_s: float

    @property
    def total_s(self) -> float:
        return self.compute_s + self.output_s


class Reproduction:
    """Runs the stages into ``out`` and collects the report (rows, figures, beyond the paper)."""

    def __init__(self, out: Path, cfg: ReproduceConfig, progress: Callable[[str], None] = print):
        self.out = out
        self.cfg = cfg
        self.progress = progress
        self.rows: list[Row] = []
        self.figures: list[Block] = []
        self.beyond: list[Block] = []
        self.times: dict[str, StageTime] = {}
        self.ctx = Context(out, cfg, load_robot(), progress)

    @property
    def stage_times(self) -> dict[str, float]:
        """Each stage's wall time [s], by title."""
        return {k: t.total_s for k, t in self.times.items()}

    def run_stage(self, stage: Stage) -> None:
        """Compute ``stage``, write its outputs and add its section; prints and records its time."""
        self.progress(f"[{len(self.times) + 1}] {stage.title} ...")
        t0 = time.perf_counter()
        result = stage.compute(self.ctx)
        t1 = time.perf_counter()
        sec = stage.section(result, self.ctx, stage.plot(result, self.ctx))
        t = StageTime(t1 - t0, time.perf_counter() - t1)
        self.rows += sec.rows
        self.figures += sec.figures
        self.beyond += sec.beyond
        self.times[stage.title] = t
        self.progress(f"    {stage.title}: done in {t.total_s:.1f} s")

    def write_report(self, wall: float) -> tuple[Path, Path]:
        """report.md, report.html (images inline) and report.json into ``out``; ``wall`` [s]."""
        n_pass = sum(r.passed is True for r in self.rows)
        n_fail = sum(r.passed is False for r in self.rows)
        mode = "quick (coarse grids, one trial per set)" if self.cfg.quick else "full"
        times = tuple(
            (k, f"{t.compute_s:.1f}", f"{t.output_s:.1f}", f"{t.total_s:.1f}")
            for k, t in self.times.items()
        )
        blocks: list[Block] = [
            Heading(TITLE, 1),
            Paragraph(f"Mode: {mode}; seed {self.cfg.seed}. {n_pass} checks pass, {n_fail} fail."),
            Heading("The paper's numbers beside ours"),
            Table(
                ("quantity", "paper", "this project", "tolerance", "verdict"),
                tuple(r.cells() for r in self.rows),
            ),
            Heading("Figures"),
            *self.figures,
            Heading("Beyond the paper"),
            *self.beyond,
            Heading("How long each stage took"),
            Table(
                ("stage", "compute [s]", "files, figures, tables [s]", "wall time [s]"),
                times + (("total", "", "", f"{wall:.1f}"),),
            ),
            Heading("Run metadata"),
            Paragraph("Python " + platform.python_version() + "; " + ", ".join(_versions()) + "."),
        ]
        md = self.out / "report.md"
        md.write_text(to_markdown(blocks))
        page = self.out / "report.html"
        page.write_text(to_html(blocks, self.out, "cobot_drill reproduction report"))
        doc = {
            "rows": [dataclasses.asdict(r) for r in self.rows],
            "stage_times_s": self.stage_times,
            "wall_time_s": wall,
            "quick": self.cfg.quick,
            "seed": self.cfg.seed,
        }
        write_json(self.out / "report.json", with_provenance(doc, {"reproduce": self.cfg}))
        return md, page

    def run(self, stages: Sequence[Stage] = STAGES) -> tuple[Path, Path]:
        """Every stage in order, then the report; returns report.md's and report.html's paths."""
        t0 = time.perf_counter()
        self.out.mkdir(parents=True, exist_ok=True)  # a run folder claimed by the caller
        for stage in stages:
            self.run_stage(stage)
        return self.write_report(time.perf_counter() - t0)


def _versions() -> list[str]:
    out = []
    for pkg in VERSIONS:
        try:
            out.append(f"{pkg} {importlib.metadata.version(pkg)}")
        except importlib.metadata.PackageNotFoundError:
            out.append(f"{pkg} (not installed)")
    return out
