"""Workspace maps: where a robot reaches, and from how many directions, by IK queries at voxel
centres (not by binning forward-kinematics samples, which thin out at the boundary).

The grid is a cube of voxels around the robot's base, as wide as twice its reach. A centre
farther from the base than the reach is provably unreachable and is not queried. Every
other centre is queried by position alone (``reachable``), and a reachable one in each of
``directions`` tip directions spread evenly over the sphere (``dexterity``: the fraction
solved). Every query is a ``solve_batch`` row, verified by forward kinematics, with the
iteration bound ``max_iter``: "solvable" means solved within it.

Among obstacles (``scene``), solvable also means with the body clear of them by ``margin``: a
centre inside an obstacle (the tip is part of the body) is answered at once; a batch solution
that clears the scene is kept; the others are solved again one by one, here (not on a cluster):
``solve_batch(..., obstacles=scene)``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._batch import solve_batch
from ._errors import InputError
from ._io import robot_from_dict
from ._model import Robot, SegmentType
from ._scene import Scene, as_scene

__all__ = ["WorkspaceMap", "workspace", "sphere_directions", "WORKSPACE_MAX_ITER"]

#: The iteration bound of a workspace query: success on random reachable targets is 0.9999 at
#: 20 (README), and an unprovable "no" costs its whole budget.
WORKSPACE_MAX_ITER = 50

#: Queries solved per batch (and per progress report).
_BATCH = 65536


def sphere_directions(count: int) -> np.ndarray:
    """``count`` unit vectors spread evenly over the sphere (a Fibonacci lattice), (count, 3)."""
    if not isinstance(count, int) or isinstance(count, bool) or count < 1:
        raise InputError(f"directions must be a positive integer, got {count!r}", location="directions")
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    phi = math.pi * (1.0 + math.sqrt(5.0)) * k
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


@dataclass(frozen=True, eq=False)
class WorkspaceMap:
    """A voxel map of a robot's workspace.

    Attributes:
        robot: The robot.
        voxel: Edge of a voxel, robot units.
        origin: Centre of voxel (0, 0, 0) in world coordinates, shape (3,).
        reachable: (nx, ny, nz) bool: the voxel's centre is reachable (by position).
        dexterity: (nx, ny, nz) float in [0, 1]: the fraction of ``directions`` in which the
            tip reaches the centre.
        directions: (D, 3) the tested tip directions.
        max_iter: The iteration bound of every query.
    """

    robot: Robot
    voxel: float
    origin: np.ndarray
    reachable: np.ndarray
    dexterity: np.ndarray
    directions: np.ndarray
    max_iter: int

    @property
    def shape(self) -> tuple[int, int, int]:
        nx, ny, nz = self.reachable.shape
        return int(nx), int(ny), int(nz)

    def centers(self) -> np.ndarray:
        """(nx, ny, nz, 3) the voxel centres in world coordinates."""
        return _centers(self.origin, self.voxel, self.shape)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the map as .npz, with the robot, the voxel size and the units inside."""
        np.savez_compressed(path, reachable=self.reachable, dexterity=self.dexterity, directions=self.directions,
                            origin=self.origin, voxel=self.voxel, max_iter=self.max_iter, units=self.robot.units,
                            robot=json.dumps(_robot_dict(self.robot)))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "WorkspaceMap":
        """Read a map written by :meth:`save`."""
        try:
            with np.load(path, allow_pickle=False) as data:
                fields = {k: data[k] for k in ("reachable", "dexterity", "directions", "origin", "voxel", "max_iter", "robot")}
        except (OSError, ValueError, KeyError) as exc:
            raise InputError(f"not a workspace map: {exc}", source=str(path)) from None
        robot = robot_from_dict(json.loads(str(fields["robot"])), source=str(path))
        return cls(robot, float(fields["voxel"]), fields["origin"], fields["reachable"], fields["dexterity"], fields["directions"],
                   int(fields["max_iter"]))


