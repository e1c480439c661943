"""The flat boundary between Python and the kernels (with ``rows``, its entries for many rows).

``solve_packed`` (one target, the per-call API) and ``trace_one`` (one target, the chain
recorded) take flat arrays and scalars in the layouts of ``layout``, check the inputs, pick
the method's kernel, and verify the returned configuration by independent forward
kinematics (``geometry.forward_frames``, eqs. 1–2, not the solver's joint chain) before
reporting it; ``solve_row`` and ``path_row`` do the same for one row of a batch or a path.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple
import numpy as np
from numba import prange

Array = np.ndarray  # the entries' annotations, for type checkers (numba types its arguments itself)

from ._jit import entry_kernel, inlined_kernel, kernel, leaf_kernel, parallel_kernel
from .arrays import copy1, copy2
from .baselines import baseline_space, solve_baseline
from .geometry import forward_frames
from .chain import angles_from_chain, cfg_from_params, topology
from .constraints import limits_of
from .layout import DIRECTION_TOL, N_INFO, TARGET_WIDTH, TargetKind, N_PARAMS, SWITCH_FRACTION, Col, Fault, Info, Kind, KernelInfo, MethodCode, Param, SolveOptions, Unreachable, read_blob, read_params, read_snapshot, write_info
from .paper import paper_space, solve_paper
from .problem import Outputs, Problem, Records, problem_of, view_of, with_options
from .strategy import fabrikc_space, solve_fabrikc
from .target import target_of
from .tracking import TRACK_GUARD, TRACK_GUARD_FLOOR, self_motion, track, track_space
from .check import verify

__all__ = ["SOLVE_PACKED", "solve_packed_fabrikc", "solve_packed_paper", "solve_packed_baseline", "trace_one", "solve_row", "snapshot_configurations", "forward_tips", "default_start", "verify", "checked_target", "path_space", "path_row", "info_converged", "step_size"]


@kernel
def default_start(table, base, straight, target):
    """The default start: straight, every variable length (feed, extensible segment,
    straight range) at one common fraction of its range, chosen so that the straight
    robot is as long as the target is far from the base origin (clipped to the ranges).

    A start much longer than the target is far drives the limited reaching phases
    into a wrong basin (the feed runs out to its end with the bends pinned on their
    limits): on case 2 the mid-range start stalled on 2 % of position targets.
    """
    n = table.shape[0]
    start = straight.copy()
    lo = 0.0
    span = 0.0
    for i in range(n):
        lo += table[i, Col.LENGTH_MIN]
        span += table[i, Col.LENGTH_MAX] - table[i, Col.LENGTH_MIN]
    if span > 0.0:
        dx = target[0] - base[0, 3]
        dy = target[1] - base[1, 3]
        dz = target[2] - base[2, 3]
        frac = min(max((math.sqrt(dx * dx + dy * dy + dz * dz) - lo) / span, 0.0), 1.0)
        for i in range(n):
            start[i, 2] = table[i, Col.LENGTH_MIN] + frac * (table[i, Col.LENGTH_MAX] - table[i, Col.LENGTH_MIN])
    return start


@kernel
def checked_target(values, kind, target):
    """Copy a target row values[:TARGET_WIDTH] of the TargetKind value ``kind`` to target: the
    direction normalized, the x axis of a pose made a unit vector normal to it; return a Fault.

    The input checks live here, not in Python, so that a call stays cheap.
    """
    for i in range(TARGET_WIDTH):
        target[i] = values[i]
    for i in range(3):
        if not math.isfinite(target[i]):
            return Fault.POSITION_NOT_FINITE
    if kind != TargetKind.POSITION.value:
        for i in range(3, 6):
            if not math.isfinite(target[i]):
                return Fault.DIRECTION_NOT_FINITE
        norm = math.sqrt(target[3] ** 2 + target[4] ** 2 + target[5] ** 2)
        if not norm > 1e-12:
            return Fault.DIRECTION_ZERO
        for i in range(3, 6):
            target[i] /= norm
    if kind == TargetKind.POSE.value:
        for i in range(6, 9):
            if not math.isfinite(target[i]):
                return Fault.ORIENTATION_NOT_FINITE
        along = target[3] * target[6] + target[4] * target[7] + target[5] * target[8]
        for i in range(3):
            target[6 + i] -= along * target[3 + i]  # Gram–Schmidt: x̂* normal to ẑ*
        norm = math.sqrt(target[6] ** 2 + target[7] ** 2 + target[8] ** 2)
        if not norm > 1e-6:
            return Fault.ORIENTATION_PARALLEL
        for i in range(6, 9):
            target[i] /= norm
    return Fault.NONE


class Prepared(NamedTuple):
    """A checked call: the problem, its start (a writable copy), target (TARGET_WIDTH,) and info (N_INFO,)."""

    pb: Problem
    start: np.ndarray
    target: np.ndarray
    info: np.ndarray


@inlined_kernel
def _prepare(robot, start, values, params, out, info):
    """The problem of a robot (problem.RobotView) and a checked target row (TARGET_WIDTH,):
    params (N_PARAMS,) read, the default start fitted."""
    kind, default, opts = read_params(params)
    # A writable copy either way: one array type below, so one compiled version of each kernel.
    start = default_start(robot.table, robot.base, start, values) if default else start.copy()
    return Prepared(problem_of(robot, target_of(values, kind), opts, out), start, values, info)


@inlined_kernel
def _report(pr, kinfo):
    """The solver's counts and the independent check of its configuration into info."""
    write_info(pr.info, kinfo, pr.pb.unreachable)
    verify(pr.pb.table, pr.pb.base, pr.pb.out.cfg, pr.target, _kind_of(pr.pb.tgt), pr.info)


