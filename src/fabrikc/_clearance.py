"""Clearance: how far the robot's body stays from the obstacles of a scene.

The body of segment i is its backbone (an arc of constant curvature, or a straight line) swept
by a ball of radius ``Segment.radius``. Its clearance to an obstacle is the minimum over the
backbone of the obstacle's signed distance minus that radius; the robot's clearance is the
minimum over every segment and obstacle. Nothing is sampled:

* to a sphere, the distance from its centre to the arc in closed form (the nearest point of
  the arc's circle, clamped to the arc's angle range, else an end point), compiled
  (``_core.clearance``);
* to any other obstacle, a certified minimisation: along the backbone, parametrised by arc
  length, the signed distance is 1-Lipschitz, so an interval [a, b] with values f(a), f(b)
  holds no value below (f(a) + f(b) - (b - a)) / 2; intervals that could hold the minimum are
  split until none can beat the best value found by more than ``TOL`` (relative to the
  robot's length), in a bounded number of rounds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._compiled import arrays_of, kernel_input
from ._core.clearance import many_clearances, sphere_clearance
from ._model import Configuration, Robot, SegmentType
from ._scene import Obstacle, Scene, Sphere, as_scene

__all__ = ["Clearance", "clearance", "spheres_clearance", "clearance_rows", "point_at", "TOL"]

#: Certified accuracy of a clearance, relative to the robot's longest reach (sum of the
#: segments' maximum lengths).
TOL = 1e-10

_ROUNDS = 64  # a bound on the refinement (each round shrinks the intervals fourfold)
_KEEP = 64  # intervals kept per round (the flat cases, a backbone at constant distance)


@dataclass(frozen=True, slots=True)
class Clearance:
    """The body's least clearance to a scene and where it occurs.

    Attributes:
        distance: min over the body of (signed distance to an obstacle − body radius), robot
            units; negative is a collision (the depth), ``inf`` for a scene with no obstacles.
        segment: The segment where it occurs (None without obstacles).
        s: Arc length from that segment's base, robot units.
        obstacle: Index of the obstacle in the scene.
    """

    distance: float
    segment: int | None
    s: float | None
    obstacle: int | None

    @classmethod
    def of_row(cls, row: np.ndarray) -> "Clearance":
        """The Clearance of a row (distance, segment, s, obstacle) as :meth:`as_row` writes it."""
        d, seg, s, ob = (float(v) for v in row)
        if seg < 0:
            return cls(d, None, None, None)
        return cls(d, int(seg), s, int(ob))

    def as_row(self) -> tuple[float, float, float, float]:
        """(distance, segment, s, obstacle) as BatchResult.clearance holds it (-1 for none)."""
        return (self.distance, -1 if self.segment is None else self.segment, 0.0 if self.s is None else self.s,
                -1 if self.obstacle is None else self.obstacle)

    def to_dict(self) -> dict[str, Any]:
        """The JSON ``"clearance"`` object (``distance`` null for a scene with no obstacles)."""
        finite = math.isfinite(self.distance)
        return {"distance": self.distance if finite else None, "segment": self.segment, "s": self.s, "obstacle": self.obstacle}


@dataclass(frozen=True, slots=True)
class _Piece:
    """One segment's backbone in world coordinates: base ``origin`` (3,), ``end`` (3,), tangent
    at the base ``tangent`` (3,), unit bending direction ``bend`` (3,), bend ``theta`` (rad),
    ``length``."""

    origin: np.ndarray
    end: np.ndarray
    tangent: np.ndarray
    bend: np.ndarray
    theta: float
    length: float

    def points(self, s: np.ndarray) -> np.ndarray:
        """Backbone points at arc lengths s (k,) from the base, shape (k, 3) (eq. (1) along the arc)."""
        x = self.theta * s / self.length if self.length > 0 else np.zeros_like(s)
        along = s * np.sinc(x / np.pi)  # sin(κs)/κ, NaN-safe at κ = 0
        across = s * np.sin(x / 2) * np.sinc(x / (2 * np.pi))  # (1 - cos κs)/κ
        return np.asarray(self.origin + along[:, None] * self.tangent + across[:, None] * self.bend)


def _pieces(configuration: Configuration) -> list[_Piece]:
    from ._solver import forward

    frames = forward(configuration.robot, configuration).frames
    pieces = []
    for i, seg in enumerate(configuration.robot.segments):
        origin, tangent = frames[i, :3, 3], frames[i, :3, 2]
        chord = frames[i + 1, :3, 3] - origin
        across = chord - (chord @ tangent) * tangent
        size = float(np.linalg.norm(across))
        theta = float(configuration.theta[i]) if seg.type is SegmentType.CONTINUUM else 0.0
        bend = across / size if size > 0.0 and theta > 0.0 else frames[i, :3, 0]
        pieces.append(_Piece(origin, frames[i + 1, :3, 3], tangent, bend, theta, float(configuration.length[i])))
    return pieces


def point_at(configuration: Configuration, segment: int, s: float) -> np.ndarray:
    """The backbone point (3,) at arc length ``s`` along ``segment`` (where a Clearance occurs)."""
    return np.asarray(_pieces(configuration)[segment].points(np.array([float(s)]))[0])


def _certified_min(piece: _Piece, obstacle: Obstacle, tol: float) -> tuple[float, float]:
    """(min over the backbone of the obstacle's signed distance, arc length where it occurs),
    to within ``tol``, by the 1-Lipschitz bound (module docstring)."""
    s = np.linspace(0.0, piece.length, 33)
    v = obstacle.distance(piece.points(s))
    k = int(np.argmin(v))
    best, best_s = float(v[k]), float(s[k])
    left, right, vl, vr = s[:-1], s[1:], v[:-1], v[1:]
    for _ in range(_ROUNDS):
        bound = (vl + vr - (right - left)) / 2.0
        open_ = bound < best - tol
        if not open_.any():
            break
        idx = np.flatnonzero(open_)
        idx = idx[np.argsort(bound[idx])[:_KEEP]]
        grid = left[idx, None] + (right[idx] - left[idx])[:, None] * np.linspace(0.0, 1.0, 5)
        vals = np.empty_like(grid)
        vals[:, 0], vals[:, -1] = vl[idx], vr[idx]
        vals[:, 1:-1] = obstacle.distance(piece.points(grid[:, 1:-1].ravel())).reshape(len(idx), 3)
        k = int(np.argmin(vals))
        if vals.flat[k] < best:
            best, best_s = float(vals.flat[k]), float(grid.flat[k])
        left, right = grid[:, :-1].ravel(), grid[:, 1:].ravel()
        vl, vr = vals[:, :-1].ravel(), vals[:, 1:].ravel()
    return best, best_s


def clearance(robot: Robot, configuration: Configuration, scene: Scene | Sequence[Obstacle]) -> Clearance:
    """The least clearance of the robot's body in ``configuration`` to the scene's obstacles.

    ``scene``: a :class:`Scene` (in any units: converted to the robot's) or a list of
    obstacles in robot units. Exact for spheres, certified to ``TOL`` × the robot's reach for
    the other obstacles (module docstring).
    """
    if configuration.robot is not robot:
        configuration = Configuration(robot, configuration.theta, configuration.delta, configuration.length)
    scene = as_scene(scene, robot.units)
    best = Clearance(math.inf, None, None, None)
    if not scene.obstacles:
        return best
    spheres = scene.spheres()[0]
    if len(spheres):
        best = spheres_clearance(robot, configuration._rows, scene)
    if scene.only_spheres():
        return best  # spheres only: the search among obstacles asks this of every solution it finds
    tol = TOL * sum(seg.length_max for seg in robot.segments)
    others = [j for j, ob in enumerate(scene.obstacles) if not isinstance(ob, Sphere)]
    for i, (piece, seg) in enumerate(zip(_pieces(configuration), robot.segments)):
        for j in others:
            dj, sj = _certified_min(piece, scene.obstacles[j], tol)
            if dj - seg.radius < best.distance:
                best = Clearance(dj - seg.radius, i, sj, j)
    return best


def spheres_clearance(robot: Robot, rows: np.ndarray, scene: Scene) -> Clearance:
    """:func:`clearance` to the spheres of a scene in the robot's units (it has one at least),
    of a configuration's rows (n, 3), read-only (a Configuration's, or a result's): the search
    among obstacles asks this of every solution it finds."""
    spheres, packed = scene.spheres()
    arrays = arrays_of(robot)
    out = np.empty(4)
    sphere_clearance(arrays.table, arrays.base, kernel_input(rows), arrays.body, packed, out)
    distance, segment, s, j = out.tolist()
    return Clearance(distance, int(segment), s, int(spheres[int(j)]))


def clearance_rows(robot: Robot, cfgs: np.ndarray, scene: Scene) -> np.ndarray:
    """:func:`clearance` of many configurations (N, n, 3) as rows (N, 4) [distance, segment, s,
    obstacle] (segment and obstacle -1, distance inf, for a scene without obstacles)."""
    out = np.empty((cfgs.shape[0], 4))
    spheres, packed = scene.spheres()
    if scene.only_spheres() and len(spheres):
        arrays = arrays_of(robot)
        many_clearances(arrays.table, arrays.base, kernel_input(cfgs), arrays.body, packed, out)
        out[:, 3] = spheres[out[:, 3].astype(np.int64)]
        return out
    for k in range(cfgs.shape[0]):
        out[k] = clearance(robot, Configuration._trusted(robot, np.ascontiguousarray(cfgs[k])), scene).as_row()
    return out