def _robot_dict(robot: Robot) -> dict[str, Any]:
    """The robot as its file's contents (robot_from_dict reads it back)."""
    segments = []
    for seg in robot.segments:
        item: dict[str, Any] = {"type": seg.type.value,
                                "length": seg.length_min if seg.fixed_length else [seg.length_min, seg.length_max]}
        if seg.type is SegmentType.CONTINUUM:
            item["max_bend_deg"] = seg.max_bend_deg
        if seg.tendons is not None:
            item["tendons"] = {"angles_deg": list(seg.tendons.angles_deg), "radius": seg.tendons.radius, "routing": seg.tendons.routing}
        if seg.radius:
            item["radius"] = seg.radius
        segments.append(item)
    return {"name": robot.name, "units": robot.units, "base_position": list(robot.base_position),
            "base_rotation": [list(r) for r in robot.base_rotation], "segments": segments}


def _centers(origin: np.ndarray, voxel: float, shape: tuple[int, int, int]) -> np.ndarray:
    axes = [origin[i] + voxel * np.arange(shape[i]) for i in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


def workspace(
    robot: Robot,
    *,
    voxel: float,
    directions: int = 64,
    max_iter: int = WORKSPACE_MAX_ITER,
    client: Any = None,
    progress: Callable[[int, int], None] | None = None,
    scene: Scene | None = None,
    margin: float = 0.0,
) -> WorkspaceMap:
    """The workspace map of ``robot`` at voxel edge ``voxel`` (robot units), with ``directions``
    tested tip directions per reachable voxel (see the module docstring).

    ``client``: a ``distributed.Client`` to solve the queries on (as ``solve_batch``);
    ``progress(done, total)`` is called after every batch of queries. ``scene``: obstacles the
    body must clear by ``margin`` (robot units) for a query to count (module docstring).
    """
    if not isinstance(voxel, (int, float)) or isinstance(voxel, bool) or not (math.isfinite(voxel) and voxel > 0):
        raise InputError(f"voxel must be a positive number, got {voxel!r}", location="voxel")
    dirs = sphere_directions(directions)
    among = None if scene is None else as_scene(scene, robot.units)
    reach = robot.reach
    n = max(1, math.ceil(2.0 * reach / voxel))
    if n > 1024:
        raise InputError(f"voxel {voxel:g} makes {n} voxels a side (at most 1024): use a larger one", location="voxel")
    base = np.asarray(robot.base_position, dtype=float)
    origin = base - 0.5 * voxel * (n - 1)
    centers = _centers(origin, voxel, (n, n, n)).reshape(-1, 3)
    near = np.flatnonzero(np.linalg.norm(centers - base, axis=1) <= reach)  # the rest is beyond reach
    if among is not None and among.obstacles:  # a centre the tip's body cannot be at
        inside = np.min([ob.distance(centers[near]) for ob in among.obstacles], axis=0) - robot.segments[-1].radius < margin
        near = near[~inside]
    total = near.size * (1 + dirs.shape[0])
    done = [0]

    def solved(P: np.ndarray, Z: np.ndarray | None) -> np.ndarray:
        ok = np.zeros(P.shape[0], dtype=bool)
        for i in range(0, P.shape[0], _BATCH):
            z = None if Z is None else Z[i : i + _BATCH]
            ok[i : i + _BATCH] = solve_batch(robot, P[i : i + _BATCH], z, max_iter=max_iter, client=client, obstacles=among,
                                             margin=margin).converged
            done[0] += min(_BATCH, P.shape[0] - i)
            if progress is not None:
                progress(done[0], total)
        return ok

    reachable = np.zeros(centers.shape[0], dtype=bool)
    reachable[near] = solved(centers[near], None)
    hit = np.flatnonzero(reachable)
    done[0] += (near.size - hit.size) * dirs.shape[0]  # not reachable by position: no direction either
    P = np.repeat(centers[hit], dirs.shape[0], axis=0)
    Z = np.tile(dirs, (hit.size, 1))
    dexterity = np.zeros(centers.shape[0])
    dexterity[hit] = solved(P, Z).reshape(hit.size, dirs.shape[0]).mean(axis=1)
    if progress is not None:
        progress(total, total)
    return WorkspaceMap(robot, float(voxel), origin, reachable.reshape(n, n, n), dexterity.reshape(n, n, n), dirs, int(max_iter))