@inlined_kernel
def _kind_of(tgt):
    """The TargetKind value of a Target."""
    if tgt.has_roll:
        return TargetKind.POSE.value
    return TargetKind.DIRECTION.value if tgt.has_dir else TargetKind.POSITION.value


@inlined_kernel
def _solve_any(pr):
    """Solve by whichever method the problem names (the batch and trace entries)."""
    pb = pr.pb
    method = pb.opts.method
    if method == MethodCode.JACOBIAN.value or method == MethodCode.DLS.value:
        kinfo, _rec = solve_baseline(pb, baseline_space(pb.lim, pb.tgt.has_dir), pr.start, Records(0, 0))
    elif method == MethodCode.PAPER.value:
        kinfo = solve_paper(pb, paper_space(pb), pr.start)
    else:
        kinfo = solve_fabrikc(pb, fabrikc_space(pb), pr.start)
    _report(pr, kinfo)


@inlined_kernel
def _packed(blob, start, out, values, options):
    """The per-call entries' checks: (fault value, Prepared). ``values``: the target's
    TARGET_WIDTH floats; ``options``: (kind, tol, max_iter, method, default) as the entries take them."""
    robot = view_of(blob)
    n = robot.table.shape[0]
    info = out[:N_INFO]
    for i in range(N_INFO):
        info[i] = 0.0
    kind, tol, max_iter, method, default = options
    params = np.empty(N_PARAMS)
    params[Param.HAS_DIR] = kind
    params[Param.TOL] = tol
    params[Param.MAX_ITER] = max_iter
    params[Param.METHOD] = method
    params[Param.SWITCH] = SWITCH_FRACTION
    params[Param.DEFAULT_START] = default
    target = np.empty(TARGET_WIDTH)
    fault = checked_target(values, kind, target)
    for i in range(n):
        for c in range(3):
            if not math.isfinite(start[i, c]):
                fault = Fault.START_NOT_FINITE
    info[Info.ITER] = fault.value
    outs = Outputs(out[N_INFO : N_INFO + 3 * n].reshape((n, 3)), out[N_INFO + 3 * n :], np.empty((0, 1)), np.empty((0, n, 3)))
    return fault.value, _prepare(robot, start, target, params, outs, info)


# The per-call entries, one per method so that a first call compiles only its own method.
# Their arguments are scalars, not tuples or arrays (the one place with more than eight
# parameters): a tuple of them costs 0.4 µs more per call from Python, an array more still.
# Each returns nothing but a Fault code's value (an int: a returned IntEnum member costs
# microseconds to box). blob: the robot blob (layout.pack_blob); start (n, 3); (x, y, z),
# (zx, zy, zz), (xx, xy, xz): the target position, direction and x axis (the last two used as
# the TargetKind ``kind`` says, zeros otherwise); kind, max_iter, method (MethodCode),
# default (1: start is the straight start, see ``default_start``): ints; tol: float. out:
# (layout.output_size(n, history)) receives [info | cfg (n, 3) | history], the history as far
# as ``out`` has room.


