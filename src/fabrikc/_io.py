"""Reading robot files (TOML), configuration files (JSON) and target files (CSV).

Every failure raises :class:`RobotError` or :class:`InputError` with a one-line message
naming the file and the field or row; an unknown key is an error that names the nearest
valid one. ``-`` for a path reads standard input.
"""

from __future__ import annotations

import json
import os
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from ._errors import InputError, RobotError
from ._keys import check_keys
from ._model import Configuration, Robot, Segment, SegmentType
from ._tendon import Tendons

__all__ = ["load_robot", "robot_from_dict", "load_configuration", "configuration_from_json", "load_actuation", "read_text", "read_toml", "STDIN"]

#: The path that means standard input.
STDIN = "-"

_TYPES = ", ".join(t.value for t in SegmentType)
ROBOT_KEYS = ("name", "units", "base_position", "base_rotation", "segments")
SEGMENT_KEYS = ("type", "length", "max_bend_deg", "tendons", "radius")
TENDON_KEYS = ("count", "radius", "offset_deg", "angles_deg", "routing")


def read_text(path: str | os.PathLike[str], what: str, error: type[RobotError] | type[InputError]) -> str:
    """The UTF-8 text of a file (standard input for ``-``), or the error naming it."""
    source = str(path)
    try:
        data = sys.stdin.buffer.read() if source == STDIN else Path(path).read_bytes()
        return data.decode("utf-8")
    except OSError as exc:
        raise error(f"cannot read {what}: {exc.strerror or exc}", source=source) from None
    except UnicodeDecodeError:
        raise error(f"{what} is not UTF-8 text", source=source) from None


def read_toml(path: str | os.PathLike[str], what: str, error: type[RobotError] | type[InputError]) -> dict[str, Any]:
    """The parsed contents of a TOML file (standard input for ``-``), or the error naming it."""
    text = read_text(path, what, error)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"malformed TOML: {exc}", source=str(path)) from None


def load_robot(path: str | os.PathLike[str]) -> Robot:
    """Read a robot file (TOML, the shape of ``examples/case1.toml``); ``-`` reads standard input."""
    return robot_from_dict(read_toml(path, "robot file", RobotError), source=str(path))


def robot_from_dict(data: dict[str, Any], *, source: str | None = None) -> Robot:
    """Build a robot from the parsed contents of a robot file."""
    check_keys(data, ROBOT_KEYS, None, RobotError, source)
    segs = data.get("segments")
    if segs is None or (isinstance(segs, list) and not segs):
        raise RobotError("robot has no segments", source=source, field="segments")
    if not isinstance(segs, list):
        raise RobotError("must be an array of tables ([[segments]])", source=source, field="segments")
    segments = [_segment(item, f"segments[{i}]", source) for i, item in enumerate(segs)]
    kwargs: dict[str, Any] = {key: data[key] for key in ("base_position", "base_rotation", "name", "units") if key in data}
    for key in ("name", "units"):
        if key in kwargs and not isinstance(kwargs[key], str):
            raise RobotError("must be a string", source=source, field=key)
    try:
        return Robot(tuple(segments), **kwargs)
    except (RobotError, TypeError, ValueError) as exc:
        reason = getattr(exc, "reason", str(exc))
        raise RobotError(reason, source=source, field=getattr(exc, "field", None)) from None


def _segment(item: Any, where: str, source: str | None) -> Segment:
    if not isinstance(item, dict):
        raise RobotError("must be a table", source=source, field=where)
    check_keys(item, SEGMENT_KEYS, where, RobotError, source)
    kind = item.get("type")
    if kind is None:
        raise RobotError(f"missing type (one of {_TYPES})", source=source, field=f"{where}.type")
    try:
        stype = SegmentType(kind)
    except ValueError:
        raise RobotError(f"unknown segment type {kind!r} (one of {_TYPES})", source=source, field=f"{where}.type") from None
    if "length" not in item:
        raise RobotError("missing length", source=source, field=f"{where}.length")
    length = item["length"]
    if isinstance(length, list):
        if len(length) != 2:
            raise RobotError(f"length range must be [min, max], got {length!r}", source=source, field=f"{where}.length")
        lo, hi = length
    else:
        lo = hi = length
    try:  # the segment rules live in Segment and Tendons; here they get the file and the field
        tendons = _tendons(item["tendons"], f"{where}.tendons", source) if "tendons" in item else None
        return Segment(stype, lo, hi, item.get("max_bend_deg"), tendons, item.get("radius", 0.0))
    except RobotError as exc:
        if exc.source is not None:
            raise
        raise RobotError(exc.reason, source=source, field=f"{where}.{exc.field}") from None


