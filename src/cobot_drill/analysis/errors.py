"""The analysis package's exception."""

from cobot_drill.errors import InputError


class AnalysisError(InputError):
    """Bad input to the LTI analysis (parameter, grid, bound, plant file); the message names it."""
