"""Following a path: every waypoint solved from the previous solution, as a control loop does.

The waypoints are solved in order in one compiled loop (``_core.rows.solve_chain``); each
starts from the last converged solution before it. With the look-ahead (``_replan``), the
stretch before a large step is then solved again from blends of two branches. The change
between consecutive solutions is measured in range-normalized bend-vector coordinates
(:func:`step_sizes`), and a change larger than ``max_step`` is reported as a jump: the
solution branch the robot was on ended there, and following the path means a sudden change
of shape.
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ._actuation import actuation
from ._orientation import row_target
from ._batch import batch_arrays, cleared_arrays, target_rows
from ._compiled import arrays_of
from ._core._jit import compile_notice
from ._core.rows import solve_chain
from ._core.layout import N_INFO, Param, TargetKind, pack_params
from ._errors import InputError
from ._model import Robot
from ._options import DEFAULT_MAX_ITER, Method, check_options
from ._results import BatchResult
from ._scene import Obstacle, Scene, as_scene
from ._avoid import DEFAULT_SEEDS
from ._solver import initial_array, target_kind
from ._steps import bend_coordinates, step_sizes
from ._branches import Tracked
from ._replan import replan

__all__ = ["bend_coordinates", "PathResult", "solve_path", "step_sizes", "DEFAULT_MAX_STEP"]

#: A waypoint whose solution moved by more than this (a tenth of every range) is a jump.
DEFAULT_MAX_STEP = 0.1


@dataclass(frozen=True, kw_only=True)  # its fields after BatchResult's defaulted ones
class PathResult(BatchResult):
    """The solutions of a path's waypoints (as :class:`BatchResult`, one row per waypoint) and:

    Attributes:
        step: (N,) the change from the previous solution (or the start), L∞ in bend-vector
            coordinates normalized by the ranges: θ (cos δ, sin δ) / max_bend of every
            continuum segment and every variable length / its range (:func:`step_sizes`).
        jump: (N,) bool, ``step > max_step``: the robot would have to change shape suddenly.
        max_step: The threshold of ``jump``.
        tendon_step: (N,) L∞ change of the tendon lengths, robot units; None without tendons.
    """

    step: np.ndarray
    jump: np.ndarray
    max_step: float
    tendon_step: np.ndarray | None


def solve_path(
    robot: Robot,
    positions: npt.ArrayLike,
    directions: npt.ArrayLike | None = None,
    *,
    initial: Any = None,
    max_step: float | None = None,
    tol: float | None = None,
    max_iter: int = DEFAULT_MAX_ITER,
    method: Method = "fabrikc",
    obstacles: Scene | Sequence[Obstacle] | None = None,
    margin: float = 0.0,
    seeds: int = DEFAULT_SEEDS,
    orientations: npt.ArrayLike | None = None,
    lookahead: bool = True,
) -> PathResult:
    """Solve the waypoints of a path in order, each from the last converged solution before it
    (then, with ``lookahead``, again where the solution had to change branch).

    With method ``"fabrikc"`` a waypoint goes to the nearest solution, its bends pulled
    towards straight in proportion to the target's motion so that they keep away from their
    limits (``_core.tracking``: a few Gauss–Newton steps that keep to the target; a waypoint
    that repeats the last leaves the robot as it is); a robot without self-motion (no more
    variables than the waypoint fixes, as case 2 with a direction) goes to damped least
    squares' nearest solution instead; and to the whole solver from the same start where
    these do not meet it. The other methods solve every waypoint by themselves.
    With ``lookahead`` (method ``"fabrikc"``, no obstacles), where the tracked solution moved
    many times more than the target (its branch ran into a limit), the path is planned again
    there: the change of branch is spread over the waypoints before it (``_replan``).

    Args:
        robot: The robot.
        positions: (N, 3) waypoint tip positions, robot units.
        directions: (N, 3) tip directions, or ``None`` for position-only waypoints.
        orientations: (N, 3, 3) rotation matrices or (N, 4) quaternions (w, x, y, z) of
            full-pose waypoints (as :func:`~fabrikc.solve_batch`'s; method ``"fabrikc"``).
        initial: The robot's configuration before the first waypoint (default: the first
            waypoint is solved from the default start, as by :func:`~fabrikc.solve`).
        max_step: The largest :func:`step_sizes` change that is not a jump (default
            :data:`DEFAULT_MAX_STEP`).
        tol, max_iter, method: As for :func:`~fabrikc.solve`, for every waypoint.
        lookahead: Plan the path again around its events (above); ``False``: every waypoint
            only from the previous solution, as a control loop that sees one waypoint at a
            time follows the path.
        obstacles, margin, seeds: As for :func:`~fabrikc.solve`: every waypoint is solved
            among the obstacles, from the last converged (clear) solution, one call each (with
            method ``"fabrikc"`` the tracker's solution is kept where it is clear by the
            margin); a waypoint whose solution from there collides is solved from the seed bank, and its
            step says how far the robot had to move (``jump``). ``clearance`` and
            ``in_collision`` as in :class:`BatchResult`.
    """
    arrays = arrays_of(robot)
    tol, max_iter, method, code = check_options(tol, max_iter, method, arrays.default_tol)
    limit = DEFAULT_MAX_STEP if max_step is None else float(max_step)
    if not limit > 0.0 or not np.isfinite(limit):
        raise InputError(f"max_step must be a positive number, got {max_step!r}", location="max_step")
    if orientations is not None and method != "fabrikc":
        raise InputError(f"orientation targets are solved by method 'fabrikc' only, got {method!r}")
    targets = target_rows(positions, directions, orientations)
    kind = target_kind(directions, orientations)
    start = initial_array(robot, initial)
    n = targets.shape[0]
    cfg = np.empty((n, robot.n_segments, 3))
    info = np.empty((n, N_INFO))
    params = pack_params(kind, tol, max_iter, code, False)  # from a solution's start: the tracker's
    if obstacles is not None:
        clear = _among(robot, targets, (kind, params if method == "fabrikc" else None), initial, (obstacles, margin, seeds),
                       {"tol": tol, "max_iter": max_iter, "method": method}, cfg, info)
        fields = cleared_arrays(cfg, info, tol, clear, margin)
    else:
        path = Tracked(targets, cfg, info, start, params)
        _tracked(robot, path, initial is None)
        if lookahead and method == "fabrikc":
            replan(robot, path)
        fields = batch_arrays(cfg, info, tol)
    step, jump, tendon_step = _changes(robot, cfg, _previous(cfg, fields["converged"], start, initial is not None), limit)
    return PathResult(robot=robot, method=method, has_direction=kind != TargetKind.POSITION.value, step=step, jump=jump, max_step=limit,
                      tendon_step=tendon_step, has_orientation=kind == TargetKind.POSE.value, **fields)


def _among(robot: Robot, targets: np.ndarray, kinds: tuple[int, np.ndarray | None], initial: Any, among: tuple[Any, float, int],
           options: dict[str, Any], cfg: np.ndarray, info: np.ndarray) -> np.ndarray:
    """The waypoints solved among obstacles one call each, from the last converged one (into
    cfg (N, n, 3) and info (N, N_INFO)); returns their clearance rows (N, 4). kinds: the
    TargetKind value and, for the path tracker, the packed params of its blind solve: the
    path as without obstacles is kept up to its first waypoint that is not solved clear by
    the margin (:func:`_blind_prefix`), and after it a waypoint whose tracked solution from
    the last one is clear keeps it."""
    from ._solver import solve

    obstacles, margin, seeds = among
    kind, tracked = kinds
    scene = as_scene(obstacles, robot.units)
    clear = np.empty((targets.shape[0], 4))
    start = initial
    first = 0
    if tracked is not None:
        first = _blind_prefix(robot, targets, initial, tracked, (scene, margin), (cfg, info, clear))
        start = cfg[first - 1].copy() if first else initial
    for k in range(first, targets.shape[0]):
        one = (cfg[k : k + 1], info[k : k + 1], clear[k : k + 1])
        if tracked is not None and start is not None and _blind_prefix(robot, targets[k : k + 1], start, tracked, (scene, margin), one):
            start = cfg[k].copy()  # the tracked solution from the last one is clear
            continue
        z, orientation = row_target(targets[k], kind)
        r = solve(robot, targets[k, :3], z, initial=start, obstacles=obstacles, margin=margin, seeds=seeds, orientation=orientation, **options)
        info[k] = r._out[:N_INFO]
        cfg[k] = r.configuration.as_array()
        clear[k] = r.clearance.as_row()
        if r.converged:
            start = r
    return clear


def _blind_prefix(robot: Robot, targets: np.ndarray, initial: Any, params: np.ndarray, among: tuple[Scene, float],
                  out: tuple[np.ndarray, np.ndarray, np.ndarray]) -> int:
    """The path solved as without obstacles (one chained call, as :func:`solve_path` does)
    from ``initial`` into out's configurations (N, n, 3), infos (N, N_INFO) and clearance rows
    (N, 4); returns how many waypoints from the first converge with the body clear by the
    margin (one waypoint: whether its tracked solution is clear)."""
    from ._clearance import clearance_rows

    scene, margin = among
    cfg, info, clear = out
    _tracked(robot, Tracked(targets, cfg, info, initial_array(robot, initial), params), initial is None)
    rows = clearance_rows(robot, cfg, scene)
    good = batch_arrays(cfg, info, float(params[Param.TOL]))["converged"] & (rows[:, 0] >= margin)
    first = len(good) if good.all() else int(np.argmin(good))
    clear[:first] = rows[:first]
    return first


def _changes(robot: Robot, cfg: np.ndarray, before: np.ndarray, limit: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Each waypoint's step from ``before`` (N, n, 3), its jump (step > limit) and, for a
    tendon robot, its tendon step (None otherwise), read-only."""
    step = step_sizes(robot, before, cfg)
    tendon_step = None
    if robot.has_tendons:
        tendon_step = np.abs(actuation(robot, cfg).tendons - actuation(robot, before).tendons).max(axis=-1, initial=0.0)
    jump = step > limit
    for arr in (step, jump, tendon_step):
        if arr is not None:
            arr.setflags(write=False)
    return step, jump, tendon_step


def _tracked(robot: Robot, path: Tracked, from_default: bool) -> None:
    """The path's waypoints in order by the compiled loop into path.cfg and path.info, each
    from the last converged solution, the first from path.start (or, ``from_default``, from
    the default start)."""
    if path.targets.shape[0]:
        params = path.params.copy()
        params[Param.DEFAULT_START] = 1.0 if from_default else 0.0
        with compile_notice("path solver"):
            solve_chain(arrays_of(robot).blob, path.targets, path.start, params, path.cfg, path.info)


def _previous(cfg: np.ndarray, converged: np.ndarray, start: np.ndarray, has_start: bool) -> np.ndarray:
    """The configuration each waypoint's step is measured from: the last converged solution
    before it (the one it started from, but where the look-ahead solved it again), else the
    start (a waypoint with neither compares with itself: no step)."""
    n = cfg.shape[0]
    last = np.maximum.accumulate(np.where(converged, np.arange(n), -1)) if n else np.zeros(0, dtype=np.int64)
    prev = np.concatenate([[-1], last[:-1]]).astype(np.int64) if n else last
    before = cfg[np.maximum(prev, 0)]
    none = prev < 0
    before[none] = start if has_start else cfg[none]
    out: np.ndarray = before
    return out
