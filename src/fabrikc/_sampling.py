"""Random configurations inside a robot's limits (for workspaces, tests and benchmarks)."""

from __future__ import annotations

import numpy as np

from ._model import Configuration, Robot, SegmentType
from ._solver import forward

__all__ = ["random_configuration", "random_targets"]


def random_configuration(robot: Robot, rng: np.random.Generator) -> Configuration:
    """θ ~ U[0, max_bend], δ ~ U[-π, π), every length ~ U[min, max]."""
    n = robot.n_segments
    theta = np.zeros(n)
    delta = np.zeros(n)
    length = np.empty(n)
    for i, seg in enumerate(robot.segments):
        if seg.type is SegmentType.CONTINUUM:
            theta[i] = rng.uniform(0.0, seg.max_bend)
            delta[i] = rng.uniform(-np.pi, np.pi)
        length[i] = rng.uniform(seg.length_min, seg.length_max) if not seg.fixed_length else seg.length_min
    return Configuration(robot, theta, delta, length)


def random_targets(robot: Robot, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Reachable targets: tip positions and directions (each (count, 3)) of random configurations."""
    positions = np.empty((count, 3))
    directions = np.empty((count, 3))
    for j in range(count):
        fk = forward(robot, random_configuration(robot, rng))
        positions[j] = fk.tip_position
        directions[j] = fk.tip_direction
    return positions, directions
