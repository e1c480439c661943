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
   ``solve_all``'s; where the slide along a limit runs on to the path's end, first from the
   last waypoint's own solution, which the tracked-back branch leaves the limit from);
2. over a window before the event, each waypoint is solved from a blend of the two branches'
   solutions (bend-vector coordinates, ``_steps``; the weight of the later branch rising
   smoothly from 0 to 1) by damped least squares, which goes to a solution near the blend
   (the reaching phases would move a blend far from the target a long way; a full pose, whose
   roll the baseline does not meet, by FABRIKc; ``rows.solve_rows``);
3. the plan replaces the tracked waypoints if it lowers the largest step there. Windows of
   FIRST_WINDOW, twice that, ... waypoints are tried, up to as far back as the later branch
   goes; the first that keeps every step under the event threshold is kept, else the best;
4. where the later branch too runs into a limit before the window it needs (no plan of the
   two keeps under the threshold), the path may follow a third branch: other solutions of
   waypoints shortly before the event (``solve_all``'s, spread along their family) are
   tracked forwards over the event until they meet the tracked path again, and backwards as
   far as they stay smooth; each that is smooth all the way is a later branch for step 2
   (``_branches``).

Every waypoint of a plan is a solution the kernels verified (forward kinematics and limits);
the path's steps and jumps are measured afterwards on what is returned. The bench's smooth
paths (``benchmarks/suites_drive.py``) chose the constants; paths of other seeds tested them.
"""

from __future__ import annotations

import numpy as np

from ._branches import BACK, BRANCH_FACTOR, Branch, Tracked, converged, later_branch, nearest_params, other_solutions, path_steps, resampled, with_row
from ._compiled import arrays_of
from ._core.layout import N_INFO, Col, Kind
from ._core.rows import solve_chain, solve_rows
from ._model import Robot
from ._solver import initial_array
from ._steps import bend_coordinates, from_bend_coordinates

__all__ = ["replan", "EVENT_FACTOR"]

#: An event: a waypoint whose step exceeds this many times the path's median step.
EVENT_FACTOR = 2.5
#: The later branch is tracked back from these many waypoints after the event's last one: a
#: solution right after a slide often lies on its limit still.
LATER = (1, 20, 80)
#: How far back from an event the later branch is tracked first, waypoints (it is tracked 4
#: times as far each time no window within its reach kept every step under the threshold, up
#: to BACK).
FIRST_BACK = 32
#: The first window tried, waypoints (then twice that, and so on).
FIRST_WINDOW = 8
#: Events examined per path (each costs a few backward tracks and blends).
MAX_EVENTS = 32
#: An event at the path's end: the solutions of the last waypoint asked of ``solve_all``, and
#: how many of those on another branch are tracked back from.
END_SOLUTIONS = 8
END_TRIES = 3
#: A variable within this fraction of its range (a bend of its limit) holds the limit: the
#: tracker meets a limit it holds to first order and then projects onto it.
HELD = 1e-6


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
        step = path_steps(robot, path)
        threshold = EVENT_FACTOR * float(np.median(step[moving]))
        ok = converged(path)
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


def _plan_event(robot: Robot, path: Tracked, event: tuple[int, int], threshold: float) -> int:
    """The best plan around the event (waypoints a..b) written into the path if it lowers the
    largest step there; returns the waypoints replaced. An event that runs to the path's end
    has no solution after it: the later branch is tracked back from other solutions of the
    last waypoint (:func:`other_solutions`: up to END_TRIES, spread over their ranks nearest
    first to the solution before the event). An event whose slide along a limit runs on to
    the path's end (:func:`_slides_to_end`, at most BACK waypoints after it) is first joined
    to the branch tracked back from the last waypoint's solution: the solutions just after
    the event lie on the limit still."""
    a, b = event
    n = path.cfg.shape[0]
    ok = converged(path)
    ends: list[tuple[int, tuple[np.ndarray, np.ndarray] | None]] = [(b + later, None) for later in LATER if b + later < n and ok[b + later]]
    if b + 1 < n and n - 1 - b <= BACK and ok[b + 1 :].all() and _slides_to_end(robot, path, event):
        ends = [(n - 1, None)] + [end for end in ends if end[0] != n - 1]
    if b + 1 >= n:
        ends = [(n - 1, end) for end in other_solutions(robot, path, (n - 1, path.cfg[a - 1]), threshold, (END_SOLUTIONS, END_TRIES))]
    best = None
    for e, end in ends:
        view = path if end is None else path._replace(cfg=with_row(path.cfg, e, end[0]))
        plan = _plan_from(robot, view, (a, e), threshold)
        if plan is not None and end is not None:
            plan = (plan[0], plan[1], np.concatenate([plan[2], end[0][None]]), np.concatenate([plan[3], end[1][None]]))
        if plan is not None and (best is None or plan[0] < best[0]):
            best = plan
        if best is not None and best[0] <= threshold:
            break
    if b + 1 < n and (best is None or best[0] > threshold):  # a third branch must meet the path after the event
        for e, branch in resampled(robot, path, event, threshold):
            best = _best_joined(robot, path, ((a, e), threshold), branch, (best, set()))
            if best is not None and best[0] <= threshold:
                break
    if best is None:
        return 0
    peak, w0, cfg, info = best
    e = w0 + int(cfg.shape[0])
    if not peak < float(path_steps(robot, path, w0, path.cfg[w0 : e + 1]).max()):
        return 0
    path.cfg[w0:e] = cfg
    path.info[w0:e] = info
    return e - w0


def _slides_to_end(robot: Robot, path: Tracked, event: tuple[int, int]) -> bool:
    """Whether one variable holds its limit at every waypoint after the event (waypoints
    a..b) to the path's end, having reached it within the BACK waypoints before a (not one
    that holds it all along): a bend on the bend limit the solver works with, or a length on
    one of its bounds."""
    a, b = event
    table = arrays_of(robot).table
    span = table[:, Col.LENGTH_MAX] - table[:, Col.LENGTH_MIN]
    cont = table[:, Col.KIND] == Kind.CONTINUUM.value

    def held(cfg: np.ndarray) -> np.ndarray:
        """(k, n, 3) whether each segment's bend, lower and upper bound hold, at each waypoint."""
        bend = cont & (cfg[..., 0] >= table[:, Col.BEND_WORK] * (1.0 - HELD))
        low = (span > 0.0) & (cfg[..., 2] <= table[:, Col.LENGTH_MIN] + HELD * span)
        high = (span > 0.0) & (cfg[..., 2] >= table[:, Col.LENGTH_MAX] - HELD * span)
        return np.stack([bend, low, high], axis=-1)

    tail = held(path.cfg[b + 1 :])
    before = held(path.cfg[max(a - BACK, 1) : a]).all(axis=0)
    return bool(tail.shape[0]) and bool((tail.all(axis=0) & ~before).any())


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
        branch = later_branch(robot, path, (max(a - extent, 1), e), threshold * BRANCH_FACTOR, branch)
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
    return float(path_steps(robot, path, w0, np.concatenate([cfg, path.cfg[e : e + 1]])).max()), w0, cfg, info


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
    solve_rows(arrays_of(robot).blob, np.ascontiguousarray(path.targets[w0:a]), starts, nearest_params(path.params), cfg, info)
    blended = Tracked(path.targets[w0:a], cfg, info, path.start, path.params)
    for k in np.flatnonzero(~converged(blended)):
        previous = cfg[k - 1] if k else path.cfg[w0 - 1]
        solve_chain(arrays_of(robot).blob, np.ascontiguousarray(path.targets[w0 + k : w0 + k + 1]), initial_array(robot, previous, check_finite=False), path.params,
                    cfg[k : k + 1], info[k : k + 1])
        if not converged(Tracked(path.targets[w0 + k : w0 + k + 1], cfg[k : k + 1], info[k : k + 1], path.start, path.params))[0]:
            return None
    return cfg, info


