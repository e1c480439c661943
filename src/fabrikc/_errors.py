"""Exceptions raised by fabrikc.

Every error the library raises on bad input derives from :class:`FabrikcError`,
so callers can catch one type. Messages are single lines that name the file,
field or row at fault; the CLI prints them as they are. (``UnreachableTarget``,
which carries a result, lives beside the results in ``_results``.)
"""

from __future__ import annotations

__all__ = ["FabrikcError", "RobotError", "InputError"]


class FabrikcError(Exception):
    """Base class of every error raised by fabrikc."""


class RobotError(FabrikcError, ValueError):
    """An invalid robot description (in code or in a robot file).

    Attributes:
        source: The robot file's path, or ``None`` for a robot built in code.
        field: The offending field, e.g. ``"segments[2].length"``, or ``None``.
    """

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None):
        self.source = source
        self.field = field
        self.reason = message
        where = ": ".join(part for part in (source, field) if part)
        super().__init__(f"{where}: {message}" if where else message)


class InputError(FabrikcError, ValueError):
    """An invalid target, configuration or target file.

    Attributes:
        source: The file at fault (e.g. a targets CSV), or ``None``.
        location: Where in it, e.g. ``"row 7"`` or ``"configuration[1].theta"``.
    """

    def __init__(self, message: str, *, source: str | None = None, location: str | None = None):
        self.source = source
        self.location = location
        self.reason = message
        where = ": ".join(part for part in (source, location) if part)
        super().__init__(f"{where}: {message}" if where else message)
