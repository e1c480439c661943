"""Path tracking (beyond the paper): a waypoint solved from the last waypoint's solution by
Gauss–Newton steps that keep to the target, towards the nearest solution, the bends pulled
towards straight in proportion to the target's motion.

A redundant robot meets a pose with a whole family of shapes; a control loop following a
path should move along that family as little as it can. From the last solution u₀, in
range-normalized coordinates u (``_path.bend_coordinates``, the steps' metric: bend vectors b / θ_max,
lengths / their range), a waypoint solves

    min |u - u*|²  subject to  r(u) = 0 and the limits,   u* = u₀ with its bends b₀ / (1 + β),

that is min |u - u₀|² + β|b|² up to a constant. r are the target's rows: the tip position
p - p*, and with a direction reach·(ẑ·e₁, ẑ·e₂) (e₁, e₂ ⟂ ẑ*), and with a full pose reach·ψ
(the roll, ``target.roll_error``). The nearest solution alone (β = 0) drifts onto the bending
limits, where the self-motion runs out and the shape must then jump (on the benchmark's
paths the nearest solution by scipy's SLSQP moved 3.6× the path's own largest step); the
pull keeps the bends away from them. It is proportional to how far the target has moved
from the last solution's tip, the rows at the start:

    β = min(TRACK_PULL · |r(u₀)| / reach, TRACK_PULL_CAP),

so that a path is pulled as much per unit of its length however finely it is sampled (a
fixed pull per waypoint outweighs a slow motion), and a target that holds still leaves the
robot as it is. β is read from the start alone: no state is carried from waypoint to
waypoint that could feed on itself.

Each step is the equality-constrained least-squares step of the linearized rows (the
Jacobian A by forward differences, ``varmodel``), with d = u* - u:

    du = d + Aᵀ (A Aᵀ + λ I)⁻¹ (-r - A d),

a row added for every limit the step would cross (a bend's radial component held on its
disc, a length on its bound). The waypoint is met when the rows are within half the
tolerances and the step has come to rest; otherwise (a singular shape, a limit too many,
TRACK_STEPS spent) the caller solves it from u₀ with the whole solver. Holding a limit leaves
one dimension less of self-motion, and the solution on the limit may lie far along it (as
may the pulled optimum from a strongly bent start): an answer that moves more than
TRACK_GUARD × the last waypoint's step is compared with damped least squares' from u₀, the
nearer kept (``entry.path_row``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import inlined_kernel, leaf_kernel
from .arrays import copy1
from .chain import Chain, chain_in, chain_sizes, cfg_from_params, params_from_cfg
from .constraints import project
from .layout import DIRECTION_TOL
from .lsq import broyden_update, damped_step
from .target import roll_error
from .varmodel import FD_STEP, TipModel, Vars, pack_vars, tip_of, unpack_vars, variables
from .vec3 import across, dot

__all__ = ["TRACK_PULL", "TRACK_PULL_CAP", "TRACK_STEPS", "TRACK_REST", "TRACK_GUARD", "TRACK_GUARD_FLOOR", "TrackSpace", "track_space", "track", "self_motion"]

#: The pull of the bends towards straight per unit of the target's motion (its rows' norm
#: over the reach): β = TRACK_PULL · |r(u₀)| / reach. The gain is the one that kept the step
#: goal on the most paths held out from the benchmark's (BENCHMARKS.md, issue notes).
TRACK_PULL = 1.0
#: The most β: a waypoint far from the last solution (a first one far from ``initial``, a
#: target that jumps) is pulled no harder than a path's fast waypoints are.
TRACK_PULL_CAP = 0.05
#: Steps per waypoint before the whole solver takes over.
TRACK_STEPS = 8
#: A step (L∞, normalized coordinates) below which the waypoint's optimum is reached.
TRACK_REST = 1e-3
#: A path's waypoint that moves more than TRACK_GUARD × the last waypoint's step (or than
#: TRACK_GUARD_FLOOR, the larger) is compared with damped least squares' nearest answer:
#: where the tracker holds a limit its self-motion is one dimension less, and the solution
#: it lands on can lie far along it; and where the pulled optimum lies far along the
#: self-motion (a strongly bent start, a direction that turns fast), the nearer answer is
#: kept waypoint after waypoint. At 2× the pulled answer is taken only within twice the last
#: step; with a looser guard the steps creep up until it passes as one step of over twice
#: the path's own largest.
TRACK_GUARD = 2.0
TRACK_GUARD_FLOOR = 1e-3
#: λ relative to the trace of A Aᵀ: a regularization, not a damping.
_LAMBDA = 1e-12


class TrackSpace(NamedTuple):
    """The tracker's variables (every bend free: ``varmodel.Vars`` with nb = m) and arrays."""

    var: Vars
    ch: Chain
    R: np.ndarray  # (3, 3) the tip frame after tip_of
    last: np.ndarray  # (1,) the path's last waypoint's step (entry.path_row), -1 before the first
    w: np.ndarray  # (nx,) u = w·x: 1/θ_max per bend component, reach/range per length
    x: np.ndarray  # (nx,) the variables
    u: np.ndarray  # (nx,) x in normalized coordinates (w·x)
    un: np.ndarray  # (nx,) the same after a step
    goal: np.ndarray  # (nx,) u*
    xt: np.ndarray  # (nx,) work
    d: np.ndarray  # (nx,) u* - u
    held: np.ndarray  # (nx,) 1.0 where a limit row holds the component (a bend's first, or a length)
    r: np.ndarray  # (6,) the rows at x
    rt: np.ndarray  # (6,) the rows at a column's trial point
    a: np.ndarray  # (6 + nx, nx) the rows' Jacobian in u, then one row per active limit
    rhs: np.ndarray  # (6 + nx,) A d - (the rows' targets)
    work: np.ndarray  # (6 + nx, 7 + nx) the normal equations


