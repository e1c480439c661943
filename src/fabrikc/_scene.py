"""Scenes: the obstacles around a robot (frozen, validated value types) and their file reader.

Pure data, as the robot model. Every obstacle answers one question, its signed distance from
points (negative inside), which is 1-Lipschitz in the point: the clearance computation
(``_clearance``) relies on that and on nothing else of an obstacle's shape.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Union

import numpy as np

from ._errors import InputError
from ._io import read_toml
from ._keys import check_keys
from ._model import MM_PER_UNIT, UNITS

__all__ = ["Sphere", "Capsule", "HalfSpace", "Box", "Obstacle", "Scene", "ObstacleType", "load_scene", "scene_from_dict"]

#: The ``type`` of an ``[[obstacles]]`` table.
ObstacleType = Literal["sphere", "capsule", "halfspace", "box"]


def _vector(value: Any, field: str) -> np.ndarray:
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"must be [x, y, z], got {value!r}", location=field) from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InputError(f"must be three finite numbers [x, y, z], got {value!r}", location=field)
    v.setflags(write=False)
    return v


def _length(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value):
        raise InputError(f"must be a finite number, got {value!r}", location=field)
    if value < 0:
        raise InputError(f"must be >= 0, got {value!r}", location=field)
    return float(value)


@dataclass(frozen=True, slots=True)
class Sphere:
    """A ball: ``center`` (3,), ``radius`` (robot units, >= 0)."""

    center: np.ndarray
    radius: float
    type: ObstacleType = "sphere"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vector(self.center, "center"))
        object.__setattr__(self, "radius", _length(self.radius, "radius"))

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance of points (..., 3) to the surface (negative inside), shape (...)."""
        return np.asarray(np.linalg.norm(points - self.center, axis=-1) - self.radius)

    def scaled(self, k: float) -> Sphere:
        return Sphere(self.center * k, self.radius * k)


@dataclass(frozen=True, slots=True)
class Capsule:
    """A cylinder with round ends: the points within ``radius`` of the segment ``start``-``end``."""

    start: np.ndarray
    end: np.ndarray
    radius: float
    type: ObstacleType = "capsule"

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _vector(self.start, "start"))
        object.__setattr__(self, "end", _vector(self.end, "end"))
        object.__setattr__(self, "radius", _length(self.radius, "radius"))

    def distance(self, points: np.ndarray) -> np.ndarray:
        axis = self.end - self.start
        span = float(axis @ axis)
        rel = points - self.start
        t = np.clip(rel @ axis / span, 0.0, 1.0) if span > 0.0 else np.zeros(rel.shape[:-1])
        return np.asarray(np.linalg.norm(rel - t[..., None] * axis, axis=-1) - self.radius)

    def scaled(self, k: float) -> Capsule:
        return Capsule(self.start * k, self.end * k, self.radius * k)


@dataclass(frozen=True, slots=True)
class HalfSpace:
    """The blocked side of a plane through ``point``; the free side is where ``normal`` points."""

    point: np.ndarray
    normal: np.ndarray
    type: ObstacleType = "halfspace"

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", _vector(self.point, "point"))
        normal = _vector(self.normal, "normal")
        size = float(np.linalg.norm(normal))
        if size == 0.0:
            raise InputError("must not be the zero vector", location="normal")
        unit = normal / size
        unit.setflags(write=False)
        object.__setattr__(self, "normal", unit)

    def distance(self, points: np.ndarray) -> np.ndarray:
        return np.asarray((points - self.point) @ self.normal)

    def scaled(self, k: float) -> HalfSpace:
        return HalfSpace(self.point * k, self.normal)


@dataclass(frozen=True, slots=True)
class Box:
    """A box: ``center`` (3,), edge lengths ``size`` (3,), ``rotation`` (3, 3) whose rows are
    the box's axes in world coordinates (default: aligned with the world axes)."""

    center: np.ndarray
    size: np.ndarray
    rotation: np.ndarray = None  # type: ignore[assignment]  # None means the identity
    type: ObstacleType = "box"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vector(self.center, "center"))
        size = _vector(self.size, "size")
        if np.any(size < 0):
            raise InputError(f"edge lengths must be >= 0, got {size.tolist()}", location="size")
        object.__setattr__(self, "size", size)
        rot = np.eye(3) if self.rotation is None else np.array(self.rotation, dtype=float)
        if rot.shape != (3, 3) or not np.all(np.isfinite(rot)):
            raise InputError("must be three rows of three numbers", location="rotation")
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
            raise InputError("must be a rotation (orthonormal rows, determinant +1)", location="rotation")
        rot.setflags(write=False)
        object.__setattr__(self, "rotation", rot)

    def distance(self, points: np.ndarray) -> np.ndarray:
        q = np.abs((points - self.center) @ self.rotation.T) - self.size / 2.0
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        return np.asarray(outside + np.minimum(q.max(axis=-1), 0.0))

    def scaled(self, k: float) -> Box:
        return Box(self.center * k, self.size * k, self.rotation)


