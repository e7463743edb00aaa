"""Reports and figures: the one-command reproduction of the paper (:mod:`.pipeline`, its stages in
:mod:`.stages`), the comparison of parameter sets (:mod:`.compare`), trial figures and the map runs
(:mod:`.maps`)."""

from cobot_drill.report.pipeline import ReproduceConfig, Reproduction, Row

__all__ = ["ReproduceConfig", "Reproduction", "Row"]
