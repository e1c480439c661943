"""What a solve aims at: a tip position, optionally the tip's pointing direction, and
optionally its roll about that direction (a full pose).

This is where a new kind of target goes: a field here, read by the reaching phases
(which place the tip on it), the finish's residual and the solution check.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ._jit import leaf_kernel
from .layout import TargetKind
from .vec3 import cross

__all__ = ["Target", "Aim", "target_of", "aim_of", "roll_error"]


class Target(NamedTuple):
    """p: position p* (3-vector, robot units); z: unit direction ẑ* (zeros when has_dir is
    False); with has_roll, x and y: the target frame's other axes x̂*, ŷ* = ẑ* × x̂* (the
    columns of R*; zeros otherwise)."""

    p: tuple[float, float, float]
    z: tuple[float, float, float]
    has_dir: bool
    x: tuple[float, float, float]
    y: tuple[float, float, float]
    has_roll: bool


class Aim(NamedTuple):
    """What the reaching phases place the tip on: p* and, with has_dir, ẑ* (the roll of a full
    pose is the finish's, so the phases are not given it)."""

    p: tuple[float, float, float]
    z: tuple[float, float, float]
    has_dir: bool


@leaf_kernel
def aim_of(tgt):
    """The Aim of a Target."""
    return Aim(tgt.p, tgt.z, tgt.has_dir)


@leaf_kernel
def target_of(values, kind):
    """The Target of a checked (TARGET_WIDTH,) row [p*, ẑ*, x̂*] of a TargetKind ``kind``
    (``entry.checked_target`` normalizes ẑ* and makes x̂* a unit vector normal to it)."""
    z = (values[3], values[4], values[5])
    x = (values[6], values[7], values[8])
    return Target((values[0], values[1], values[2]), z, kind != TargetKind.POSITION.value, x, cross(z, x), kind == TargetKind.POSE.value)


@leaf_kernel
def roll_error(R, x, y):
    """ψ (rad, in (-π, π]): the rotation about the tip axis from x̂* to the tip frame's x axis
    (R: the tip frame, axes as columns; x, y: the target's x̂*, ŷ*). With the tip axis on ẑ*,
    R = R* Rz(ψ) and |ψ| is the angle of R_tipᵀ R*; otherwise ψ is that of the tip's x axis
    projected onto the plane of x̂*, ŷ*."""
    c = R[0, 0] * x[0] + R[1, 0] * x[1] + R[2, 0] * x[2]
    s = R[0, 0] * y[0] + R[1, 0] * y[1] + R[2, 0] * y[2]
    return math.atan2(s, c)