class TrackTarget(NamedTuple):
    """The target as rows: p*, the basis e₁, e₂ normal to ẑ*, x̂*, ŷ* of a pose, and how many rows."""

    p: tuple[float, float, float]
    e1: tuple[float, float, float]
    e2: tuple[float, float, float]
    x: tuple[float, float, float]
    y: tuple[float, float, float]
    rows: int  # 3 (position), 5 (with a direction), 6 (a full pose)


@inlined_kernel
def track_space(lim):
    """The TrackSpace for these limits."""
    m = lim.bmax.shape[0]
    var = variables(m, lim)
    nx = var.nx
    cf, cr = chain_sizes(m)
    ch, _f, _r = chain_in(np.zeros(cf), 0, np.zeros((cr, 3)), 0, m)
    vec = np.empty((8, nx))
    rows = np.empty((2, 6))
    return TrackSpace(var, ch, np.empty((3, 3)), np.full(1, -1.0), vec[0], vec[1], vec[2], vec[3], vec[4], vec[5], vec[6], vec[7], rows[0], rows[1],
                      np.empty((6 + nx, nx)), np.empty(6 + nx), np.empty((6 + nx, 7 + nx)))


@leaf_kernel
def self_motion(ts, tgt):
    """Whether the robot has more variables than the target has rows: a family of shapes that
    meet it, for the tracker to choose along. Without one a waypoint's solutions are isolated,
    and the branch a path is on goes on at the nearest (``entry.path_row``)."""
    return ts.var.nx > _row_count(tgt)


@leaf_kernel
def _row_count(tgt):
    """The target's rows: 3 (a position), 5 (with a direction), 6 (a full pose)."""
    return 6 if tgt.has_roll else (5 if tgt.has_dir else 3)


@leaf_kernel
def _target_rows(tgt):
    """The TrackTarget of a Target."""
    e1, e2 = across(tgt.z)
    return TrackTarget(tgt.p, e1, e2, tgt.x, tgt.y, _row_count(tgt))


