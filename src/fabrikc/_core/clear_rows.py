"""The clearing's problem (``clearing``): its variables, its residual rows and their exact
Jacobian, and the work arrays of one clearing.

The variables of a configuration: per continuum segment its bending vector b = θ(cos δ, sin δ)
(its limit the disc |b| ≤ θ_max), per extensible or feeding segment its length in units of the
robot's reach. The rows are the target's, in length units,

    [p - p*,  reach·(ẑ - ẑ*) with a direction,  reach·(x̂ - x̂*) with a full pose]

and one inequality row per segment, W·max(0, goal - c_i), c_i the clearance of segment i's body
to its nearest sphere (``clearance.segment_clearance``, exact): zero where the body keeps the
goal. Their Jacobian is exact: a segment's rates in its bending vector (``jacobian``), every
frame after it turned and moved with them, and a clearance row through its nearest point q
(the row grows by W n̂·dq, n̂ from q toward the sphere's centre; q's own motion along the
backbone does not change the distance to first order, except at an end that moves with L).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import kernel, leaf_kernel
from .clearance import segment_clearance
from .geometry import frames_after_base, segment_transform
from .jacobian import segment_rates
from .layout import DIRECTION_TOL, Col, Kind, TargetKind
from .lsq import normal_size
from .vec3 import add, cross, mul, norm, sub

__all__ = ["CLEAR_WEIGHT", "ClearTask", "ClearVars", "ClearWork", "clear_vars", "clear_work", "pack", "unpack", "project",
           "pose_rows", "residual_rows", "met", "jacobian"]

#: The weight of a clearance row beside the target's (both lengths).
CLEAR_WEIGHT = 3.0


class ClearTask(NamedTuple):
    """What the rows depend on besides the variables."""

    table: np.ndarray  # (n, N_COLS) the robot table
    base: np.ndarray  # (4, 4) base frame
    target: np.ndarray  # (TARGET_WIDTH,) [p*, ẑ*, x̂*]
    kind: int  # a TargetKind value
    spheres: np.ndarray  # (k, 4) rows [x, y, z, radius]
    body: np.ndarray  # (n,) body radii
    goal: float  # the clearance aimed at, robot units (the margin and a little more)
    margin: float  # the clearance a solution needs, robot units
    tol: float  # the position tolerance, robot units
    scale: float  # the robot's reach: lengths are x·scale, directions weigh as scale


class ClearVars(NamedTuple):
    """The variables of a configuration: segment i's bending vector at x[bend_at[i]:+2]
    (-1: not a continuum segment), its length at x[len_at[i]] (-1: fixed)."""

    bend_at: np.ndarray  # (n,) int
    len_at: np.ndarray  # (n,) int
    nx: int
    lo: np.ndarray  # (nx,) lower bounds of the lengths (-inf for bending components)
    hi: np.ndarray  # (nx,) upper bounds


@kernel
def clear_vars(table, scale):
    """The ClearVars of a robot table; lengths in units of ``scale``."""
    n = table.shape[0]
    at = np.full((2, n), -1, dtype=np.int64)
    nx = 0
    for i in range(n):
        if table[i, Col.KIND] == Kind.CONTINUUM.value:
            at[0, i] = nx
            nx += 2
        if table[i, Col.LENGTH_MAX] > table[i, Col.LENGTH_MIN]:
            at[1, i] = nx
            nx += 1
    bounds = np.full((2, nx), np.inf)
    for j in range(nx):
        bounds[0, j] = -np.inf
    for i in range(n):
        if at[1, i] >= 0:
            bounds[0, at[1, i]] = table[i, Col.LENGTH_MIN] / scale
            bounds[1, at[1, i]] = table[i, Col.LENGTH_MAX] / scale
    return ClearVars(at[0], at[1], nx, bounds[0], bounds[1])


@leaf_kernel
def pack(cv, scale, cfg, x):
    """Configuration (n, 3) -> variables x."""
    for i in range(cfg.shape[0]):
        b = cv.bend_at[i]
        if b >= 0:
            x[b] = cfg[i, 0] * math.cos(cfg[i, 1])
            x[b + 1] = cfg[i, 0] * math.sin(cfg[i, 1])
        if cv.len_at[i] >= 0:
            x[cv.len_at[i]] = cfg[i, 2] / scale


@leaf_kernel
def unpack(cv, scale, x, cfg):
    """Variables x -> configuration (n, 3); δ is kept where θ = 0."""
    for i in range(cfg.shape[0]):
        b = cv.bend_at[i]
        if b >= 0:
            t = math.sqrt(x[b] * x[b] + x[b + 1] * x[b + 1])
            cfg[i, 0] = t
            if t > 0.0:
                cfg[i, 1] = math.atan2(x[b + 1], x[b])
        if cv.len_at[i] >= 0:
            cfg[i, 2] = x[cv.len_at[i]] * scale


@leaf_kernel
def project(cv, table, x):
    """x into the limits: each bending vector into its disc, each length into its range."""
    for i in range(table.shape[0]):
        b = cv.bend_at[i]
        if b >= 0:
            t = math.sqrt(x[b] * x[b] + x[b + 1] * x[b + 1])
            cap = table[i, Col.BEND_WORK]
            if t > cap:
                x[b] *= cap / t
                x[b + 1] *= cap / t
    for j in range(cv.nx):
        x[j] = min(max(x[j], cv.lo[j]), cv.hi[j])


@leaf_kernel
def pose_rows(kind):
    """How many of the rows are the target's: 3, 6 with a direction, 9 with a full pose."""
    if kind == TargetKind.POSE.value:
        return 9
    if kind == TargetKind.DIRECTION.value:
        return 6
    return 3


