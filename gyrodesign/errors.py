"""Error types shared by every layer of gyrodesign.

User errors (bad parameter files, out-of-range settings) are ``ValueError``
subclasses whose message is one line naming the field, the value, the unit and
the allowed range, so that the CLI can print it without a traceback.
"""

__all__ = ["GyrodesignError", "ParameterError"]


class GyrodesignError(Exception):
    """Base class of the errors gyrodesign raises on purpose."""


class ParameterError(GyrodesignError, ValueError):
    """A parameter file or value is invalid; the message names field, value, unit and range.

    The message is kept one line whatever a file put into it: newlines, terminal escapes
    and other non-printable characters (from a file name, a key or a string value) are
    shown escaped (``\\n``, ``\\x1b``), so that they can neither split the line nor reach
    the terminal.
    """

    def __init__(self, message: str = ""):
        super().__init__("".join(c if c.isprintable() else c.encode("unicode_escape").decode()
                                 for c in str(message)))
