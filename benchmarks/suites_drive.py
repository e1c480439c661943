"""Suites of driving a robot: tendon actuation in batch, and following paths waypoint by
waypoint (``fabrikc.solve_path``)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

import fabrikc
from common import EXAMPLES, five_segment_arm, verified
from harness import interleave

#: The goals of issue 15.
ACTUATION_GOAL_PER_S = 1e7
PATH_GOAL_US = 10.0


def nine_tendon_arm() -> fabrikc.Robot:
    """Three 40 mm continuum segments, three tendons each at 3 mm (the usual routing)."""
    return fabrikc.Robot(tuple(fabrikc.Segment.continuum(40.0, 120.0, fabrikc.Tendons.evenly(3, 3.0, offset_deg=40.0 * k))
                               for k in range(3)), name="three-segment, nine tendons")


@dataclass(frozen=True)
class ActuationRate:
    configurations: int
    per_second: float
    runs_s: list[float]


def bench_actuation(n, report) -> ActuationRate:
    """``fabrikc.actuation`` on a batch of (n, 3, 3) configurations (median of 5 runs)."""
    robot = nine_tendon_arm()
    cfgs = fabrikc.random_configurations(robot, n, np.random.default_rng(13))
    run = interleave({"actuation": lambda: fabrikc.actuation(robot, cfgs)}, rounds=5, warm=lambda _m: fabrikc.actuation(robot, cfgs[:8]))["actuation"]
    rate = n / run.median_s
    report(f"actuation: {rate:,.0f} configurations/s ({robot.name})")
    return ActuationRate(n, rate, run.runs_s)


def smooth_path(robot, n_waypoints, steps, rng):
    """Configurations along a smooth path: bending vectors θ(cos δ, sin δ) and lengths
    interpolated between random configurations, ``steps`` poses between two."""
    cont = np.array([s.type is fabrikc.SegmentType.CONTINUUM for s in robot.segments])
    ways = fabrikc.random_configurations(robot, n_waypoints, rng)
    out = []
    for a, b in zip(ways[:-1], ways[1:]):
        va = a[:, 0:1] * np.stack([np.cos(a[:, 1]), np.sin(a[:, 1])], 1)
        vb = b[:, 0:1] * np.stack([np.cos(b[:, 1]), np.sin(b[:, 1])], 1)
        for s in np.arange(steps) / steps:
            v = (1 - s) * va + s * vb
            out.append(np.stack([np.where(cont, np.hypot(v[:, 0], v[:, 1]), 0.0), np.arctan2(v[:, 1], v[:, 0]), (1 - s) * a[:, 2] + s * b[:, 2]], 1))
    return np.array(out)


def _tip_poses(robot, cfgs) -> tuple[np.ndarray, np.ndarray]:
    """The tip positions and directions (N, 3) each of configurations (N, n, 3)."""
    tips = [fabrikc.forward(robot, c) for c in cfgs]
    return np.array([t.tip_position for t in tips]), np.array([t.tip_direction for t in tips])


@dataclass(frozen=True)
class PathRow:
    waypoints: int
    success: float
    jumps: int
    largest_step: float
    path_largest_step: float
    step_ratio: float
    us_per_waypoint: float  # solve_path with its look-ahead (the default)
    runs_s: list[float]
    us_median: float
    us_p99: float
    tracker_step_ratio: float  # solve_path(..., lookahead=False): the tracker alone, as a control loop
    tracker_us_per_waypoint: float
    tracker_runs_s: list[float]


def _clock():
    """libc's clock_gettime, callable from compiled code (the loop below stamps each waypoint)."""
    import ctypes

    clock = ctypes.CDLL(None).clock_gettime
    clock.argtypes = [ctypes.c_int, ctypes.c_void_p]
    clock.restype = ctypes.c_int
    return clock


@functools.cache
def _timed_loop():
    """``solve_path``'s compiled loop (``_core.rows.solve_chain``: each waypoint from the
    last converged solution) with a monotonic clock read before and after every waypoint's solve
    (about 30 ns a reading): each waypoint's own time inside the loop. Compiled once, here only."""
    import numba

    from fabrikc._core.problem import view_of
    from fabrikc._core.rows import chain_row, path_loop

    clock = _clock()
    monotonic = 1  # CLOCK_MONOTONIC

    @numba.njit(error_model="numpy")
    def loop(blob, targets, start, params, cfg_out, info_out, ns):
        robot = view_of(blob)
        state = path_loop(robot.table, start, params)
        now = np.zeros(2, dtype=np.int64)
        for j in range(targets.shape[0]):
            clock(monotonic, now.ctypes.data)
            t0 = now[0] * 1_000_000_000 + now[1]
            chain_row(robot, targets[j], state, cfg_out[j], info_out[j])
            clock(monotonic, now.ctypes.data)
            ns[j] = now[0] * 1_000_000_000 + now[1] - t0

    return loop


