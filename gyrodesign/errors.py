"""Error types shared by every layer of gyrodesign.

User errors (bad parameter files, out-of-range settings) are ``ValueError``
subclasses whose message is one line naming the field, the value, the unit and
the allowed range, so that the CLI can print it without a traceback.
"""

__all__ = ["GyrodesignError", "ParameterError"]


class GyrodesignError(Exception):
    """Base class of the errors gyrodesign raises on purpose."""


class ParameterError(GyrodesignError, ValueError):
    """A parameter file or value is invalid; the message names field, value, unit and range."""
