"""The reproduction report's stages, in the order they run. Each module has ``TITLE``, a frozen
``Result``, ``compute(ctx) -> Result``, ``plot(result, ctx) -> Figures`` (its files and figures)
and ``section(result, ctx, figures) -> Section`` (its rows and blocks)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from types import ModuleType
from typing import Any

from cobot_drill.report.stages import (
    analysis,
    arm_physics,
    design,
    identification,
    trials,
    validation,
)
from cobot_drill.report.stages.common import Context, Figures, Row, Section


@dataclasses.dataclass(frozen=True)
class Stage:
    """One stage: compute its result, write its files and figures, give its report section."""

    title: str
    compute: Callable[[Context], Any]
    plot: Callable[[Any, Context], Figures]
    section: Callable[[Any, Context, Figures], Section]

    @classmethod
    def of(cls, module: ModuleType) -> Stage:
        return cls(module.TITLE, module.compute, module.plot, module.section)


#: Every stage of the report, in order.
STAGES: tuple[Stage, ...] = tuple(
    Stage.of(m) for m in (identification, analysis, trials, validation, design, arm_physics)
)

__all__ = ["STAGES", "Context", "Figures", "Row", "Section", "Stage"]