def waypoint_times(robot, P, Z, start, rounds=5) -> tuple[np.ndarray, np.ndarray]:
    """Each waypoint's own time (µs) inside the compiled loop of ``solve_path`` from ``start``
    (:func:`_timed_loop`), the median of ``rounds`` runs of the whole path; and the loop's
    configurations (the same as ``solve_path``'s, checked by the caller)."""
    from fabrikc._batch import target_rows
    from fabrikc._compiled import arrays_of
    from fabrikc._core.layout import N_INFO, MethodCode, TargetKind, pack_params

    arrays = arrays_of(robot)
    rows = target_rows(P, Z, None)
    params = pack_params(TargetKind.DIRECTION.value, arrays.default_tol, fabrikc.DEFAULT_MAX_ITER, MethodCode.FABRIKC.value, False)
    cfg = np.empty((len(P), robot.n_segments, 3))
    info = np.empty((len(P), N_INFO))
    ns = np.zeros((rounds, len(P)), dtype=np.int64)
    loop = _timed_loop()
    for r in range(rounds):
        loop(arrays.blob, rows, start, params, cfg, info, ns[r])
    return 1e-3 * np.median(ns, axis=0), cfg


def bench_path(n_waypoints, report) -> dict[str, PathRow]:
    """Smooth paths (1 % of the ranges apart) solved by ``solve_path`` from the path's first
    configuration, with its look-ahead (the default) and by the tracker alone
    (``lookahead=False``), taking turns: success (independent check), jumps (every one false:
    the path is smooth), the largest step against the path's own, the time per waypoint of the
    whole call (total time / waypoints, median of 5 runs), and each waypoint's own time in the
    tracker's compiled loop (:func:`waypoint_times`: its median and p99 over the path)."""
    out = {}
    for name, robot in _robots().items():
        cfgs = smooth_path(robot, n_waypoints, 100, np.random.default_rng(19))
        P, Z = _tip_poses(robot, cfgs)
        runs = interleave({"planned": lambda r=robot, p=P, z=Z, c=cfgs: fabrikc.solve_path(r, p, z, initial=c[0]),
                           "tracker": lambda r=robot, p=P, z=Z, c=cfgs: fabrikc.solve_path(r, p, z, initial=c[0], lookahead=False)}, rounds=5,
                          warm=lambda _m, r=robot, p=P, z=Z: fabrikc.solve_path(r, p[:4], z[:4]))
        res, alone = runs["planned"].result, runs["tracker"].result
        ok = verified(robot, res.configurations, P, Z)
        own = float(fabrikc.step_sizes(robot, cfgs[:-1], cfgs[1:]).max())
        each, timed_cfgs = waypoint_times(robot, P, Z, cfgs[0])
        if not np.array_equal(timed_cfgs, alone.configurations):
            raise RuntimeError(f"path {name}: the timed loop's solutions differ from the tracker's")
        row = PathRow(len(P), float(ok.mean()), int(res.jump.sum()), float(res.step.max()), own, float(res.step.max()) / own,
                      1e6 * runs["planned"].median_s / len(P), runs["planned"].runs_s, float(np.median(each)), float(np.percentile(each, 99)),
                      float(alone.step.max()) / own, 1e6 * runs["tracker"].median_s / len(P), runs["tracker"].runs_s)
        out[name] = row
        report(f"path {name}: success {row.success:.4f}, jumps {row.jumps}, step ratio {row.step_ratio:.2f} (tracker alone "
               f"{row.tracker_step_ratio:.2f}), {row.us_per_waypoint:.1f} us/waypoint (tracker alone {row.tracker_us_per_waypoint:.1f}), "
               f"median {row.us_median:.1f}, p99 {row.us_p99:.1f}")
    return out


def _robots() -> dict[str, fabrikc.Robot]:
    return {"case1": fabrikc.load_robot(EXAMPLES / "case1.toml"), "case2": fabrikc.load_robot(EXAMPLES / "case2.toml"),
            "five-segment": five_segment_arm(), "nine-tendon": nine_tendon_arm()}


@dataclass(frozen=True)
class PathSpread:
    paths: int
    waypoints: int  # per path
    success: float  # over every waypoint of every path
    within_goal: int  # paths whose largest step is at most 2x their own
    with_jumps: int  # paths with a waypoint flagged as a jump (every one false: the paths are smooth)
    ratios: list[float]  # largest step over the path's own, per path
    slow_ratios: list[float]  # the same for paths ten times finer (0.1 % apart), as a 1 kHz loop sees them
    slow_within_goal: int
    tracker_within_goal: int  # the same paths by the tracker alone (lookahead=False)
    tracker_with_jumps: int
    held_out: int  # paths of seeds HELD_OUT, not looked at when the look-ahead's constants were chosen
    held_out_within_goal: int
    held_out_with_jumps: int
    held_out_success: float
    tracker_held_out_within_goal: int
    tracker_held_out_with_jumps: int
    fresh: int  # paths of seeds FRESH, not looked at when the look-ahead's third branches were designed
    fresh_within_goal: int
    fresh_with_jumps: int
    fresh_success: float
    slow_held_out: int  # paths ten times finer of seeds SLOW_HELD_OUT, first solved after the look-ahead was last changed
    slow_held_out_within_goal: int