@leaf_kernel
def _rows(model, tt, x, out):
    """The target's rows at variables x into out[:tt.rows]; returns the position error."""
    p, _t = tip_of(model, x)
    R = model.R
    for i in range(3):
        out[i] = p[i] - tt.p[i]
    scale = model.var.scale
    if tt.rows > 3:
        tz = (R[0, 2], R[1, 2], R[2, 2])
        out[3] = scale * dot(tz, tt.e1)
        out[4] = scale * dot(tz, tt.e2)
    if tt.rows > 5:
        out[5] = scale * roll_error(R, tt.x, tt.y)
    return math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])


@leaf_kernel
def _jacobian(ts, model, tt):
    """ts.a[:rows] = ∂r/∂u at ts.x by forward differences (ts.r: the rows there)."""
    nx = ts.x.shape[0]
    for j in range(nx):
        copy1(ts.xt, ts.x, nx)
        ts.xt[j] += FD_STEP
        _rows(model, tt, ts.xt, ts.rt)
        for i in range(tt.rows):
            ts.a[i, j] = (ts.rt[i] - ts.r[i]) / (FD_STEP * ts.w[j])


@leaf_kernel
def _limit_row(ts, k, row):
    """Row ``row`` of A: bend k's radial component held on its disc (|u_k| = 1). False for a
    bend too close to straight to have a direction."""
    var = ts.var
    u0 = ts.x[2 * k] * ts.w[2 * k]
    u1 = ts.x[2 * k + 1] * ts.w[2 * k + 1]
    t = math.sqrt(u0 * u0 + u1 * u1)
    if not t > 1e-9:
        return False
    for j in range(var.nx):
        ts.a[row, j] = 0.0
    ts.a[row, 2 * k] = u0 / t
    ts.a[row, 2 * k + 1] = u1 / t
    ts.rhs[row] = ts.a[row, 2 * k] * ts.d[2 * k] + ts.a[row, 2 * k + 1] * ts.d[2 * k + 1] - (1.0 - t)
    return True


@leaf_kernel
def _bound_row(ts, j, bound, row):
    """Row ``row`` of A: variable j (a length) held on ``bound`` (variable units)."""
    for c in range(ts.var.nx):
        ts.a[row, c] = 0.0
    ts.a[row, j] = 1.0
    ts.rhs[row] = ts.d[j] - (bound - ts.x[j]) * ts.w[j]


@leaf_kernel
def _crossed(ts, lim, j, du):
    """Whether the step du (normalized) takes variable component j (the first of a bend's two,
    or a length) past its limit."""
    var = ts.var
    if j < 2 * var.nb:
        k = j // 2
        b0 = ts.x[2 * k] + du[2 * k] / ts.w[2 * k]
        b1 = ts.x[2 * k + 1] + du[2 * k + 1] / ts.w[2 * k + 1]
        return b0 * b0 + b1 * b1 > lim.bmax[k] * lim.bmax[k]
    x = ts.x[j] + du[j] / ts.w[j]
    return x < var.lo[j] or x > var.hi[j]