@leaf_kernel
def residual_rows(task, cv, cw, x, out, frames):
    """The residual rows of x (module docstring) into out; cw.cfg (n, 3) becomes x's
    configuration and ``frames`` (n + 1, 4, 4; frame 0 the base) its frames. Returns
    (position error, the largest direction or x-axis chord)."""
    cfg = cw.cfg
    unpack(cv, task.scale, x, cfg)
    frames_after_base(task.table, cfg, frames, cw.local)
    n = task.table.shape[0]
    t = task.target
    pos = 0.0
    chord = 0.0
    for r in range(3):
        out[r] = frames[n, r, 3] - t[r]
        pos += out[r] * out[r]
    k = pose_rows(task.kind)
    for a in range(1, k // 3):  # a = 1: ẑ (column 2) against ẑ*; a = 2: x̂ (column 0) against x̂*
        col = 2 if a == 1 else 0
        size = 0.0
        for r in range(3):
            d = frames[n, r, col] - t[3 * a + r]
            out[3 * a + r] = task.scale * d
            size += d * d
        chord = max(chord, math.sqrt(size))
    for i in range(n):
        c, _s, _j = segment_clearance(task.table, frames, cfg, i, task.body[i], task.spheres, task.goal)
        out[k + i] = CLEAR_WEIGHT * max(0.0, task.goal - c)
    return math.sqrt(pos), chord


@leaf_kernel
def met(task, err, rows, r):
    """Whether x is a clear solution: the target met (inside half the tolerances, so that the
    caller's own check passes) and every segment clear by half way from the margin to the goal
    (its row at most the weighted half of goal - margin), so that the polish after it, which
    moves the body a little, keeps the margin."""
    pos, chord = err
    if pos > 0.5 * task.tol or chord > 0.25 * DIRECTION_TOL:
        return False
    slack = 0.5 * CLEAR_WEIGHT * (task.goal - task.margin)
    for i in range(pose_rows(task.kind), rows):
        if r[i] > slack:
            return False
    return True


@leaf_kernel
def _rotate(frames, g, v):
    """Frame g's rotation times v (v in frame g's axes -> world)."""
    return (frames[g, 0, 0] * v[0] + frames[g, 0, 1] * v[1] + frames[g, 0, 2] * v[2],
            frames[g, 1, 0] * v[0] + frames[g, 1, 1] * v[1] + frames[g, 1, 2] * v[2],
            frames[g, 2, 0] * v[0] + frames[g, 2, 1] * v[1] + frames[g, 2, 2] * v[2])


@leaf_kernel
def _point(frames, g, v):
    """Frame g's origin plus its rotation times v."""
    return add((frames[g, 0, 3], frames[g, 1, 3], frames[g, 2, 3]), _rotate(frames, g, v))


@leaf_kernel
def _arc_point(task, cw, i, s):
    """The backbone point at arc length s along segment i at x: the end of its partial arc, of
    the same curvature (eq. 1; a straight segment's axis)."""
    curved = task.table[i, Col.KIND] == Kind.CONTINUUM.value and cw.cfg[i, 2] > 0.0
    segment_transform(cw.cfg[i, 0] * s / cw.cfg[i, 2] if curved else 0.0, cw.cfg[i, 1], s, cw.local)
    return _point(cw.fx, i, (cw.local[0, 3], cw.local[1, 3], cw.local[2, 3]))


@leaf_kernel
def _contacts(task, cw, first_row):
    """For every segment whose clearance row is active at x: its nearest sphere's normal n̂ (from
    the backbone point toward the centre: the row grows by W n̂·dq as the point q moves by dq),
    written to cw.near[i, 0:3], the point to cw.near[i, 3:6] and its arc length to cw.near[i, 6]."""
    for i in range(task.table.shape[0]):
        cw.near[i, 6] = -1.0
        if cw.r[first_row + i] <= 0.0:
            continue
        _c, s, j = segment_clearance(task.table, cw.fx, cw.cfg, i, task.body[i], task.spheres, task.goal)
        if j < 0:
            continue
        q = _arc_point(task, cw, i, s)
        d = sub((task.spheres[j, 0], task.spheres[j, 1], task.spheres[j, 2]), q)
        size = norm(d)
        u = mul(1.0 / size, d) if size > 0.0 else (0.0, 0.0, 0.0)
        for a in range(3):
            cw.near[i, a] = u[a]
            cw.near[i, 3 + a] = q[a]
        cw.near[i, 6] = s


@leaf_kernel
def _jacobian_column(task, cw, j, g, turn, move, own):
    """Column j of the Jacobian for a variable of segment g that turns every frame after g's base
    by ``turn`` and moves g's end by ``move``, and moves the point of g's own backbone nearest
    its sphere by ``own`` (all per unit of the variable, in g's base frame's axes)."""
    turn, move, own = _rotate(cw.fx, g, turn), _rotate(cw.fx, g, move), _rotate(cw.fx, g, own)
    n = task.table.shape[0]
    end = (cw.fx[g + 1, 0, 3], cw.fx[g + 1, 1, 3], cw.fx[g + 1, 2, 3])
    dp = add(move, cross(turn, sub((cw.fx[n, 0, 3], cw.fx[n, 1, 3], cw.fx[n, 2, 3]), end)))
    for r in range(3):
        cw.jac[r, j] = dp[r]
    k = pose_rows(task.kind)
    for a in range(1, k // 3):
        col = 2 if a == 1 else 0
        dz = cross(turn, (cw.fx[n, 0, col], cw.fx[n, 1, col], cw.fx[n, 2, col]))
        for r in range(3):
            cw.jac[3 * a + r, j] = task.scale * dz[r]
    for i in range(n):
        if i < g or cw.near[i, 6] < 0.0:
            cw.jac[k + i, j] = 0.0
            continue
        dq = own if i == g else add(move, cross(turn, sub((cw.near[i, 3], cw.near[i, 4], cw.near[i, 5]), end)))
        cw.jac[k + i, j] = CLEAR_WEIGHT * (cw.near[i, 0] * dq[0] + cw.near[i, 1] * dq[1] + cw.near[i, 2] * dq[2])


@leaf_kernel
def _continuum_columns(task, cv, cw, g):
    """The columns of continuum segment g's bending vector (and length, if it extends). Its own
    nearest point keeps its arc length s: the arc up to it bends by b·s/L."""
    b, m, length, s = cv.bend_at[g], cv.len_at[g], cw.cfg[g, 2], cw.near[g, 6]
    bx, by = cw.x[b], cw.x[b + 1]
    rates = segment_rates(bx, by, length)
    ratio = s / length if length > 0.0 and s > 0.0 else 0.0
    part = segment_rates(bx * ratio, by * ratio, s) if ratio > 0.0 else rates
    _jacobian_column(task, cw, b, g, rates.turn_bx, rates.dp_bx, mul(ratio, part.dp_bx))
    _jacobian_column(task, cw, b + 1, g, rates.turn_by, rates.dp_by, mul(ratio, part.dp_by))
    if m < 0:
        return
    if s >= length:  # the end: it moves with L
        own = rates.dp_len
    elif ratio > 0.0:  # a point inside: its share of the bend falls as L grows
        own = mul(-ratio / length, add(mul(bx, part.dp_bx), mul(by, part.dp_by)))
    else:
        own = (0.0, 0.0, 0.0)
    _jacobian_column(task, cw, m, g, (0.0, 0.0, 0.0), mul(task.scale, rates.dp_len), mul(task.scale, own))


@leaf_kernel
def jacobian(task, cv, cw):
    """cw.jac = ∂rows/∂x at cw.x, exact (module docstring; cw.fx, cw.r: the frames and rows
    there). A clearance row counts where it is active, through its nearest point."""
    unpack(cv, task.scale, cw.x, cw.cfg)  # cw.cfg may hold a refused trial's: the rates are x's
    _contacts(task, cw, pose_rows(task.kind))
    for g in range(task.table.shape[0]):
        if cv.bend_at[g] >= 0:
            _continuum_columns(task, cv, cw, g)
        elif cv.len_at[g] >= 0:  # a feed: it slides everything after it along its axis
            along = (0.0, 0.0, task.scale)
            _jacobian_column(task, cw, cv.len_at[g], g, (0.0, 0.0, 0.0), along, along if cw.near[g, 6] >= cw.cfg[g, 2] else (0.0, 0.0, 0.0))


class ClearWork(NamedTuple):
    """The iteration's arrays, for ``rows`` rows and nx variables."""

    x: np.ndarray  # (nx,) the current point
    xt: np.ndarray  # (nx,) a trial point
    dx: np.ndarray  # (nx,) a step
    r: np.ndarray  # (rows,) the rows at x
    rt: np.ndarray  # (rows,) the rows at a trial point
    ru: np.ndarray  # (rows,) the rows a step is computed with (those in force, first ``count`` of them)
    jac: np.ndarray  # (rows, nx) their Jacobian at x
    use: np.ndarray  # (rows, nx) the Jacobian a step is computed with (its rows in force, the active set applied)
    work: np.ndarray  # (k, k + 1), k = min(rows, nx): the normal equations
    cfg: np.ndarray  # (n, 3) the configuration being evaluated
    fx: np.ndarray  # (n + 1, 4, 4) the frames at x (``geometry.forward_frames``' layout)
    ft: np.ndarray  # (n + 1, 4, 4) the frames at a trial point
    near: np.ndarray  # (n, 7) per segment at x: its nearest sphere's normal, the point, its arc length (-1: row inactive)
    local: np.ndarray  # (4, 4) work space of the frames


@kernel
def clear_work(cv, rows, cfg, base):
    """The ClearWork for these variables and rows; its configuration a copy of ``cfg`` (n, 3)."""
    k = normal_size(rows, cv.nx)
    vec = np.empty((3, cv.nx))
    res = np.empty((3, rows))
    jacs = np.empty((2, rows, cv.nx))
    frames = np.empty((2, cfg.shape[0] + 1, 4, 4))
    for r in range(4):
        for c in range(4):
            frames[0, 0, r, c] = frames[1, 0, r, c] = base[r, c]
    return ClearWork(vec[0], vec[1], vec[2], res[0], res[1], res[2], jacs[0], jacs[1], np.empty((k, k + 1)), cfg.copy(), frames[0], frames[1],
                     np.empty((cfg.shape[0], 7)), np.empty((4, 4)))
