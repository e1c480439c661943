"""Unknown keys in files are errors that name the nearest valid key ("did you mean ...?")."""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Any

from ._errors import InputError, RobotError

__all__ = ["check_keys"]


def check_keys(table: dict[str, Any], allowed: Iterable[str], where: str | None, error: type[RobotError] | type[InputError], source: str | None) -> None:
    """Raise ``error`` for the first key of ``table`` not in ``allowed``, naming the nearest valid one.

    ``where``: the table's own place (``segments[2]``, ``configuration[0]``), or None at the top.
    """
    allowed = tuple(allowed)
    for key in table:
        if key not in allowed:
            near = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.5)
            hint = f" (did you mean {near[0]}?)" if near else f" (known: {', '.join(allowed)})"
            place = f"{where}.{key}" if where else str(key)
            if error is RobotError:
                raise RobotError(f"unknown key {key!r}{hint}", source=source, field=place)
            raise InputError(f"unknown key {key!r}{hint}", source=source, location=place)
