"""The package's exceptions: :class:`InputError` (a ValueError: bad input, exit 2) and
:class:`RunError` (a RuntimeError: the work failed, exit 1), the base of every module's."""


class CobotDrillError(Exception):
    """Base class of every error raised by cobot_drill on purpose."""


class InputError(CobotDrillError, ValueError):
    """Bad input: detected before any work, the message says what is allowed."""


class RunError(CobotDrillError, RuntimeError):
    """Valid input, failed work (numerical blow-up, non-convergence, a broken invariant)."""


class ModelError(InputError):
    """A model file is missing or malformed, or a name (site, joint, body) does not exist."""


class ConfigError(InputError):
    """A scenario/configuration value is missing, unknown, of the wrong type or out of range."""


class KinematicsError(InputError):
    """A configuration violates joint limits, or an inverse-kinematics target is unreachable."""


class SimulationError(RunError):
    """The simulation failed: non-finite state, MuJoCo warnings, a safety invariant broken."""