@leaf_kernel
def _step(ts, lim, tt):
    """The step du (normalized) into ts.xt from d (ts.d) and the rows' Jacobian (ts.a[:rows]), a row added
    for every limit it crosses until it crosses none; False if singular or out of rows."""
    var = ts.var
    nx = var.nx
    n = tt.rows
    for i in range(n):
        acc = 0.0
        for j in range(nx):
            acc += ts.a[i, j] * ts.d[j]
        ts.rhs[i] = acc + ts.r[i]
    for j in range(nx):
        ts.held[j] = 0.0
    for _pass in range(nx + 1):
        if n > nx or not damped_step(ts.a, ts.rhs, n, nx, _LAMBDA, ts.xt, ts.work):
            return False
        for j in range(nx):
            ts.xt[j] += ts.d[j]
        added = n
        for j in range(nx):
            if (j >= 2 * var.nb or j % 2 == 0) and ts.held[j] == 0.0 and n < nx + 6 and _crossed(ts, lim, j, ts.xt):
                ts.held[j] = 1.0
                if j < 2 * var.nb:
                    if not _limit_row(ts, j // 2, n):
                        return False
                else:
                    _bound_row(ts, j, var.hi[j] if ts.x[j] + ts.xt[j] / ts.w[j] > var.hi[j] else var.lo[j], n)
                n += 1
        if n == added:
            return True
    return False


@leaf_kernel
def _begin(pb, ts, start):
    """x, u and the weights w from the start (n, 3)."""
    var = ts.var
    params_from_cfg(pb.table, pb.topo, pb.lim, start, ts.ch)
    pack_vars(var, ts.ch, ts.x)
    for k in range(var.nb):
        ts.w[2 * k] = 1.0 / pb.lim.bmax[k]
        ts.w[2 * k + 1] = 1.0 / pb.lim.bmax[k]
    for j in range(2 * var.nb, var.nx):
        ts.w[j] = 1.0 / (var.hi[j] - var.lo[j])
    for j in range(var.nx):
        ts.u[j] = ts.x[j] * ts.w[j]


@leaf_kernel
def _goal(ts, merit):
    """u* into ts.goal: u₀ with its bends pulled by β (the module's docstring) for rows of norm
    ``merit`` at u₀ (robot units, as the reach ts.var.scale)."""
    var = ts.var
    pull = min(TRACK_PULL * merit / var.scale, TRACK_PULL_CAP)
    for j in range(var.nx):
        ts.goal[j] = ts.u[j] / (1.0 + pull if j < 2 * var.nb else 1.0)


@leaf_kernel
def track(pb, ts, start):
    """Solve pb's target from ``start`` (n, 3), the last waypoint's solution, by the tracker's
    steps into pb.out.cfg; returns (met, steps). pb.out.cfg is written only when met. For a
    robot with self-motion (:func:`self_motion`): ``entry.path_row`` solves the others.

    The Jacobian is measured at the first step and after a step that did not halve the
    rows' norm; Broyden's update refreshes it otherwise (``lsq.broyden_update``)."""
    var = ts.var
    nx = var.nx
    tt = _target_rows(pb.tgt)
    _begin(pb, ts, start)
    model = TipModel(var, pb.base, (0.0, 0.0, 1.0), ts.ch.L, ts.ch.S, ts.R)
    _rows(model, tt, ts.x, ts.r)
    merit = _norm(ts.r, tt.rows)
    _goal(ts, merit)
    measure = True
    for it in range(TRACK_STEPS):
        if measure:
            _jacobian(ts, model, tt)
        for j in range(nx):
            ts.d[j] = ts.goal[j] - ts.u[j]
        if not _step(ts, pb.lim, tt):
            return False, it + 1
        rest = 0.0
        for j in range(nx):
            rest = max(rest, abs(ts.xt[j]))
            ts.x[j] += ts.xt[j] / ts.w[j]
        project(pb.lim, var, ts.x)  # a limit held as a row is met to first order only
        for j in range(nx):
            ts.un[j] = ts.x[j] * ts.w[j]
        copy1(ts.rt, ts.r, tt.rows)
        pos = _rows(model, tt, ts.x, ts.r)
        if rest <= TRACK_REST and _met(ts, tt, pos, pb.opts.tol, var.scale):
            unpack_vars(var, ts.x, ts.ch)
            cfg_from_params(pb.table, pb.topo, pb.lim, ts.ch.th, ts.ch.de, ts.ch.L, ts.ch.S, pb.out.cfg)
            return True, it + 1
        before = merit
        merit = _norm(ts.r, tt.rows)
        measure = merit > 0.5 * before
        if not measure:
            broyden_update(ts.a, ts.u, ts.un, ts.rt, ts.r, tt.rows)
        copy1(ts.u, ts.un, nx)
    return False, TRACK_STEPS


@leaf_kernel
def _norm(r, rows):
    acc = 0.0
    for i in range(rows):
        acc += r[i] * r[i]
    return math.sqrt(acc)


@leaf_kernel
def _met(ts, tt, pos, tol, scale):
    """Whether the rows ts.r are within half of every tolerance."""
    if not pos <= 0.5 * tol:
        return False
    for i in range(3, tt.rows):
        if not abs(ts.r[i]) <= 0.5 * DIRECTION_TOL * scale:
            return False
    return True
