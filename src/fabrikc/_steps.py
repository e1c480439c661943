"""Distances between configurations as a path sees them: bend-vector coordinates normalized
by the ranges, in which a step is measured (``step_sizes``) and configurations are blended."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ._model import Robot, SegmentType

__all__ = ["bend_coordinates", "from_bend_coordinates", "step_sizes"]


def _scales(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Per segment: 1 / max_bend (0 for straight ones) and 1 / length range (0 for fixed ones)."""
    bend = np.array([1.0 / s.max_bend if s.type is SegmentType.CONTINUUM else 0.0 for s in robot.segments])
    length = np.array([0.0 if s.fixed_length else 1.0 / (s.length_max - s.length_min) for s in robot.segments])
    return bend, length


def bend_coordinates(robot: Robot, cfgs: npt.ArrayLike) -> np.ndarray:
    """Configurations (..., n, 3) in bend-vector coordinates normalized by the ranges (..., 3n):
    per segment θ cos δ / max_bend, θ sin δ / max_bend (0 for straight segments) and the length
    / its range (0 for fixed lengths). Smooth through the straight shape: δ's wrap-around and its
    arbitrary value at θ = 0 do not move a point."""
    c = np.asarray(cfgs, dtype=float)
    bend, length = _scales(robot)
    u = c[..., 0] * np.cos(c[..., 1]) * bend
    v = c[..., 0] * np.sin(c[..., 1]) * bend
    return np.concatenate([u, v, c[..., 2] * length], axis=-1)


def step_sizes(robot: Robot, before: npt.ArrayLike, after: npt.ArrayLike) -> np.ndarray:
    """L∞ change from configurations ``before`` to ``after`` ((..., n, 3) each) in bend-vector
    coordinates normalized by the ranges (:func:`bend_coordinates`): 1 is a whole bending limit
    or a whole length range. The bend vector θ (cos δ, sin δ) is smooth through the straight
    shape, so neither δ's wrap-around nor its arbitrary value at θ = 0 counts as a change."""
    step: np.ndarray = np.abs(bend_coordinates(robot, after) - bend_coordinates(robot, before)).max(axis=-1)
    return step


def from_bend_coordinates(robot: Robot, coords: np.ndarray, like: np.ndarray) -> np.ndarray:
    """The configurations (..., n, 3) of bend-vector coordinates (..., 3n) (the inverse of
    :func:`bend_coordinates`): δ and the fixed lengths taken from ``like`` (..., n, 3) where the
    coordinates do not hold them (a straight segment's δ, a fixed length)."""
    bend, length = _scales(robot)
    n = robot.n_segments
    u, v, w = coords[..., :n], coords[..., n : 2 * n], coords[..., 2 * n :]
    with np.errstate(divide="ignore", invalid="ignore"):
        theta = np.hypot(u, v) / np.where(bend > 0, bend, 1.0)
        lengths = np.where(length > 0, w / np.where(length > 0, length, 1.0), like[..., 2])
    out = np.empty(like.shape)
    out[..., 0] = np.where(bend > 0, theta, 0.0)
    out[..., 1] = np.where(out[..., 0] > 0, np.arctan2(v, u), like[..., 1])
    out[..., 2] = lengths
    return out
