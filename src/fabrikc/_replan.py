"""Looking ahead along a path (beyond the paper): where the tracked solution moved much more
than the target did, the path is planned again around that place.

A tracker that knows only the last solution stays on one branch of a redundant robot's
solutions. Where that branch runs into a bending limit, the solution slides along the limit
or leaves for another branch: steps many times the path's usual step (an *event*: a step over
EVENT_FACTOR times the median step of the waypoints whose target moved). With the whole path
known, the change of branch can be spread over the waypoints before it:

1. the path is tracked backwards, from a solution after the event, over the waypoints before
   it (``rows.solve_chain`` on them in reverse order): the branch the robot is on after the
   event, as far back as it goes smoothly (an event that runs to the path's end has no
   solution after it: the branch is tracked back from other solutions of the last waypoint,
   ``solve_all``'s);
2. over a window before the event, each waypoint is solved from a blend of the two branches'
   solutions (bend-vector coordinates, ``_steps``; the weight of the later branch rising
   smoothly from 0 to 1) by damped least squares, which goes to a solution near the blend
   (the reaching phases would move a blend far from the target a long way; a full pose, whose
   roll the baseline does not meet, by FABRIKc; ``rows.solve_rows``);
3. the plan replaces the tracked waypoints if it lowers the largest step there. Windows of
   FIRST_WINDOW, twice that, ... waypoints are tried, up to as far back as the later branch
   goes; the first that keeps every step under the event threshold is kept, else the best;
4. where the later branch too runs into a limit before the window it needs (no plan of the
   two keeps under the threshold), the path may follow a third branch: other solutions of a
   waypoint shortly before the event (``solve_all``'s) are tracked forwards over the event
   until they meet the tracked path again, and backwards as far as they stay smooth; each
   that is smooth all the way is a later branch for step 2.

Every waypoint of a plan is a solution the kernels verified (forward kinematics and limits);
the path's steps and jumps are measured afterwards on what is returned. The bench's smooth
paths (``benchmarks/suites_drive.py``) chose the constants; paths of other seeds tested them.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from ._core.layout import MethodCode, N_INFO, Param, TargetKind
from ._errors import InputError
from ._compiled import arrays_of
from ._core.rows import solve_chain, solve_rows
from ._model import Robot
from ._options import converged_rows
from ._solver import initial_array
from ._steps import bend_coordinates, from_bend_coordinates, step_sizes

__all__ = ["replan", "Tracked", "EVENT_FACTOR"]

#: An event: a waypoint whose step exceeds this many times the path's median step.
EVENT_FACTOR = 2.5
#: The later branch counts back from the event while its own steps stay within this many
#: times the event threshold (it too changes fastest next to the event).
BRANCH_FACTOR = 1.6
#: The later branch is tracked back from these many waypoints after the event's last one: a
#: solution right after a slide often lies on its limit still.
LATER = (1, 20, 80)
#: How far back from an event the later branch is tracked first, waypoints, and at most (it
#: is tracked 4 times as far each time no window within its reach kept every step under the
#: threshold).
FIRST_BACK = 32
BACK = 512
#: The first window tried, waypoints (then twice that, and so on).
FIRST_WINDOW = 8
#: Events examined per path (each costs a few backward tracks and blends).
MAX_EVENTS = 32
#: An event at the path's end: the solutions of the last waypoint asked of ``solve_all``, and
#: how many of those on another branch are tracked back from.
END_SOLUTIONS = 8
END_TRIES = 3
#: An event that no plan of the two tracked branches mends (both run into limits): the
#: solutions of the waypoint RESAMPLE_BACK before it asked of ``solve_all``, and how many of
#: those on other branches are tracked over the event (at most BACK waypoints past it).
RESAMPLE_BACK = 32
RESAMPLE_SOLUTIONS = 32
RESAMPLE_TRIES = 8
#: Waypoints a third branch is tracked forwards at a time, looking for where it meets the path.
AHEAD = 64


class Tracked(NamedTuple):
    """A path as tracked: its checked target rows (N, TARGET_WIDTH), configurations (N, n, 3)
    and infos (N, N_INFO), written in place by :func:`replan`; the start before its first
    waypoint (n, 3); the tracker's params (N_PARAMS,), its start a solution's."""

    targets: np.ndarray
    cfg: np.ndarray
    info: np.ndarray
    start: np.ndarray
    params: np.ndarray


def replan(robot: Robot, path: Tracked) -> int:
    """Plan the tracked path again around its events (module docstring), in place; returns
    how many waypoints were replaced."""
    n = path.cfg.shape[0]
    moving = _target_moved(path.targets)
    if not moving.any():
        return 0
    tried = np.zeros(n, dtype=bool)
    replaced = 0
    for _ in range(MAX_EVENTS):
        step = _steps(robot, path)
        threshold = EVENT_FACTOR * float(np.median(step[moving]))
        ok = _converged(path)
        candidates = np.flatnonzero((step > threshold) & ~tried & ok & moving)  # not the first waypoint's step from the start
        if candidates.size == 0 or not threshold > 0:
            break
        a = b = int(candidates[0])
        while b + 1 < n and step[b + 1] > threshold:
            b += 1
        tried[a : b + 1] = True
        if a >= 2 and (b + 1 >= n or ok[b + 1]):
            replaced += _plan_event(robot, path, (a, b), threshold)
    return replaced


def _target_moved(targets: np.ndarray) -> np.ndarray:
    """(N,) whether each waypoint's target differs from the one before (False for the first)."""
    moved = np.zeros(targets.shape[0], dtype=bool)
    moved[1:] = (np.diff(targets[:, :9], axis=0) != 0.0).any(axis=1)
    return moved


