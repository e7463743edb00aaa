"""The analysis package's exception."""

from cobot_drill.errors import CobotDrillError


class AnalysisError(CobotDrillError, ValueError):
    """Bad input to the LTI analysis: a parameter, grid, bound or plant file that cannot be used.

    The message names the offending field and what is allowed.
    """