def _tendons(item: Any, where: str, source: str | None) -> Tendons:
    """A ``[segments.tendons]`` table: ``count`` (+ ``offset_deg``) or ``angles_deg``, ``radius``, ``routing``."""
    if not isinstance(item, dict):
        raise RobotError("must be a table ([segments.tendons])", source=source, field=where)
    check_keys(item, TENDON_KEYS, where, RobotError, source)
    if "radius" not in item:
        raise RobotError("missing radius", source=source, field=f"{where}.radius")
    routing = item.get("routing", "base")
    if ("count" in item) == ("angles_deg" in item):
        raise RobotError("give either count (with offset_deg) or angles_deg", source=source, field=where)
    if "angles_deg" in item:
        if "offset_deg" in item:
            raise RobotError("offset_deg goes with count; angles_deg gives every angle", source=source, field=f"{where}.offset_deg")
        return Tendons(item["angles_deg"], item["radius"], routing)
    return Tendons.evenly(item["count"], item["radius"], item.get("offset_deg", 0.0), routing)


_FORMS = "a list of segment objects, a list of [theta, delta, length] rows, or an object holding a 'configuration'"

#: The keys of a solution object (``fabrikc solve``'s JSON), whose configuration a file may hold.
SOLUTION_KEYS = ("converged", "reason", "iterations", "position_error", "direction_error", "orientation_error", "within_limits", "restarts",
                 "method", "units", "angle_units", "configuration", "tip", "history", "row", "violations", "frames",
                 "actuation", "step", "jump", "tendon_step", "clearance")


def configuration_from_json(robot: Robot, data: Any, *, source: str | None = None) -> Configuration:
    """A configuration from parsed JSON: the ``configuration`` list (one object per segment),
    the array form ``[[theta, delta, length], ...]`` (``Configuration.as_array``), or an
    object holding a ``configuration`` (a solution object)."""
    degrees = False
    if isinstance(data, dict):
        if "configuration" not in data:
            raise InputError(f"configuration must be {_FORMS}", source=source)
        check_keys(data, SOLUTION_KEYS, None, InputError, source)
        units = data.get("angle_units", "rad")
        if units not in ("rad", "deg"):
            raise InputError(f"angle_units must be 'rad' or 'deg', got {units!r}", source=source, location="angle_units")
        degrees = units == "deg"
        data = data["configuration"]
    if isinstance(data, list) and data and all(isinstance(row, list) for row in data):
        cfg = _from_rows(robot, data, source)
    else:
        cfg = Configuration.from_list(robot, data, source=source)
    if degrees:  # a solution written with --degrees
        return Configuration(robot, np.radians(cfg.theta), np.radians(cfg.delta), cfg.length)
    return cfg


def _from_rows(robot: Robot, rows: list[list[Any]], source: str | None) -> Configuration:
    if len(rows) != robot.n_segments:
        raise InputError(f"configuration has {len(rows)} rows but the robot has {robot.n_segments} segments", source=source)
    items = []
    for i, (row, seg) in enumerate(zip(rows, robot.segments)):
        if len(row) != 3:
            raise InputError(f"must be [theta, delta, length], got {len(row)} values", source=source, location=f"configuration[{i}]")
        theta, delta, length = row
        item = {"type": seg.type.value, "length": length}
        if seg.type is SegmentType.CONTINUUM:
            item.update(theta=theta, delta=delta)
        elif theta not in (0, 0.0) or delta not in (0, 0.0):
            raise InputError(f"a {seg.type.value} segment does not bend", source=source, location=f"configuration[{i}]")
        items.append(item)
    return Configuration.from_list(robot, items, source=source)


def load_configuration(robot: Robot, path: str | os.PathLike[str]) -> Configuration:
    """Read a configuration JSON file (any form of :func:`configuration_from_json`); ``-`` reads standard input."""
    source = str(path)
    text = read_text(path, "configuration file", InputError)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"malformed JSON: {exc}", source=source) from None
    return configuration_from_json(robot, data, source=source)



ACTUATION_KEYS = ("tendons", "feeds")


def load_actuation(robot: Robot, path: str | os.PathLike[str]) -> Configuration:
    """The configuration that actuator readings in a JSON file put the robot in: an object
    ``{"tendons": [[...] per segment] or [...], "feeds": [...]}``, or a solution object holding
    one as ``"actuation"``; ``-`` reads standard input."""
    from ._actuation import configuration_from_actuation

    source = str(path)
    text = read_text(path, "actuation file", InputError)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"malformed JSON: {exc.msg} (line {exc.lineno})", source=source) from None
    if isinstance(data, dict) and "actuation" in data:
        check_keys(data, SOLUTION_KEYS + ("actuation",), None, InputError, source)
        data = data["actuation"]
    if not isinstance(data, dict) or "tendons" not in data:
        raise InputError('actuation must be an object {"tendons": [...], "feeds": [...]}', source=source)
    check_keys(data, ACTUATION_KEYS, None, InputError, source)
    try:
        return configuration_from_actuation(robot, data["tendons"], data.get("feeds"))
    except InputError as exc:
        raise InputError(exc.reason, source=source, location=exc.location) from None
    except (TypeError, ValueError):
        raise InputError("tendons and feeds must be numbers", source=source) from None