def _steps(robot: Robot, path: Tracked, lo: int = 0, cfg: np.ndarray | None = None) -> np.ndarray:
    """Each waypoint's step (``_steps.step_sizes``) from the one before, for ``cfg``: the
    path's configurations from waypoint ``lo`` on (by default all of them)."""
    cfg = path.cfg[lo:] if cfg is None else cfg
    before = np.concatenate([(path.start if lo == 0 else path.cfg[lo - 1])[None], cfg[:-1]])
    return step_sizes(robot, before, cfg)


def _converged(path: Tracked) -> np.ndarray:
    return converged_rows(path.info, float(path.params[Param.TOL]))


def _plan_event(robot: Robot, path: Tracked, event: tuple[int, int], threshold: float) -> int:
    """The best plan around the event (waypoints a..b) written into the path if it lowers the
    largest step there; returns the waypoints replaced. An event that runs to the path's end
    has no solution after it: the later branch is tracked back from other solutions of the
    last waypoint (:func:`_other_solutions`: up to END_TRIES, nearest first to the solution
    before the event)."""
    a, b = event
    n = path.cfg.shape[0]
    ok = _converged(path)
    ends: list[tuple[int, tuple[np.ndarray, np.ndarray] | None]] = [(b + later, None) for later in LATER if b + later < n and ok[b + later]]
    if b + 1 >= n:
        ends = [(n - 1, end) for end in _other_solutions(robot, path, (n - 1, path.cfg[a - 1]), threshold, (END_SOLUTIONS, END_TRIES))]
    best = None
    for e, end in ends:
        view = path if end is None else path._replace(cfg=_with_row(path.cfg, e, end[0]))
        plan = _plan_from(robot, view, (a, e), threshold)
        if plan is not None and end is not None:
            plan = (plan[0], plan[1], np.concatenate([plan[2], end[0][None]]), np.concatenate([plan[3], end[1][None]]))
        if plan is not None and (best is None or plan[0] < best[0]):
            best = plan
        if best is not None and best[0] <= threshold:
            break
    if b + 1 < n and (best is None or best[0] > threshold):  # a third branch must meet the path after the event
        for e, branch in _resampled(robot, path, event, threshold):
            best = _best_joined(robot, path, ((a, e), threshold), branch, (best, set()))
            if best is not None and best[0] <= threshold:
                break
    if best is None:
        return 0
    peak, w0, cfg, info = best
    e = w0 + int(cfg.shape[0])
    if not peak < float(_steps(robot, path, w0, path.cfg[w0 : e + 1]).max()):
        return 0
    path.cfg[w0:e] = cfg
    path.info[w0:e] = info
    return e - w0


def _with_row(cfg: np.ndarray, k: int, row: np.ndarray) -> np.ndarray:
    out = cfg.copy()
    out[k] = row
    return out