@entry_kernel
def solve_packed_fabrikc(
    blob: Array, start: Array, out: Array, x: float, y: float, z: float, zx: float, zy: float, zz: float,
    xx: float, xy: float, xz: float, kind: int, tol: float, max_iter: int, method: int, default: int,
) -> int:
    fault, pr = _packed(blob, start, out, (x, y, z, zx, zy, zz, xx, xy, xz), (kind, tol, max_iter, method, default))
    if fault == Fault.NONE.value:
        _report(pr, solve_fabrikc(pr.pb, fabrikc_space(pr.pb), pr.start))
    return fault


@entry_kernel
def solve_packed_paper(
    blob: Array, start: Array, out: Array, x: float, y: float, z: float, zx: float, zy: float, zz: float,
    xx: float, xy: float, xz: float, kind: int, tol: float, max_iter: int, method: int, default: int,
) -> int:
    fault, pr = _packed(blob, start, out, (x, y, z, zx, zy, zz, xx, xy, xz), (kind, tol, max_iter, method, default))
    if fault == Fault.NONE.value:
        _report(pr, solve_paper(pr.pb, paper_space(pr.pb), pr.start))
    return fault


@entry_kernel
def solve_packed_baseline(
    blob: Array, start: Array, out: Array, x: float, y: float, z: float, zx: float, zy: float, zz: float,
    xx: float, xy: float, xz: float, kind: int, tol: float, max_iter: int, method: int, default: int,
) -> int:
    fault, pr = _packed(blob, start, out, (x, y, z, zx, zy, zz, xx, xy, xz), (kind, tol, max_iter, method, default))
    if fault == Fault.NONE.value:
        _report(pr, solve_baseline(pr.pb, baseline_space(pr.pb.lim, pr.pb.tgt.has_dir), pr.start, Records(0, 0))[0])
    return fault


#: The per-call entry of each MethodCode, by its value (numba dispatchers).
SOLVE_PACKED: tuple[Any, ...] = (solve_packed_paper, solve_packed_fabrikc, solve_packed_baseline, solve_packed_baseline)


@entry_kernel
def trace_one(blob: Array, values: Array, start: Array, params: Array, hist: Array, trace: Array, steps: Array) -> tuple[Array, Array]:
    """Solve the target row values (TARGET_WIDTH,) by params (layout.pack_params), recording the joint chain
    after every phase into ``trace``, and the error and the configuration at the start and
    after every iteration into ``hist`` and ``steps``. Returns (cfg, info)."""
    robot = view_of(blob)
    cfg = np.zeros((robot.table.shape[0], 3))
    info = np.zeros(N_INFO)
    target = np.empty(TARGET_WIDTH)
    fault = checked_target(values, int(params[Param.HAS_DIR]), target)
    if fault != Fault.NONE:
        info[Info.ITER] = fault.value
        return cfg, info
    _solve_any(_prepare(robot, start, target, params, Outputs(cfg, hist, trace, steps), info))
    return cfg, info


@leaf_kernel
def info_converged(info, tol):
    """Whether a verified row's info (N_INFO,) meets its target (``_options.is_converged``)."""
    return info[Info.POS_ERR] <= tol and info[Info.DIR_ERR] <= DIRECTION_TOL and info[Info.ORI_ERR] <= DIRECTION_TOL and info[Info.LIMITS_OK] != 0.0


@kernel
def path_space(table):
    """The tracker's space (``tracking.TrackSpace``) for a robot table, built once per path."""
    return track_space(limits_of(table, topology(table)))


@kernel
def path_row(robot, target, start, params, out, info, ts):
    """One waypoint of a path (``rows.solve_chain``) from ``start``, the last converged
    solution, where the start is a solution's and the method FABRIKc's: by the tracker
    (``tracking.track``; ts: :func:`path_space`) where the robot has self-motion; else (its
    solutions isolated) by damped least squares, which goes to the nearest solution, the
    branch's continuation (the whole solver's warm Gauss–Newton finish can land on another
    root where two lie close, near a singular shape), but for a full pose, whose roll damped
    least squares does not meet. Verified like any solve; by the whole solver from the same
    start where these do not meet the target (or the start is the default one). An answer
    not damped least squares' own that moves more than TRACK_GUARD × the last waypoint's
    step is compared with damped least squares' (:func:`_nearer`; not for a full pose)."""
    pr = _prepare(robot, start, target, params, out, info)
    pb = pr.pb
    tracking = params[Param.DEFAULT_START] == 0.0 and pb.opts.method == MethodCode.FABRIKC.value and pb.topo.m > 0 and pb.unreachable == Unreachable.NO.value
    free = self_motion(ts, pb.tgt)
    nearest = tracking and not free and not pb.tgt.has_roll
    met = False
    if tracking and free:
        met, n = track(pb, ts, pr.start)
        if met:
            _report(pr, KernelInfo(n, 0, n, 0, 0, Unreachable.NO.value))
    elif nearest:
        _nearest(pr)
        met = True
    if not (met and info_converged(info, pb.opts.tol)):
        _solve_any(pr)
    if tracking and info_converged(info, pb.opts.tol):
        step = step_size(pb.table, pr.start, pb.out.cfg)
        last = ts.last[0]
        if not nearest and last >= 0.0 and step > TRACK_GUARD * max(last, TRACK_GUARD_FLOOR) and not pb.tgt.has_roll:
            step = _nearer(pr, step)  # damped least squares, tried already where ``nearest``
        ts.last[0] = step


