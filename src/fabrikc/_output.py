"""Writing many solutions fast: JSON Lines and CSV, a chunk of a batch at a time.

The text of a chunk is built from its arrays, not from one dict per row: orjson writes the
numbers of the whole chunk at once (the shortest text that reads back exactly, as repr does,
but in C), and each row is then joined from constant pieces and those numbers. A number that
is not finite would be a bug: it raises instead of reaching the output.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import orjson

from ._actuation import actuation, tendon_columns
from ._errors import FabrikcError
from ._model import Robot, SegmentType
from ._orientation import quaternions_of
from ._core.layout import UNREACHABLE_REASONS
from ._clearance import Clearance
from ._results import IN_COLLISION, BatchResult

__all__ = ["Format", "FORMATS", "csv_header", "csv_chunk", "jsonl_chunk", "dumps", "summary_line"]

Format = Literal["jsonl", "csv"]
FORMATS: tuple[str, ...] = ("jsonl", "csv")


def dumps(obj: Any) -> bytes:
    """One JSON object as a line (bytes, with the newline); never NaN or infinity."""
    try:
        return orjson.dumps(obj, option=orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_APPEND_NEWLINE) if _finite(obj) else _nonfinite()
    except orjson.JSONEncodeError as exc:
        raise FabrikcError(f"internal error: cannot write JSON: {exc} (please report it)") from None


def _finite(obj: Any) -> bool:
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, dict):
        return all(_finite(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return all(_finite(v) for v in obj)
    if isinstance(obj, np.ndarray):
        return bool(np.isfinite(obj).all()) if obj.dtype.kind == "f" else True
    return True


def _nonfinite() -> bytes:
    raise FabrikcError("internal error: a non-finite number in the output (please report it)")


def _lines(block: np.ndarray) -> list[bytes]:
    """Each row of a (rows, cols) block of numbers as comma-separated text (no NaN, no inf)."""
    if block.dtype.kind == "f" and not np.isfinite(block).all():
        _nonfinite()
    if block.shape[0] == 0:
        return []
    text = orjson.dumps(np.ascontiguousarray(block), option=orjson.OPT_SERIALIZE_NUMPY)
    return text[2:-2].split(b"],[")


#: The text of a reason, by layout.Unreachable code; a converged row has none.
_REASON_TEXT = np.array([r.encode() for r in UNREACHABLE_REASONS.values()], dtype=object)


def _flags(batch: BatchResult) -> tuple[list[bytes], list[bytes], list[bytes]]:
    """converged, within_limits and reason of every row, as text (reason empty when converged)."""
    yes_no = np.array([b"false", b"true"], dtype=object)
    codes = batch.unreachable.astype(np.int64)
    reasons = _REASON_TEXT[codes]
    reasons[batch.converged] = b""
    if batch.in_collision is not None:
        reasons[batch.in_collision] = IN_COLLISION.encode()
    return yes_no[batch.converged.astype(np.int64)].tolist(), yes_no[batch.within_limits.astype(np.int64)].tolist(), reasons.tolist()


def _angles(batch: BatchResult, degrees: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    cfg = batch.configurations
    scale = 180.0 / math.pi if degrees else 1.0
    return cfg[:, :, 0] * scale, cfg[:, :, 1] * scale, batch.direction_error * scale


#: Columns after the solution's: (name, values (N,) floats or bools), e.g. a path's step and jump.
Extra = Sequence[tuple[str, np.ndarray]]


def csv_header(robot: Robot, degrees: bool, extra: Sequence[str] = ()) -> bytes:
    """The CSV header: named columns, angles in radians (or ``_deg``: degrees); then the
    tendon length changes and feeds of a robot with tendons, then ``extra``."""
    unit = "_deg" if degrees else ""
    cols = ["row", "iterations", "restarts", "converged", "reason", "within_limits", "position_error", f"direction_error{unit}",
            f"orientation_error{unit}"]
    for i in range(robot.n_segments):
        cols += [f"theta_{i}{unit}", f"delta_{i}{unit}", f"length_{i}"]
    if robot.has_tendons:
        cols += [f"tendon_{c.segment}_{c.number}" for c in tendon_columns(robot)]
        cols += [f"feed_{k}" for k, seg in enumerate(robot.segments) if seg.type is SegmentType.PRISMATIC]
    return (",".join([*cols, *extra]) + "\n").encode()


#: The CSV columns of a batch solved among obstacles (``BatchResult.clearance``), after the
#: actuation's: the body's least clearance and where it is (empty cells where there is none).
CLEARANCE_COLUMNS = ("clearance", "clearance_segment", "clearance_s", "clearance_obstacle")


def _clearance_text(c: Clearance) -> bytes:
    """The CLEARANCE_COLUMNS cells of one clearance."""
    cells = c.to_dict()
    return b",".join(b"" if v is None else orjson.dumps(v) for v in (cells["distance"], cells["segment"], cells["s"], cells["obstacle"]))


def _extra_cells(batch: BatchResult, extra: Extra) -> list[bytes] | None:
    """Per row, the text of the actuation (robot with tendons), the clearance (among
    obstacles: CLEARANCE_COLUMNS) and the extra columns, or None."""
    blocks = []
    if batch.robot.has_tendons:
        act = actuation(batch.robot, batch.configurations)
        blocks.append(_lines(np.column_stack([act.tendons, act.feeds])))
    if batch.clearance is not None:
        blocks.append([_clearance_text(Clearance.of_row(row)) for row in batch.clearance])
    for _name, values in extra:
        blocks.append(_bool_text(values) if values.dtype == bool else _lines(np.asarray(values, dtype=float)[:, None]))
    if not blocks:
        return None
    return [b",".join(cells) for cells in zip(*blocks)]


def _bool_text(values: np.ndarray) -> list[bytes]:
    return np.array([b"false", b"true"], dtype=object)[values.astype(np.int64)].tolist()  # type: ignore[no-any-return]


def csv_chunk(batch: BatchResult, first_row: int, degrees: bool, extra: Extra = ()) -> bytes:
    """The CSV rows of a batch chunk, numbered from ``first_row``; an empty direction_error
    for targets without a direction, and orientation_error without an orientation; the
    columns of :func:`csv_header`."""
    theta, delta, dir_err = _angles(batch, degrees)
    n = batch.configurations.shape[1]
    cfg = np.stack([theta, delta, batch.configurations[:, :, 2]], axis=2).reshape(len(batch), 3 * n)
    ints = _lines(np.column_stack([np.arange(first_row, first_row + len(batch)), batch.iterations, batch.restarts]))
    conv, within, reasons = _flags(batch)
    if batch.has_orientation:
        ori = batch.orientation_error * (180.0 / math.pi if degrees else 1.0)
        nums = _lines(np.column_stack([batch.position_error, dir_err, ori, cfg]))
        lines = [b",".join(cells) for cells in zip(ints, conv, reasons, within, nums)]
    elif batch.has_direction:
        errs = _lines(np.column_stack([batch.position_error, dir_err]))
        rest = _lines(cfg)
        lines = [b",".join(cells) for cells in zip(ints, conv, reasons, within, errs, [b""] * len(batch), rest)]
    else:
        errs = _lines(batch.position_error[:, None])
        rest = _lines(cfg)
        lines = [b",".join(cells) for cells in zip(ints, conv, reasons, within, errs, [b""] * len(batch), [b""] * len(batch), rest)]
    more = _extra_cells(batch, extra)
    if more is not None:
        lines = [a + b"," + b for a, b in zip(lines, more)]
    return b"\n".join(lines) + b"\n" if lines else b""


def _jsonl_template(robot: Robot, method: str, degrees: bool) -> list[bytes]:
    """The constant pieces of a JSON Lines row: each is followed by one of its values (the
    row's closing brace comes last)."""
    pieces = [b'{"converged":', b',"reason":', b',"iterations":', b',"position_error":', b',"direction_error":',
              b',"orientation_error":', b',"within_limits":', b',"restarts":']
    unit = b'"deg"' if degrees else b'"rad"'
    opening = b',"method":"' + method.encode() + b'","units":"' + robot.units.encode() + b'","angle_units":' + unit + b',"configuration":['
    for i, seg in enumerate(robot.segments):
        pieces.append((opening if i == 0 else b"},") + b'{"type":"' + seg.type.value.encode() + b'","length":')
        if seg.type is SegmentType.CONTINUUM:
            pieces += [b',"theta":', b',"delta":']
    pieces += [b'}],"tip":{"position":[', b",", b",", b'],"direction":[', b",", b",", b'],"quaternion":[', b",", b",", b",", b"]}",
               b',"row":']
    return pieces


def _extra_json(batch: BatchResult, extra: Extra) -> list[bytes] | None:
    """Per row, the JSON members after the solution object's own (``"actuation"`` of a robot
    with tendons, ``"clearance"`` among obstacles, then ``extra``), each row's text starting
    with a comma; or None."""
    parts = []
    if batch.robot.has_tendons:
        act = actuation(batch.robot, batch.configurations)
        cols = tendon_columns(batch.robot)
        seg = [c.segment for c in cols]
        rows = []
        for tendons, feeds in zip(act.tendons.tolist(), act.feeds.tolist()):
            per: list[list[float]] = [[] for _ in batch.robot.segments]
            for k, v in zip(seg, tendons):
                per[k].append(v)
            rows.append(b',"actuation":' + orjson.dumps({"tendons": per, "feeds": feeds}))
        parts.append(rows)
    if batch.clearance is not None:
        parts.append([b',"clearance":' + orjson.dumps(Clearance.of_row(row).to_dict()) for row in batch.clearance])
    for name, values in extra:
        text = _bool_text(values) if values.dtype == bool else _lines(np.asarray(values, dtype=float)[:, None])
        key = b',"' + name.encode() + b'":'
        parts.append([key + t for t in text])
    if not parts:
        return None
    return [b"".join(cells) for cells in zip(*parts)]


def jsonl_chunk(batch: BatchResult, first_row: int, degrees: bool, extra: Extra = ()) -> bytes:
    """The JSON Lines of a batch chunk (one solution object per line, then the actuation of a
    robot with tendons, ``extra`` and the ``row``)."""
    robot = batch.robot
    theta, delta, dir_err = _angles(batch, degrees)
    ori = batch.orientation_error * (180.0 / math.pi if degrees else 1.0)
    cols = [batch.position_error, dir_err, ori]
    for i, seg in enumerate(robot.segments):
        cols.append(batch.configurations[:, i, 2])
        if seg.type is SegmentType.CONTINUUM:
            cols += [theta[:, i], delta[:, i]]
    quats = quaternions_of(batch.tip_x_axes, batch.tip_directions)
    nums = _lines(np.column_stack(cols + [batch.tip_positions, batch.tip_directions, quats]))
    ints = _lines(np.column_stack([batch.iterations, batch.restarts, np.arange(first_row, first_row + len(batch))]))
    pieces = _jsonl_template(robot, batch.method, degrees)
    conv, within, reasons = _flags(batch)
    reasons = [b'"' + r + b'"' if r else b"null" for r in reasons]
    parts = [b""] * (2 * len(pieces))
    parts[0::2] = pieces
    more = _extra_json(batch, extra) or [b""] * len(nums)
    out = []
    for k in range(len(nums)):
        its, rst, row = ints[k].split(b",")
        num = nums[k].split(b",")
        if not batch.has_direction:
            num[1] = b"null"
        if not batch.has_orientation:
            num[2] = b"null"
        parts[1::2] = [conv[k], reasons[k], its, num[0], num[1], num[2], within[k], rst, *num[3:], more[k], row]
        out.append(b"".join(parts) + b"}")
    return b"\n".join(out) + b"\n" if out else b""


def summary_line(rows: int, converged: int, reasons: dict[str, int]) -> str:
    """The one line a run over many targets ends with on stderr."""
    parts = [f"{rows} rows", f"{converged} converged"] + [f"{name}: {count}" for name, count in sorted(reasons.items())]
    return "fabrikc: " + ", ".join(parts)
