"""Reading robot files (TOML), configuration files (JSON) and target files (CSV).

Every failure raises :class:`RobotError` or :class:`InputError` with a one-line
message naming the file and the field or row.
"""

from __future__ import annotations

import csv
import json
import math
import os
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ._errors import InputError, RobotError
from ._model import Configuration, Robot, Segment, SegmentType

__all__ = ["load_robot", "robot_from_dict", "load_configuration", "iter_target_chunks", "TargetHeader"]

_TYPES = ", ".join(t.value for t in SegmentType)


def load_robot(path: str | os.PathLike[str]) -> Robot:
    """Read a robot file (TOML, the shape of ``examples/case1.toml``)."""
    source = str(path)
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except OSError as exc:
        raise RobotError(f"cannot read robot file: {exc.strerror or exc}", source=source) from None
    except UnicodeDecodeError:
        raise RobotError("robot file is not UTF-8 text", source=source) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RobotError(f"malformed TOML: {exc}", source=source) from None
    return robot_from_dict(data, source=source)


def robot_from_dict(data: dict[str, Any], *, source: str | None = None) -> Robot:
    """Build a robot from the parsed contents of a robot file."""
    segs = data.get("segments")
    if segs is None or (isinstance(segs, list) and not segs):
        raise RobotError("robot has no segments", source=source, field="segments")
    if not isinstance(segs, list):
        raise RobotError("must be an array of tables ([[segments]])", source=source, field="segments")
    segments = []
    for i, item in enumerate(segs):
        where = f"segments[{i}]"
        if not isinstance(item, dict):
            raise RobotError("must be a table", source=source, field=where)
        kind = item.get("type")
        if kind is None:
            raise RobotError(f"missing type (one of {_TYPES})", source=source, field=f"{where}.type")
        try:
            stype = SegmentType(kind)
        except ValueError:
            raise RobotError(
                f"unknown segment type {kind!r} (one of {_TYPES})", source=source, field=f"{where}.type"
            ) from None
        if "length" not in item:
            raise RobotError("missing length", source=source, field=f"{where}.length")
        length = item["length"]
        if isinstance(length, list):
            if len(length) != 2:
                raise RobotError(
                    f"length range must be [min, max], got {length!r}", source=source, field=f"{where}.length"
                )
            lo, hi = length
        else:
            lo = hi = length
        try:  # the segment rules live in Segment; here they get the file and the field
            segments.append(Segment(stype, lo, hi, item.get("max_bend_deg")))
        except RobotError as exc:
            raise RobotError(exc.reason, source=source, field=f"{where}.{exc.field}") from None
    kwargs: dict[str, Any] = {}
    for key in ("base_position", "base_rotation"):
        if key in data:
            kwargs[key] = data[key]
    name = data.get("name", "")
    units = data.get("units", "mm")
    if not isinstance(name, str):
        raise RobotError("must be a string", source=source, field="name")
    if not isinstance(units, str):
        raise RobotError("must be a string", source=source, field="units")
    try:
        return Robot(tuple(segments), name=name, units=units, **kwargs)
    except (RobotError, TypeError, ValueError) as exc:
        reason = getattr(exc, "reason", str(exc))
        raise RobotError(reason, source=source, field=getattr(exc, "field", None)) from None


def load_configuration(robot: Robot, path: str | os.PathLike[str]) -> Configuration:
    """Read a configuration JSON file: a ``configuration`` list, or an object holding one."""
    source = str(path)
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read configuration file: {exc.strerror or exc}", source=source) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"malformed JSON: {exc}", source=source) from None
    if isinstance(data, dict) and "configuration" in data:
        data = data["configuration"]
    return Configuration.from_list(robot, data, source=source)


class TargetHeader:
    """The two accepted CSV headers."""

    POSE = ("x", "y", "z", "dx", "dy", "dz")
    POSITION = ("x", "y", "z")


def _parse_row(row: list[str], header: tuple[str, ...], rowno: int, source: str) -> list[float]:
    if len(row) != len(header):
        raise InputError(
            f"expected {len(header)} columns ({','.join(header)}), got {len(row)}", source=source, location=f"row {rowno}"
        )
    try:  # fast path: every cell a finite number and the direction non-zero
        values = [float(cell) for cell in row]
    except ValueError:
        values = []
    if values and all(map(math.isfinite, values)):
        if len(values) == 3 or math.sqrt(values[3] ** 2 + values[4] ** 2 + values[5] ** 2) > 1e-12:
            return values
    values = []  # the slow path names the first bad cell
    for name, cell in zip(header, row):
        try:
            v = float(cell)
        except ValueError:
            raise InputError(f"column {name}: not a number: {cell.strip()!r}", source=source, location=f"row {rowno}") from None
        if not math.isfinite(v):
            raise InputError(f"column {name}: must be finite, got {cell.strip()}", source=source, location=f"row {rowno}")
        values.append(v)
    if len(header) == 6:
        norm = math.sqrt(values[3] ** 2 + values[4] ** 2 + values[5] ** 2)
        if not norm > 1e-12:
            raise InputError("direction (dx, dy, dz) is zero", source=source, location=f"row {rowno}")
    return values


def iter_target_chunks(
    path: str | os.PathLike[str], chunk_rows: int = 8192
) -> Iterator[tuple[np.ndarray, np.ndarray | None]]:
    """Yield (positions (k, 3), directions (k, 3) or None) chunks of a targets CSV.

    The header is ``x,y,z,dx,dy,dz`` (pose targets) or ``x,y,z`` (position only).
    Bad rows raise :class:`InputError` naming the row (1-based, header excluded)
    when the chunk holding them is read: validate the whole file with
    :func:`count_targets` first to fail before any output.
    """
    source = str(path)
    try:
        handle = open(path, newline="", encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read targets file: {exc.strerror or exc}", source=source) from None
    with handle:
        reader = csv.reader(handle)
        try:
            first = next(reader, None)
        except (csv.Error, UnicodeDecodeError) as exc:
            raise InputError(f"unreadable CSV: {exc}", source=source, location="header") from None
        if first is None:
            raise InputError("empty file (expected header x,y,z,dx,dy,dz)", source=source)
        header = tuple(c.strip().lower() for c in first)
        if header not in (TargetHeader.POSE, TargetHeader.POSITION):
            raise InputError(
                f"header must be x,y,z,dx,dy,dz or x,y,z, got {','.join(first)}", source=source, location="header"
            )
        has_dir = len(header) == 6
        buf: list[list[float]] = []
        rowno = 0
        try:
            for row in reader:
                if not row or all(not c.strip() for c in row):
                    continue  # blank lines carry no target
                rowno += 1
                buf.append(_parse_row(row, header, rowno, source))
                if len(buf) >= chunk_rows:
                    yield _chunk(buf, has_dir)
                    buf = []
        except (csv.Error, UnicodeDecodeError) as exc:
            raise InputError(f"unreadable CSV: {exc}", source=source, location=f"row {rowno + 1}") from None
        if buf:
            yield _chunk(buf, has_dir)


def _chunk(buf: list[list[float]], has_dir: bool) -> tuple[np.ndarray, np.ndarray | None]:
    arr = np.array(buf, dtype=float)
    return arr[:, :3], (arr[:, 3:] if has_dir else None)


def count_targets(path: str | os.PathLike[str]) -> int:
    """Validate a whole targets CSV (bounded memory); return its number of rows."""
    return sum(pos.shape[0] for pos, _ in iter_target_chunks(path))
