"""The compiled form of a robot: the flat arrays the kernels take, built once and kept on it.

The value types (``_model``) are pure data; this is where a robot meets the kernels'
layouts (``_core.layout``). The arrays are read-only and cached in the robot's private
``_derived`` dict, so a solve in a loop pays for them once.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._core.geometry import LINK_CAP
from ._core.layout import Kind, output_size, pack_blob
from ._core.shell import shell_band
from ._model import Robot, SegmentType
from ._options import default_tol

__all__ = ["RobotArrays", "arrays_of", "KIND_OF", "kernel_input"]

#: The robot table's kind code of each segment type.
KIND_OF = {SegmentType.CONTINUUM: Kind.CONTINUUM, SegmentType.RIGID: Kind.RIGID, SegmentType.PRISMATIC: Kind.PRISMATIC}


def kernel_input(a: np.ndarray) -> np.ndarray:
    """A C-contiguous read-only view of ``a`` (a copy only where it is not contiguous) for a
    kernel that only reads it. numba compiles one specialization per writability, so a
    caller's writable array and a result's read-only one would compile the kernel twice."""
    view = np.ascontiguousarray(a).view()
    view.setflags(write=False)
    return view


class RobotArrays(NamedTuple):
    """A robot as the kernels take it (every array read-only)."""

    blob: np.ndarray  # (4 + n + K, N_COLS): the base frame over the table over the shell band (layout.pack_blob)
    table: np.ndarray  # (n, N_COLS): one row per segment (layout.Col)
    base: np.ndarray  # (4, 4): the base frame
    straight: np.ndarray  # (n, 3): the straight start [θ, δ, L] (Robot.straight)
    m: int  # continuum segments
    out_size: int  # a solve's output array without a history (layout.output_size)
    default_tol: float  # 1e-3 mm in the robot's units (_options.default_tol)
    body: np.ndarray  # (n,): each segment's body radius (Segment.radius)


def arrays_of(robot: Robot) -> RobotArrays:
    """The robot's compiled arrays (built at the first call, then kept on the robot)."""
    arrays = robot._derived.get("arrays")
    if arrays is None:
        arrays = _build(robot)
        robot._derived["arrays"] = arrays
    return arrays


def _build(robot: Robot) -> RobotArrays:
    table = np.array(
        [(KIND_OF[s.type], s.length_min, s.length_max, min(s.max_bend, LINK_CAP), s.max_bend) for s in robot.segments],
        dtype=float,
    )
    base = np.eye(4)
    base[:3, :3] = np.array(robot.base_rotation)
    base[:3, 3] = robot.base_position
    blob = pack_blob(base, table, shell_band(table))  # the band: once, about 35 ms for case 1
    straight = robot.straight()._rows
    body = np.array([s.radius for s in robot.segments], dtype=float)
    for arr in (table, base, blob, body):
        arr.setflags(write=False)
    m = sum(1 for s in robot.segments if s.type is SegmentType.CONTINUUM)
    return RobotArrays(blob, table, base, straight, m, output_size(robot.n_segments), default_tol(robot.mm_per_unit), body)