@kernel
def _nearest(pr):
    """Damped least squares (the baseline: the nearest solution) from pr.start into pr.pb.out
    and pr.info."""
    pb = pr.pb
    opts = SolveOptions(pb.opts.tol, pb.opts.max_iter, MethodCode.DLS.value, pb.opts.switch)
    dls = Prepared(with_options(pb, opts, pb.out), pr.start, pr.target, pr.info)
    kinfo, _rec = solve_baseline(dls.pb, baseline_space(pb.lim, pb.tgt.has_dir), pr.start, Records(0, 0))
    _report(dls, kinfo)


@kernel
def _nearer(pr, step):
    """The answer in pr.pb.out (its step ``step`` from pr.start) or damped least squares' from
    pr.start (:func:`_nearest`, without the tracker's pull), whichever is converged and
    nearer; returns the step of the one kept."""
    pb = pr.pb
    kept_cfg = pb.out.cfg.copy()
    kept_info = pr.info.copy()
    _nearest(pr)
    if info_converged(pr.info, pb.opts.tol):
        near = step_size(pb.table, pr.start, pb.out.cfg)
        if near < step:
            return near
    copy2(pb.out.cfg, kept_cfg)
    copy1(pr.info, kept_info, kept_info.shape[0])
    return step


@leaf_kernel
def step_size(table, a, b):
    """``_path.step_sizes`` of configurations a, b (n, 3): the L∞ change in bend vectors
    θ (cos δ, sin δ) / θ_max and lengths / their range."""
    big = 0.0
    for i in range(table.shape[0]):
        if table[i, Col.KIND] == Kind.CONTINUUM.value:
            scale = 1.0 / table[i, Col.BEND_LIMIT]
            big = max(big, abs(b[i, 0] * math.cos(b[i, 1]) - a[i, 0] * math.cos(a[i, 1])) * scale)
            big = max(big, abs(b[i, 0] * math.sin(b[i, 1]) - a[i, 0] * math.sin(a[i, 1])) * scale)
        span = table[i, Col.LENGTH_MAX] - table[i, Col.LENGTH_MIN]
        if span > 0.0:
            big = max(big, abs(b[i, 2] - a[i, 2]) / span)
    return big


@kernel
def solve_row(robot, target, start, params, out, info):
    """One row of a batch (``rows.solve_range``) for a robot (problem.RobotView), by the method that params name."""
    _solve_any(_prepare(robot, start, target, params, out, info))


@entry_kernel
def snapshot_configurations(blob: Array, trace: Array, out: Array) -> None:
    """The configuration (n, 3) of every trace snapshot row into out (rows, n, 3): θ, δ from
    the chain's directions (eqs. 6, 7, 13), δ = 0 where a segment is straight."""
    base, table = read_blob(blob)
    topo = topology(table)
    lim = limits_of(table, topo)
    th = np.zeros(topo.m)
    de = np.zeros(topo.m)
    R = np.empty((3, 3))
    for row in range(trace.shape[0]):
        _J, D, _l, L, S = read_snapshot(trace, row, topo.m)
        for k in range(topo.m):
            th[k] = 0.0
            de[k] = 0.0
        angles_from_chain(base, D, th, de, R)
        cfg_from_params(table, topo, lim, th, de, L, S, out[row])


@parallel_kernel
def forward_tips(blob: Array, cfgs: Array, out: Array) -> None:
    """Tip position and direction (N, 6) of configurations (N, n, 3), in parallel."""
    base, table = read_blob(blob)
    for j in prange(cfgs.shape[0]):
        _tip_row(table, base, cfgs[j], out[j])


@kernel
def _tip_row(table, base, cfg, out):
    frames = forward_frames(table, base, cfg)
    n = table.shape[0]
    for r in range(3):
        out[r] = frames[n, r, 3]
        out[3 + r] = frames[n, r, 2]
