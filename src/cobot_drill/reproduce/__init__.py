"""One command reproduces the paper: every figure and number beside the paper's."""

from cobot_drill.reproduce.pipeline import ReproduceConfig, Reproduction, Row

__all__ = ["ReproduceConfig", "Reproduction", "Row"]
