"""What a solve aims at: a tip position, and optionally the tip's pointing direction.

This is where a new kind of target goes: a field here, read by the reaching phases
(which place the tip on it), the finish's residual and the solution check.
"""

from __future__ import annotations

from typing import NamedTuple

from ._jit import leaf_kernel

__all__ = ["Target", "target_of"]


class Target(NamedTuple):
    """p: position p* (3-vector, robot units); z: unit direction ẑ* (zeros when has_dir is False)."""

    p: tuple[float, float, float]
    z: tuple[float, float, float]
    has_dir: bool


@leaf_kernel
def target_of(values, has_dir):
    """The Target of a checked (6,) array [p*, ẑ*] (``entry.checked_target`` normalizes ẑ*)."""
    return Target((values[0], values[1], values[2]), (values[3], values[4], values[5]), has_dir)
