"""Random configurations inside a robot's limits, and the reachable targets they reach
(for workspaces, tests and benchmarks)."""

from __future__ import annotations

import numpy as np

from ._compiled import arrays_of
from ._core._jit import compile_notice
from ._core.entry import forward_tips
from ._model import Configuration, Robot, SegmentType

__all__ = ["random_configuration", "random_configurations", "random_targets"]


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


def random_configurations(robot: Robot, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` configurations (count, n, 3) drawn as :func:`random_configuration` draws one."""
    cfgs = np.zeros((count, robot.n_segments, 3))
    for i, seg in enumerate(robot.segments):
        if seg.type is SegmentType.CONTINUUM:
            cfgs[:, i, 0] = rng.uniform(0.0, seg.max_bend, count)
            cfgs[:, i, 1] = rng.uniform(-np.pi, np.pi, count)
        cfgs[:, i, 2] = seg.length_min if seg.fixed_length else rng.uniform(seg.length_min, seg.length_max, count)
    return cfgs


def random_targets(robot: Robot, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Reachable targets: tip positions and directions (each (count, 3)) of random
    configurations (:func:`random_configurations`), by forward kinematics on all cores."""
    cfgs = random_configurations(robot, count, rng)
    tips = np.empty((count, 6))
    if count:
        with compile_notice("forward kinematics"):
            forward_tips(arrays_of(robot).blob, cfgs, tips)
    return tips[:, :3].copy(), tips[:, 3:].copy()