@dataclass(frozen=True)
class _Spread:
    within_goal: int
    with_jumps: int
    ratios: list[float]
    success: float
    tracker_within_goal: int
    tracker_with_jumps: int


def _spread(robot, seeds, n_waypoints) -> _Spread:
    """Paths of ``seeds`` by solve_path and by the tracker alone: within 2x, with a jump, the
    ratios and success (independent check) of solve_path's."""
    ratios, jumps, ok, count, alone, alone_jumps = [], 0, 0, 0, 0, 0
    for seed in seeds:
        cfgs = smooth_path(robot, n_waypoints, 100, np.random.default_rng(seed))
        res, P, Z, ratio = _followed(robot, cfgs)
        tracked, _P, _Z, tracked_ratio = _followed(robot, cfgs, lookahead=False)
        ratios.append(ratio)
        jumps += bool(res.jump.any())
        ok += int(verified(robot, res.configurations, P, Z).sum())
        count += len(P)
        alone += tracked_ratio <= 2.0
        alone_jumps += bool(tracked.jump.any())
    return _Spread(sum(r <= 2.0 for r in ratios), jumps, ratios, ok / max(count, 1), alone, alone_jumps)


def bench_path_spread(n_waypoints, seeds, report) -> dict[str, PathSpread]:
    """Not one path but ``seeds`` of them per robot (seeds 1.., the bench's generator and
    spacing), untimed: how many keep the step goal, how many flag a jump, and success over
    all their waypoints (independent check); by solve_path and by the tracker alone; the
    same over the HELD_OUT seeds; and paths ten times finer."""
    out = {}
    for name, robot in _robots().items():
        bench = _spread(robot, range(1, seeds + 1), n_waypoints)
        held = _spread(robot, HELD_OUT if seeds >= 12 else HELD_OUT[:4], n_waypoints)
        fresh = _spread(robot, FRESH if seeds >= 12 else FRESH[:4], n_waypoints)
        slow = [_followed(robot, smooth_path(robot, 3, 1000, np.random.default_rng(seed)))[3] for seed in range(1, SLOW_PATHS + 1)]
        slow_held = [_followed(robot, smooth_path(robot, 3, 1000, np.random.default_rng(seed)))[3]
                     for seed in (SLOW_HELD_OUT if seeds >= 12 else SLOW_HELD_OUT[:2])]
        row = PathSpread(seeds, n_waypoints * 100 - 100, bench.success, bench.within_goal, bench.with_jumps, bench.ratios, slow,
                         sum(r <= 2.0 for r in slow), bench.tracker_within_goal, bench.tracker_with_jumps,
                         len(held.ratios), held.within_goal, held.with_jumps, held.success, held.tracker_within_goal, held.tracker_with_jumps,
                         len(fresh.ratios), fresh.within_goal, fresh.with_jumps, fresh.success, len(slow_held), sum(r <= 2.0 for r in slow_held))
        out[name] = row
        report(f"path spread {name}: {row.within_goal}/{seeds} paths within 2x (tracker alone {row.tracker_within_goal}), "
               f"{row.with_jumps} with a jump, success {row.success:.4f}; held out: {row.held_out_within_goal}/{row.held_out} "
               f"(tracker alone {row.tracker_held_out_within_goal}), {row.held_out_with_jumps} with a jump; fresh: "
               f"{row.fresh_within_goal}/{row.fresh} ({row.fresh_with_jumps} with a jump); "
               f"ten times finer: {row.slow_within_goal}/{SLOW_PATHS} within 2x, held out {row.slow_held_out_within_goal}/{row.slow_held_out}")
    return out


#: Paths ten times finer per robot in ``bench_path_spread`` (2000 waypoints each).
SLOW_PATHS = 4
#: Seeds of paths ten times finer first solved after the look-ahead was last changed (its
#: slides to the path's end were designed on finer seed 4).
SLOW_HELD_OUT = range(5, 25)
#: Seeds of paths held out from the choice of the look-ahead's constants (``fabrikc._replan``:
#: chosen on seeds 1-36).
HELD_OUT = range(37, 85)
#: Seeds of paths first solved after the look-ahead's third branches (``fabrikc._replan``,
#: step 4) were designed, on failures among seeds 1-84.
FRESH = range(85, 181)


def _followed(robot, cfgs, lookahead=True):
    """``solve_path`` along the poses of configurations ``cfgs`` (N, n, 3), from the first of
    them: (its PathResult, the poses P, Z (N, 3) each, its largest step over the path's own)."""
    P, Z = _tip_poses(robot, cfgs)
    res = fabrikc.solve_path(robot, P, Z, initial=cfgs[0], lookahead=lookahead)
    return res, P, Z, float(res.step.max()) / float(fabrikc.step_sizes(robot, cfgs[:-1], cfgs[1:]).max())