def _other_solutions(robot: Robot, path: Tracked, at: tuple[int, np.ndarray], threshold: float,
                     counts: tuple[int, int]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Solutions of waypoint k (``at``: k and the configuration they are ranked nearest to)
    that differ from the tracked one by more than the threshold: of ``solve_all``'s first
    counts[0], up to counts[1], as (configuration (n, 3), info (N_INFO,)), each verified by a
    solve from itself."""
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
    other = [c for c in found if step_sizes(robot, path.cfg[k], c) > threshold][: counts[1]]
    if not other:
        return []
    starts = np.ascontiguousarray(np.array(other))
    rows = np.ascontiguousarray(np.repeat(row[None], len(other), axis=0))
    cfg = np.empty(starts.shape)
    info = np.empty((len(other), N_INFO))
    solve_rows(arrays_of(robot).blob, rows, starts, _nearest(path.params), cfg, info)
    ok = _converged(Tracked(rows, cfg, info, path.start, path.params))
    return [(cfg[j], info[j]) for j in np.flatnonzero(ok)]


def _resampled(robot: Robot, path: Tracked, event: tuple[int, int], threshold: float) -> Iterator[tuple[int, Branch]]:
    """Branches through the event (waypoints a..b) that the tracked path did not take: other
    solutions of waypoint k = a - RESAMPLE_BACK (:func:`_other_solutions`), each tracked
    forwards until it meets the tracked path again after the event (within the threshold, at
    waypoint e), smooth all the way, and backwards from k as far as it stays smooth. Yields
    (e, the Branch of waypoints first..e-1) for each that meets it at most BACK waypoints past
    the event, before the path ends."""
    a, b = event
    k = max(a - RESAMPLE_BACK, 1)
    limit = threshold * BRANCH_FACTOR
    for start, start_info in _other_solutions(robot, path, (k, path.cfg[k]), threshold, (RESAMPLE_SOLUTIONS, RESAMPLE_TRIES)):
        ahead = _tracked_ahead(robot, path, (k, start), (b, limit, threshold))
        if ahead is None:
            continue
        e, cfg, info = ahead
        view = path._replace(cfg=_with_row(path.cfg, k, start))
        back = _later_branch(robot, view, (max(k - BACK, 1), k), limit, None)
        first, before_cfg, before_info = (k, cfg[:0], info[:0]) if back is None else (back.first, back.cfg, back.info)
        yield e, Branch(first, np.concatenate([before_cfg, start[None], cfg]), np.concatenate([before_info, start_info[None], info]), True)


def _tracked_ahead(robot: Robot, path: Tracked, at: tuple[int, np.ndarray], bounds: tuple[int, float, float]) -> tuple[int, np.ndarray, np.ndarray] | None:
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
        cfg, info, smooth = _chained(robot, path, (path.targets[lo:hi], last), limit)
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


class Branch(NamedTuple):
    """The later branch as far back as it has been tracked: its first waypoint, the
    configurations (k, n, 3) and infos (k, N_INFO) of waypoints first..e-1, and whether it
    can go no further back (it stopped being smooth, or reached the path's second waypoint)."""

    first: int
    cfg: np.ndarray
    info: np.ndarray
    done: bool


def _plan_from(robot: Robot, path: Tracked, span: tuple[int, int], threshold: float) -> tuple[float, int, np.ndarray, np.ndarray] | None:
    """Plans that join the later branch, tracked back from waypoint e's solution (FIRST_BACK
    waypoints before the event's first waypoint a, then 4 times as many, up to BACK), before
    a: (their largest step from their first waypoint w0 through e, w0, configurations and
    infos of waypoints w0..e-1), the first under the threshold or the best."""
    a, e = span
    best = None
    branch = None
    tried: set[int] = set()
    extent = FIRST_BACK
    while True:
        branch = _later_branch(robot, path, (max(a - extent, 1), e), threshold * BRANCH_FACTOR, branch)
        if branch is None:
            return best
        best = _best_joined(robot, path, ((a, e), threshold), branch, (best, tried))
        if best is not None and best[0] <= threshold:
            return best
        if branch.done or extent >= BACK:
            return best
        extent *= 4


def _best_joined(robot: Robot, path: Tracked, goal: tuple[tuple[int, int], float], branch: Branch,
                 kept: tuple[tuple[float, int, np.ndarray, np.ndarray] | None, set[int]]) -> tuple[float, int, np.ndarray, np.ndarray] | None:
    """The best of the plan so far and the plans joining ``branch`` by the windows before a
    (``goal``: (a, e) and the threshold; ``kept``: the plan so far, or None, and the windows
    already tried, added to here), up to the first under the threshold (:func:`_joined`)."""
    (a, e), threshold = goal
    best, tried = kept
    for w0 in _windows(a, branch.first):
        if w0 in tried:
            continue
        tried.add(w0)
        plan = _joined(robot, path, (w0, a, e), branch)
        if plan is not None and (best is None or plan[0] < best[0]):
            best = plan
        if best is not None and best[0] <= threshold:
            break
    return best


def _joined(robot: Robot, path: Tracked, span: tuple[int, int, int], branch: Branch) -> tuple[float, int, np.ndarray, np.ndarray] | None:
    """The plan of waypoints w0..e-1: a blend from w0 to a, the later branch from a to e, and its
    largest step from w0 through e (as :func:`_plan_from` gives it); None if the blend fails."""
    w0, a, e = span
    cfg_b, info_b, first = branch.cfg, branch.info, branch.first
    g = _blend(robot, path, (w0, a), cfg_b[w0 - first : a - first])
    if g is None:
        return None
    cfg = np.concatenate([g[0], cfg_b[a - first :]])
    info = np.concatenate([g[1], info_b[a - first :]])
    return float(_steps(robot, path, w0, np.concatenate([cfg, path.cfg[e : e + 1]])).max()), w0, cfg, info


def _windows(a: int, first: int) -> list[int]:
    """The first waypoints of the windows tried before waypoint a: FIRST_WINDOW, twice that,
    ... waypoints long, and the longest, back to ``first``; none if first is not before a."""
    if first >= a:
        return []
    starts = []
    w = FIRST_WINDOW
    while a - w > first:
        starts.append(a - w)
        w *= 2
    return starts + [max(first, 1)]


def _later_branch(robot: Robot, path: Tracked, span: tuple[int, int], limit: float, branch: Branch | None) -> Branch | None:
    """The path tracked backwards from waypoint e's solution down to waypoint lo, or further
    back from where ``branch`` (the same, tracked less far) ends: smooth as long as every
    waypoint converges with a step (measured backwards) within ``limit``; None where it is not
    smooth even at e-1."""
    lo, e = span
    top, start = (e, path.cfg[e]) if branch is None else (branch.first, branch.cfg[0])
    if branch is not None and (branch.done or lo >= top):
        return branch
    cfg, info, smooth = _chained(robot, path, (path.targets[lo:top][::-1], start), limit)
    count = int(np.argmin(smooth)) if not smooth.all() else smooth.shape[0]
    if branch is None and count == 0:
        return None
    done = count < smooth.shape[0] or lo <= 1
    new_cfg, new_info = cfg[:count][::-1], info[:count][::-1]
    if branch is not None:
        new_cfg, new_info = np.concatenate([new_cfg, branch.cfg]), np.concatenate([new_info, branch.info])
    return Branch(top - count, np.ascontiguousarray(new_cfg), np.ascontiguousarray(new_info), done)


def _chained(robot: Robot, path: Tracked, rows_from: tuple[np.ndarray, np.ndarray], limit: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Target rows (k, TARGET_WIDTH) tracked in their order from ``start`` (``rows_from``) as the
    path was (``rows.solve_chain``): their configurations (k, n, 3), infos (k, N_INFO), and
    whether each converged with a step from the one before (from start) within ``limit``."""
    rows, start = np.ascontiguousarray(rows_from[0]), rows_from[1]
    cfg = np.empty((rows.shape[0], *path.cfg.shape[1:]))
    info = np.empty((rows.shape[0], N_INFO))
    solve_chain(arrays_of(robot).blob, rows, initial_array(robot, start, check_finite=False), path.params, cfg, info)
    chained = Tracked(rows, cfg, info, start, path.params)
    return cfg, info, _converged(chained) & (_steps(robot, chained) <= limit)


def _blend(robot: Robot, path: Tracked, window: tuple[int, int], later: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Waypoints w0..a-1 solved by damped least squares from blends of the tracked solutions
    and the later branch's (``later``, (a - w0, n, 3)), the later one's weight rising smoothly
    to 1: (configurations, infos). A blend whose solve does not converge is tracked from the
    waypoint before it instead; None if that does not converge either."""
    w0, a = window
    t = (np.arange(w0, a) - w0 + 1) / (a - w0 + 1)
    weight = (t * t * (3.0 - 2.0 * t))[:, None]
    tracked = path.cfg[w0:a]
    mixed = (1.0 - weight) * bend_coordinates(robot, tracked) + weight * bend_coordinates(robot, later)
    starts = np.ascontiguousarray(from_bend_coordinates(robot, mixed, tracked))
    cfg = np.empty(tracked.shape)
    info = np.empty((a - w0, N_INFO))
    solve_rows(arrays_of(robot).blob, np.ascontiguousarray(path.targets[w0:a]), starts, _nearest(path.params), cfg, info)
    blended = Tracked(path.targets[w0:a], cfg, info, path.start, path.params)
    for k in np.flatnonzero(~_converged(blended)):
        previous = cfg[k - 1] if k else path.cfg[w0 - 1]
        solve_chain(arrays_of(robot).blob, np.ascontiguousarray(path.targets[w0 + k : w0 + k + 1]), initial_array(robot, previous, check_finite=False), path.params,
                    cfg[k : k + 1], info[k : k + 1])
        if not _converged(Tracked(path.targets[w0 + k : w0 + k + 1], cfg[k : k + 1], info[k : k + 1], path.start, path.params))[0]:
            return None
    return cfg, info


def _nearest(params: np.ndarray) -> np.ndarray:
    """The params of a blend's solve: damped least squares, which goes to a solution near its
    start; FABRIKc for a full pose (the baseline does not meet the roll)."""
    nearest = params.copy()
    if int(params[Param.HAS_DIR]) != TargetKind.POSE.value:
        nearest[Param.METHOD] = MethodCode.DLS.value
    return nearest