Obstacle = Union[Sphere, Capsule, HalfSpace, Box]

_FIELDS: dict[str, tuple[type, tuple[str, ...], tuple[str, ...]]] = {
    # type: (class, required keys, optional keys)
    "sphere": (Sphere, ("center", "radius"), ()),
    "capsule": (Capsule, ("start", "end", "radius"), ()),
    "halfspace": (HalfSpace, ("point", "normal"), ()),
    "box": (Box, ("center", "size"), ("rotation",)),
}


@dataclass(frozen=True, slots=True)
class Scene:
    """The obstacles around a robot, in ``units`` (one of the robot units)."""

    obstacles: tuple[Obstacle, ...]
    units: str = "mm"
    # the spheres packed for the compiled clearance: indices (m,), rows [x, y, z, radius] (m, 4)
    _spheres: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.units not in UNITS:
            raise InputError(f"unknown units {self.units!r} (one of {', '.join(UNITS)})", location="units")
        obstacles = tuple(self.obstacles)
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, (Sphere, Capsule, HalfSpace, Box)):
                raise InputError(f"not an obstacle: {ob!r}", location=f"obstacles[{i}]")
        object.__setattr__(self, "obstacles", obstacles)
        index = np.array([i for i, ob in enumerate(obstacles) if isinstance(ob, Sphere)], dtype=np.int64)
        packed = np.array([[*obstacles[i].center, obstacles[i].radius] for i in index], dtype=float).reshape(-1, 4)
        packed.setflags(write=False)
        object.__setattr__(self, "_spheres", (index, packed))

    def spheres(self) -> tuple[np.ndarray, np.ndarray]:
        """The spheres' indices in ``obstacles`` (m,) and rows [x, y, z, radius] (m, 4)."""
        return self._spheres

    def only_spheres(self) -> bool:
        """Whether every obstacle is a sphere (true of a scene without obstacles): the compiled
        clearance then covers the whole scene."""
        return len(self._spheres[0]) == len(self.obstacles)

    def __len__(self) -> int:
        return len(self.obstacles)

    def in_units(self, units: str) -> Scene:
        """The same scene in other units (a scene in m around a robot in mm)."""
        if units == self.units:
            return self
        k = MM_PER_UNIT[self.units] / MM_PER_UNIT[units]
        return Scene(tuple(ob.scaled(k) for ob in self.obstacles), units)


def scene_from_dict(data: dict[str, Any], *, source: str | None = None) -> Scene:
    """A scene from the parsed contents of a scene file."""
    check_keys(data, ("units", "obstacles", "name"), None, InputError, source)
    items = data.get("obstacles", [])
    if not isinstance(items, list):
        raise InputError("must be an array of tables ([[obstacles]])", source=source, location="obstacles")
    obstacles = [_obstacle(item, f"obstacles[{i}]", source) for i, item in enumerate(items)]
    try:
        return Scene(tuple(obstacles), data.get("units", "mm"))
    except InputError as exc:
        raise InputError(exc.reason, source=source, location=exc.location) from None


def _obstacle(item: Any, where: str, source: str | None) -> Obstacle:
    if not isinstance(item, dict):
        raise InputError("must be a table", source=source, location=where)
    kind = item.get("type")
    if kind not in _FIELDS:
        known = ", ".join(_FIELDS)
        what = "missing type" if kind is None else f"unknown obstacle type {kind!r}"
        raise InputError(f"{what} (one of {known})", source=source, location=f"{where}.type")
    cls, required, optional = _FIELDS[kind]
    check_keys(item, ("type", *required, *optional), where, InputError, source)
    for key in required:
        if key not in item:
            raise InputError(f"missing {key}", source=source, location=f"{where}.{key}")
    try:
        return cls(**{key: item[key] for key in (*required, *optional) if key in item})  # type: ignore[no-any-return]
    except InputError as exc:
        raise InputError(exc.reason, source=source, location=f"{where}.{exc.location}") from None


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Read a scene file (TOML: ``units`` and ``[[obstacles]]`` tables); ``-`` reads standard input."""
    return scene_from_dict(read_toml(path, "scene file", InputError), source=str(path))


def as_scene(obstacles: Scene | Sequence[Obstacle], units: str) -> Scene:
    """A scene in ``units`` from a Scene or a sequence of obstacles (taken to be in ``units``)."""
    scene = obstacles if isinstance(obstacles, Scene) else Scene(tuple(obstacles), units)
    return scene.in_units(units)
