"""A path's solution branches, as the look-ahead (``_replan``) tracks them: the path tracked
forwards or backwards from a solution over a run of its waypoints, smooth as long as every
waypoint converges with a step within a limit; and the solutions of one waypoint that the
tracked path did not take (``solve_all``'s), each tracked over an event to where it meets the
path again.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from ._compiled import arrays_of
from ._core.layout import MethodCode, N_INFO, Param, TargetKind
from ._core.rows import solve_chain, solve_rows
from ._errors import InputError
from ._model import Robot
from ._options import converged_rows
from ._solver import initial_array
from ._steps import step_sizes

__all__ = ["Tracked", "Branch", "path_steps", "converged", "chained", "later_branch", "tracked_ahead", "other_solutions", "resampled",
           "with_row", "nearest_params", "BRANCH_FACTOR", "BACK"]

#: A branch counts as smooth while its own steps stay within this many times the event
#: threshold (it too changes fastest next to the event).
BRANCH_FACTOR = 1.6
#: How far past an event a branch is tracked, waypoints, at most.
BACK = 512
#: An event that no plan of the two tracked branches mends (both run into limits): the
#: solutions of the waypoints RESAMPLE_BACK before it asked of ``solve_all`` (in turn: the
#: further gives a blend more room, the nearer is past where the tracked solution left a
#: family that goes on), and how many of those on other branches are tracked over the event
#: (at most BACK waypoints past it).
RESAMPLE_BACK = (32, 8)
RESAMPLE_SOLUTIONS = 32
RESAMPLE_TRIES = 8
#: Waypoints a third branch is tracked forwards at a time, looking for where it meets the path.
AHEAD = 64


class Tracked(NamedTuple):
    """A path as tracked: its checked target rows (N, TARGET_WIDTH), configurations (N, n, 3)
    and infos (N, N_INFO), written in place by ``_replan.replan``; the start before its first
    waypoint (n, 3); the tracker's params (N_PARAMS,), its start a solution's."""

    targets: np.ndarray
    cfg: np.ndarray
    info: np.ndarray
    start: np.ndarray
    params: np.ndarray


class Branch(NamedTuple):
    """The later branch as far back as it has been tracked: its first waypoint, the
    configurations (k, n, 3) and infos (k, N_INFO) of waypoints first..e-1, and whether it
    can go no further back (it stopped being smooth, or reached the path's second waypoint)."""

    first: int
    cfg: np.ndarray
    info: np.ndarray
    done: bool


def path_steps(robot: Robot, path: Tracked, lo: int = 0, cfg: np.ndarray | None = None) -> np.ndarray:
    """Each waypoint's step (``_steps.step_sizes``) from the one before, for ``cfg``: the
    path's configurations from waypoint ``lo`` on (by default all of them)."""
    cfg = path.cfg[lo:] if cfg is None else cfg
    before = np.concatenate([(path.start if lo == 0 else path.cfg[lo - 1])[None], cfg[:-1]])
    return step_sizes(robot, before, cfg)


def converged(path: Tracked) -> np.ndarray:
    return converged_rows(path.info, float(path.params[Param.TOL]))


def chained(robot: Robot, path: Tracked, rows_from: tuple[np.ndarray, np.ndarray], limit: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Target rows (k, TARGET_WIDTH) tracked in their order from ``start`` (``rows_from``) as the
    path was (``rows.solve_chain``): their configurations (k, n, 3), infos (k, N_INFO), and
    whether each converged with a step from the one before (from start) within ``limit``."""
    rows, start = np.ascontiguousarray(rows_from[0]), rows_from[1]
    cfg = np.empty((rows.shape[0], *path.cfg.shape[1:]))
    info = np.empty((rows.shape[0], N_INFO))
    solve_chain(arrays_of(robot).blob, rows, initial_array(robot, start, check_finite=False), path.params, cfg, info)
    chained = Tracked(rows, cfg, info, start, path.params)
    return cfg, info, converged(chained) & (path_steps(robot, chained) <= limit)


def later_branch(robot: Robot, path: Tracked, span: tuple[int, int], limit: float, branch: Branch | None) -> Branch | None:
    """The path tracked backwards from waypoint e's solution down to waypoint lo, or further
    back from where ``branch`` (the same, tracked less far) ends: smooth as long as every
    waypoint converges with a step (measured backwards) within ``limit``; None where it is not
    smooth even at e-1."""
    lo, e = span
    top, start = (e, path.cfg[e]) if branch is None else (branch.first, branch.cfg[0])
    if branch is not None and (branch.done or lo >= top):
        return branch
    cfg, info, smooth = chained(robot, path, (path.targets[lo:top][::-1], start), limit)
    count = int(np.argmin(smooth)) if not smooth.all() else smooth.shape[0]
    if branch is None and count == 0:
        return None
    done = count < smooth.shape[0] or lo <= 1
    new_cfg, new_info = cfg[:count][::-1], info[:count][::-1]
    if branch is not None:
        new_cfg, new_info = np.concatenate([new_cfg, branch.cfg]), np.concatenate([new_info, branch.info])
    return Branch(top - count, np.ascontiguousarray(new_cfg), np.ascontiguousarray(new_info), done)


def tracked_ahead(robot: Robot, path: Tracked, at: tuple[int, np.ndarray], bounds: tuple[int, float, float]) -> tuple[int, np.ndarray, np.ndarray] | None:
    """The path tracked forwards from waypoint k's solution ``start`` (``at``), AHEAD waypoints
    at a time, until it meets the tracked path (within the threshold) after waypoint b
    (``bounds``: b, the smooth steps' limit, the threshold): (e, the configurations (e-k-1, n, 3)
    and infos of waypoints k+1..e-1), or None if it stops being smooth (a step over the limit,
    or a waypoint not converged) first or does not meet it within BACK waypoints past b."""
    k, start = at
    b, limit, threshold = bounds
    top = min(path.cfg.shape[0], b + 1 + BACK)
    cfgs, infos, lo, last = [], [], k + 1, start
    while lo < top:
        hi = min(lo + AHEAD, top)
        cfg, info, smooth = chained(robot, path, (path.targets[lo:hi], last), limit)
        rough = np.flatnonzero(~smooth)
        met = np.flatnonzero((step_sizes(robot, cfg, path.cfg[lo:hi]) <= threshold) & (np.arange(lo, hi) > b))
        if met.size and (rough.size == 0 or met[0] < rough[0]):
            cfgs.append(cfg[: met[0]])
            infos.append(info[: met[0]])
            return lo + int(met[0]), np.concatenate(cfgs), np.concatenate(infos)
        if rough.size:
            return None
        cfgs.append(cfg)
        infos.append(info)
        lo, last = hi, cfg[-1]
    return None


def other_solutions(robot: Robot, path: Tracked, at: tuple[int, np.ndarray], threshold: float,
                     counts: tuple[int, int]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Solutions of waypoint k (``at``: k and the configuration they are ranked nearest to)
    that differ from the tracked one by more than the threshold: of ``solve_all``'s first
    counts[0], up to counts[1] spread evenly over their ranks (nearest first: on a continuous
    family the nearest few are samples of one stretch of it, where the tracked solution
    already is), as (configuration (n, 3), info (N_INFO,)), each verified by a solve from
    itself."""
    from ._orientation import row_target
    from ._solve_all import solve_all

    k, near = at
    row = path.targets[k]
    direction, orientation = row_target(row, int(path.params[Param.HAS_DIR]))
    try:
        found = solve_all(robot, row[:3], direction, orientation=orientation, initial=near, max_solutions=counts[0],
                          tol=float(path.params[Param.TOL])).configurations
    except InputError:  # a robot solve_all does not take (too many variables for its starts): no others
        return []
    other = [c for c in found if step_sizes(robot, path.cfg[k], c) > threshold]
    if not other or counts[1] < 1:
        return []
    other = [other[j] for j in np.unique(np.linspace(0.0, len(other) - 1, counts[1]).round().astype(int))]
    starts = np.ascontiguousarray(np.array(other))
    rows = np.ascontiguousarray(np.repeat(row[None], len(other), axis=0))
    cfg = np.empty(starts.shape)
    info = np.empty((len(other), N_INFO))
    solve_rows(arrays_of(robot).blob, rows, starts, nearest_params(path.params), cfg, info)
    ok = converged(Tracked(rows, cfg, info, path.start, path.params))
    return [(cfg[j], info[j]) for j in np.flatnonzero(ok)]


def resampled(robot: Robot, path: Tracked, event: tuple[int, int], threshold: float) -> Iterator[tuple[int, Branch]]:
    """Branches through the event (waypoints a..b) that the tracked path did not take: other
    solutions of the waypoints k = a - RESAMPLE_BACK (:func:`other_solutions`), each tracked
    forwards until it meets the tracked path again after the event (within the threshold, at
    waypoint e), smooth all the way, and backwards from k as far as it stays smooth. Yields
    (e, the Branch of waypoints first..e-1) for each that meets it at most BACK waypoints past
    the event, before the path ends."""
    a, b = event
    limit = threshold * BRANCH_FACTOR
    for k, start, start_info in _other_starts(robot, path, a, threshold):
        ahead = tracked_ahead(robot, path, (k, start), (b, limit, threshold))
        if ahead is None:
            continue
        e, cfg, info = ahead
        view = path._replace(cfg=with_row(path.cfg, k, start))
        back = later_branch(robot, view, (max(k - BACK, 1), k), limit, None)
        first, before_cfg, before_info = (k, cfg[:0], info[:0]) if back is None else (back.first, back.cfg, back.info)
        yield e, Branch(first, np.concatenate([before_cfg, start[None], cfg]), np.concatenate([before_info, start_info[None], info]), True)


def _other_starts(robot: Robot, path: Tracked, a: int, threshold: float) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
    """(k, configuration (n, 3), info (N_INFO,)) of :func:`other_solutions` of waypoint
    k = a - RESAMPLE_BACK[0], then of a - RESAMPLE_BACK[1], ... (none before waypoint 1)."""
    for k in dict.fromkeys(max(a - back, 1) for back in RESAMPLE_BACK):
        for start, start_info in other_solutions(robot, path, (k, path.cfg[k]), threshold, (RESAMPLE_SOLUTIONS, RESAMPLE_TRIES)):
            yield k, start, start_info


def with_row(cfg: np.ndarray, k: int, row: np.ndarray) -> np.ndarray:
    out = cfg.copy()
    out[k] = row
    return out


def nearest_params(params: np.ndarray) -> np.ndarray:
    """The params of a blend's solve: damped least squares, which goes to a solution near its
    start; FABRIKc for a full pose (the baseline does not meet the roll)."""
    nearest = params.copy()
    if int(params[Param.HAS_DIR]) != TargetKind.POSE.value:
        nearest[Param.METHOD] = MethodCode.DLS.value
    return nearest
