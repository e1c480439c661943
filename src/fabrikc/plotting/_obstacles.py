"""A scene's obstacles in the pictures: each as parametric surfaces (x, y, z grids), drawn by
matplotlib (.png/.svg) and plotly (.html) alike, coloured by whether the body touches them."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import numpy.typing as npt

from .._clearance import clearance, point_at
from .._model import Robot
from .._results import SolveResult
from .._scene import Box, Capsule, HalfSpace, Scene, Sphere
from ._draw import draw_robot, draw_target, equal_axes, result_title

__all__ = ["surfaces", "obstacle_colours", "plot_among", "rotation_to", "CLEAR_COLOUR", "HIT_COLOUR"]

CLEAR_COLOUR, HIT_COLOUR = "lightsteelblue", "tomato"
_N = 24  # grid lines per surface direction


def rotation_to(axis: npt.ArrayLike) -> np.ndarray:
    """A rotation (3, 3) whose z column is the direction of ``axis`` (its x, y columns: two unit
    vectors across it, for drawing round things and planes about it)."""
    z = np.asarray(axis, dtype=float)
    z = z / np.linalg.norm(z)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


Grids = tuple[np.ndarray, np.ndarray, np.ndarray]


def _ball(center: np.ndarray, r: float) -> Grids:
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, _N), np.linspace(0, np.pi, _N // 2))
    return (center[0] + r * np.cos(u) * np.sin(v), center[1] + r * np.sin(u) * np.sin(v), center[2] + r * np.cos(v))


def surfaces(ob: Any, size: float) -> list[Grids]:
    """An obstacle as surfaces, each (x, y, z) grids; a half-space as a square of side ``size``."""
    if isinstance(ob, Sphere):
        return [_ball(ob.center, ob.radius)]
    if isinstance(ob, Capsule):
        axis = ob.end - ob.start
        length = float(np.linalg.norm(axis))
        out: list[Grids] = [_ball(ob.start, ob.radius), _ball(ob.end, ob.radius)]
        if length > 0:
            across = rotation_to(axis)[:, :2].T
            a, t = np.meshgrid(np.linspace(0, 2 * np.pi, _N), np.linspace(0, 1, 2))
            grid = ob.start + t[..., None] * axis + ob.radius * (np.cos(a)[..., None] * across[0] + np.sin(a)[..., None] * across[1])
            out.append((grid[..., 0], grid[..., 1], grid[..., 2]))
        return out
    if isinstance(ob, Box):
        faces: list[Grids] = []
        half = ob.size / 2
        s = np.linspace(-1, 1, 2)
        for k in range(3):
            i, j = [c for c in range(3) if c != k]
            a, b = np.meshgrid(s * half[i], s * half[j])
            for sign in (-1.0, 1.0):
                local = np.zeros(a.shape + (3,))
                local[..., i], local[..., j], local[..., k] = a, b, sign * half[k]
                world = ob.center + local @ ob.rotation  # rows of rotation: the box's axes
                faces.append((world[..., 0], world[..., 1], world[..., 2]))
        return faces
    if isinstance(ob, HalfSpace):
        across = rotation_to(ob.normal)[:, :2].T
        a, b = np.meshgrid(np.linspace(-size / 2, size / 2, 2), np.linspace(-size / 2, size / 2, 2))
        grid = ob.point + a[..., None] * across[0] + b[..., None] * across[1]
        return [(grid[..., 0], grid[..., 1], grid[..., 2])]
    raise TypeError(f"not an obstacle: {ob!r}")


def obstacle_colours(robot: Robot, configuration: Any, scene: Scene, margin: float = 0.0) -> list[str]:
    """Each obstacle's colour: HIT_COLOUR where the body comes closer than ``margin``."""
    return [HIT_COLOUR if clearance(robot, configuration, [ob]).distance < margin else CLEAR_COLOUR for ob in scene.obstacles]


def plot_among(robot: Robot, result: SolveResult, position: npt.ArrayLike, direction: npt.ArrayLike | None, scene: Scene,
               path: str | os.PathLike[str], *, margin: float = 0.0) -> None:
    """Write a .png or .svg of a solution among obstacles: the robot, the target, every obstacle
    (red where the body touches it) and the point of least clearance."""
    from ._files import _figure

    scene = scene.in_units(robot.units)
    fig = _figure(9.0, 8.0)
    ax = fig.add_subplot(projection="3d")
    pts = draw_robot(ax, robot, result.configuration, frames=False, virtual=False, label="solution")
    draw_target(ax, position, direction, length=0.12 * robot.reach)
    for ob, colour in zip(scene.obstacles, obstacle_colours(robot, result.configuration, scene, margin)):
        for x, y, z in surfaces(ob, 2.0 * robot.reach):
            ax.plot_surface(x, y, z, color=colour, alpha=0.35, linewidth=0, shade=True)
    least = clearance(robot, result.configuration, scene)
    if least.segment is not None and least.s is not None:
        q = point_at(result.configuration, least.segment, least.s)
        ax.scatter([q[0]], [q[1]], [q[2]], color="black", marker="x", s=60, label=f"least clearance {least.distance:.3g} {robot.units}")
    allp = np.vstack([p for _, p in pts] + [np.asarray(position, dtype=float)[None]])
    equal_axes(ax, np.vstack([allp, allp.min(axis=0) - 0.2 * robot.reach, allp.max(axis=0) + 0.2 * robot.reach]), robot.units)
    ax.set_title(result_title(robot, result), fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
