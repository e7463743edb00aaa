"""The package's exceptions: one base class, subclasses that are also ``ValueError``."""


class CobotDrillError(Exception):
    """Base class of every error raised by cobot_drill on purpose."""


class ModelError(CobotDrillError, ValueError):
    """A model file is missing or malformed, or a name (site, joint, body) does not exist."""


class ConfigError(CobotDrillError, ValueError):
    """A scenario/configuration value is missing, unknown, of the wrong type or out of range."""


class KinematicsError(CobotDrillError, ValueError):
    """A configuration violates joint limits, or an inverse-kinematics target is unreachable."""
