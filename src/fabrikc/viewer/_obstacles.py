"""A scene's obstacles in the viser view, each under a gizmo that drags it, coloured by its own
clearance to the body, and the body's point of least clearance marked."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._clearance import clearance, point_at
from .._model import Configuration
from .._scene import Box, Capsule, HalfSpace, Scene, Sphere
from ..plotting import rotation_to
from ._scene import SceneFrame, wxyz_of

__all__ = ["ObstacleDrawing"]

_CLEAR, _NEAR, _HIT = (150, 150, 150), (240, 160, 40), (215, 40, 40)


def _anchor(ob: Any) -> np.ndarray:
    """The point an obstacle is dragged by (its centre, a capsule's midpoint, a plane's point)."""
    if isinstance(ob, Capsule):
        return np.asarray((ob.start + ob.end) / 2)
    return np.asarray(ob.point if isinstance(ob, HalfSpace) else ob.center)


def _moved(ob: Any, by: np.ndarray) -> Any:
    """The obstacle translated by ``by`` (3,), robot units."""
    if isinstance(ob, Sphere):
        return Sphere(ob.center + by, ob.radius)
    if isinstance(ob, Box):
        return Box(ob.center + by, ob.size, ob.rotation)
    if isinstance(ob, Capsule):
        return Capsule(ob.start + by, ob.end + by, ob.radius)
    return HalfSpace(ob.point + by, ob.normal)


class ObstacleDrawing:
    """The scene nodes of the obstacles (in the robot's units), each under a gizmo that drags
    it (translation), recoloured by :meth:`update`."""

    def __init__(self, api: Any, scene: Scene, frame: SceneFrame, margin: float) -> None:
        self.scene, self.frame, self.margin = scene, frame, margin
        self._original = scene
        self.controls = [api.add_transform_controls(f"/obstacles/{j}", scale=0.08, disable_rotations=True,
                                                    position=tuple(frame.to_scene(_anchor(ob))))
                         for j, ob in enumerate(scene.obstacles)]
        self.handles: list[list[Any]] = [self._add(api, f"/obstacles/{j}", ob) for j, ob in enumerate(scene.obstacles)]
        self.marker = api.add_icosphere("/least_clearance", radius=0.012, color=_HIT)

    def dragged(self) -> Scene:
        """The scene with every obstacle where its gizmo has been dragged to (and kept as ``scene``)."""
        obstacles = []
        for ob, control in zip(self._original.obstacles, self.controls):
            by = self.frame.to_world(control.position) - _anchor(ob)
            obstacles.append(_moved(ob, by) if np.any(by != 0.0) else ob)
        self.scene = Scene(tuple(obstacles), self._original.units)
        return self.scene

    def _add(self, api: Any, name: str, ob: Any) -> list[Any]:
        k = self.frame.scale
        anchor = _anchor(ob)

        def at(p: Any) -> tuple[float, ...]:  # relative to the obstacle's gizmo
            return tuple((np.asarray(p, dtype=float) - anchor) * k)

        if isinstance(ob, Sphere):
            return [api.add_icosphere(f"{name}/shape", radius=ob.radius * k, color=_CLEAR, position=at(ob.center), opacity=0.6)]
        if isinstance(ob, Box):
            return [api.add_box(f"{name}/shape", color=_CLEAR, dimensions=tuple(ob.size * k), wxyz=tuple(wxyz_of(ob.rotation.T)),
                                position=at(ob.center), opacity=0.6)]
        if isinstance(ob, Capsule):
            axis = ob.end - ob.start
            length = float(np.linalg.norm(axis))
            parts = [api.add_icosphere(f"{name}/{end}", radius=ob.radius * k, color=_CLEAR, position=at(p), opacity=0.6)
                     for end, p in (("start", ob.start), ("end", ob.end))]
            if length > 0.0:
                parts.append(api.add_cylinder(f"{name}/body", radius=ob.radius * k, height=length * k, color=_CLEAR,
                                              wxyz=tuple(wxyz_of(rotation_to(axis))), position=at(anchor), opacity=0.6))
            return parts
        if isinstance(ob, HalfSpace):  # a thin slab of the plane, two reaches wide, on the blocked side
            rot = rotation_to(ob.normal)
            return [api.add_box(f"{name}/shape", color=_CLEAR, dimensions=(2.0, 2.0, 0.01), wxyz=tuple(wxyz_of(rot)),
                                position=tuple(-0.005 * ob.normal), opacity=0.35)]
        raise TypeError(f"not an obstacle: {ob!r}")

    def update(self, configuration: Configuration) -> Any:
        """Recolour every obstacle by its clearance to the body and mark the least; returns it."""
        robot = configuration.robot
        for ob, parts in zip(self.scene.obstacles, self.handles):
            d = clearance(robot, configuration, [ob]).distance
            colour = _HIT if d < self.margin else _NEAR if d < self.margin + 0.05 * robot.reach else _CLEAR
            for part in parts:
                part.color = colour
        least = clearance(robot, configuration, self.scene)
        if least.segment is not None and least.s is not None:
            self.marker.position = tuple(self.frame.to_scene(point_at(configuration, least.segment, least.s)))
        return least
