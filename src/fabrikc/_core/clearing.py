"""Clearing a solution off the obstacles (beyond the paper): a solution that meets its target
but whose body enters a sphere is moved along its self-motion until the body keeps its
clearance, the target kept.

Damped Gauss–Newton (``lsq.damped_step``) on every variable of the configuration: per
continuum segment the bending vector b = θ(cos δ, sin δ) (its limit the disc |b| ≤ θ_max),
per extensible or feeding segment its length in units of the robot's reach. The residual
rows are the target's, in length units,

    [p - p*,  reach·(ẑ - ẑ*) with a direction,  reach·(x̂ - x̂*) with a full pose]

and one inequality row per segment, max(0, goal - c_i), c_i the clearance of segment i's
body to its nearest sphere (``clearance.segment_clearance``, exact): zero where the body
keeps the goal, so a clear segment adds nothing to the step. The rows all vanish exactly at
a clear solution; a redundant robot usually has one next to a colliding one. The Jacobian
is by forward differences (``varmodel.FD_STEP``), refreshed by Broyden updates after
accepted steps and measured anew after a refused step on an updated one (as in the finish);
a variable on its limit keeps only the motions that stay inside it (the active set), and
steps are projected into the limits. The caller verifies what it returns (forward kinematics and
the clearance, computed again).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import entry_kernel, kernel, leaf_kernel
from .arrays import copy1, copy2
from .clearance import segment_clearance
from .entry import checked_target
from .geometry import forward_frames
from .layout import DIRECTION_TOL, TARGET_WIDTH, Col, Fault, Kind, TargetKind, read_blob, read_clear_params
from .lsq import broyden_update, damped_step
from .varmodel import FD_STEP

__all__ = ["clear_configuration"]

#: The first damping (relative to the normal matrix's mean diagonal).
CLEAR_MU = 1e-3
#: The weight of a clearance row beside the target's (both lengths).
CLEAR_WEIGHT = 3.0
#: Stagnation: every CLEAR_WINDOW steps the merit must have fallen below CLEAR_RHO times its
#: value at the window's start.
CLEAR_WINDOW = 8
CLEAR_RHO = 0.9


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
    seg_of: np.ndarray  # (nx,) int: the segment of each variable
    nx: int
    lo: np.ndarray  # (nx,) lower bounds of the lengths (-inf for bending components)
    hi: np.ndarray  # (nx,) upper bounds


@kernel
def _clear_vars(table, scale):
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
    seg_of = np.empty(nx, dtype=np.int64)
    for j in range(nx):
        bounds[0, j] = -np.inf
    for i in range(n):
        if at[0, i] >= 0:
            seg_of[at[0, i]] = i
            seg_of[at[0, i] + 1] = i
        if at[1, i] >= 0:
            seg_of[at[1, i]] = i
            bounds[0, at[1, i]] = table[i, Col.LENGTH_MIN] / scale
            bounds[1, at[1, i]] = table[i, Col.LENGTH_MAX] / scale
    return ClearVars(at[0], at[1], seg_of, nx, bounds[0], bounds[1])


@leaf_kernel
def _pack(cv, scale, cfg, x):
    """Configuration (n, 3) -> variables x."""
    for i in range(cfg.shape[0]):
        b = cv.bend_at[i]
        if b >= 0:
            x[b] = cfg[i, 0] * math.cos(cfg[i, 1])
            x[b + 1] = cfg[i, 0] * math.sin(cfg[i, 1])
        if cv.len_at[i] >= 0:
            x[cv.len_at[i]] = cfg[i, 2] / scale


@leaf_kernel
def _unpack(cv, scale, x, cfg):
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
def _project(cv, table, x):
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
def _pose_rows(kind):
    """How many of the rows are the target's: 3, 6 with a direction, 9 with a full pose."""
    if kind == TargetKind.POSE.value:
        return 9
    if kind == TargetKind.DIRECTION.value:
        return 6
    return 3


@kernel
def _rows(task, cv, x, cfg, out, first):
    """The residual rows of x (module docstring) into out, the clearance rows of segments
    ``first`` on (those before it are left as they are: a variable of segment i moves only
    segments i, i+1, ...); cfg (n, 3) becomes x's configuration. Returns (position error, the
    largest direction or x-axis chord)."""
    _unpack(cv, task.scale, x, cfg)
    frames = forward_frames(task.table, task.base, cfg)
    n = task.table.shape[0]
    t = task.target
    pos = 0.0
    chord = 0.0
    for r in range(3):
        out[r] = frames[n, r, 3] - t[r]
        pos += out[r] * out[r]
    k = _pose_rows(task.kind)
    for a in range(1, k // 3):  # a = 1: ẑ (column 2) against ẑ*; a = 2: x̂ (column 0) against x̂*
        col = 2 if a == 1 else 0
        size = 0.0
        for r in range(3):
            d = frames[n, r, col] - t[3 * a + r]
            out[3 * a + r] = task.scale * d
            size += d * d
        chord = max(chord, math.sqrt(size))
    for i in range(first, n):
        c, _s, _j = segment_clearance(task.table, frames, cfg, i, task.body[i], task.spheres, task.goal)
        out[k + i] = CLEAR_WEIGHT * max(0.0, task.goal - c)
    return math.sqrt(pos), chord


@leaf_kernel
def _met(task, err, rows, r):
    """Whether x is a clear solution: the target met (inside half the tolerances, so that the
    caller's own check passes) and every segment clear by half way from the margin to the goal
    (its row at most the weighted half of goal - margin), so that the polish after it, which
    moves the body a little, keeps the margin."""
    pos, chord = err
    if pos > 0.5 * task.tol or chord > 0.25 * DIRECTION_TOL:
        return False
    slack = 0.5 * CLEAR_WEIGHT * (task.goal - task.margin)
    for i in range(_pose_rows(task.kind), rows):
        if r[i] > slack:
            return False
    return True


@kernel
def _fd_jacobian(task, cv, cw, rows):
    """cw.jac = ∂rows/∂x at cw.x by forward differences (cw.r: the rows there)."""
    for j in range(cv.nx):
        copy1(cw.xt, cw.x, cv.nx)
        cw.xt[j] += FD_STEP
        copy1(cw.rt, cw.r, rows)
        _rows(task, cv, cw.xt, cw.cfg, cw.rt, cv.seg_of[j])
        for i in range(rows):
            cw.jac[i, j] = (cw.rt[i] - cw.r[i]) / FD_STEP


@leaf_kernel
def _merit(r, rows):
    """Σ r_i² over the first ``rows`` rows."""
    acc = 0.0
    for i in range(rows):
        acc += r[i] * r[i]
    return acc


class ClearWork(NamedTuple):
    """The iteration's arrays, for ``rows`` rows and nx variables."""

    x: np.ndarray  # (nx,) the current point
    xt: np.ndarray  # (nx,) a trial point (and the finite differences' work)
    dx: np.ndarray  # (nx,) a step
    r: np.ndarray  # (rows,) the rows at x
    rt: np.ndarray  # (rows,) the rows at a trial point
    jac: np.ndarray  # (rows, nx) their Jacobian at x
    use: np.ndarray  # (rows, nx) the Jacobian a step is computed with (the active set applied)
    work: np.ndarray  # (k, k + 1), k = min(rows, nx): the normal equations
    cfg: np.ndarray  # (n, 3) the configuration being evaluated


@kernel
def _clear_work(cv, rows, cfg):
    """The ClearWork for these variables and rows; its configuration a copy of ``cfg`` (n, 3)."""
    k = max(min(rows, cv.nx), 1)
    vec = np.empty((3, cv.nx))
    res = np.empty((2, rows))
    jacs = np.empty((2, rows, cv.nx))
    return ClearWork(vec[0], vec[1], vec[2], res[0], res[1], jacs[0], jacs[1], np.empty((k, k + 1)), cfg.copy())


@kernel
def _descend(task, cv, cw, rows, max_steps):
    """Damped Gauss–Newton from x to a clear solution; returns (steps, whether met)."""
    err = _rows(task, cv, cw.x, cw.cfg, cw.r, 0)
    merit = _merit(cw.r, rows)
    window = merit
    mu = CLEAR_MU
    steps = 0
    fresh = False  # jac is usable at x (measured there, or Broyden-updated to it)
    exact = False  # jac was measured at x
    while steps < max_steps and cv.nx > 0 and not _met(task, err, rows, cw.r):
        if steps > 0 and steps % CLEAR_WINDOW == 0:
            if merit > CLEAR_RHO * window:
                break  # stuck (a local minimum with the body in contact)
            window = merit
        steps += 1
        if not fresh:
            _fd_jacobian(task, cv, cw, rows)
            fresh = exact = True
        if not _step(task, cv, cw, rows, mu):
            break
        for j in range(cv.nx):
            cw.xt[j] = cw.x[j] + cw.dx[j]
        _project(cv, task.table, cw.xt)
        trial_err = _rows(task, cv, cw.xt, cw.cfg, cw.rt, 0)
        trial = _merit(cw.rt, rows)
        if trial < merit:
            broyden_update(cw.jac, cw.x, cw.xt, cw.r, cw.rt, rows)
            exact = False
            copy1(cw.x, cw.xt, cv.nx)
            copy1(cw.r, cw.rt, rows)
            merit, err = trial, trial_err
            mu = max(0.3 * mu, 1e-12)
        else:
            mu *= 4.0
            fresh = exact  # a refused step on an updated Jacobian: measure it anew
            if mu > 1e8:
                break
    return steps, _met(task, err, rows, cw.r)


@leaf_kernel
def _step(task, cv, cw, rows, mu):
    """The damped step dx at x, computed again without the motions that would push a variable
    on its limit outwards (the active set: a bending vector on its disc's rim keeps only its
    motion along the rim, a length at an end of its range stays there)."""
    copy2(cw.use, cw.jac)
    if not damped_step(cw.use, cw.r, rows, cv.nx, mu, cw.dx, cw.work):
        return False
    dropped = False
    for i in range(task.table.shape[0]):
        b = cv.bend_at[i]
        if b >= 0:
            t = math.sqrt(cw.x[b] ** 2 + cw.x[b + 1] ** 2)
            if t > 0.0 and t >= task.table[i, Col.BEND_WORK] * (1.0 - 1e-9) and cw.x[b] * cw.dx[b] + cw.x[b + 1] * cw.dx[b + 1] > 0.0:
                ux, uy = cw.x[b] / t, cw.x[b + 1] / t
                for r in range(rows):  # J ← J (I - u uᵀ) on this segment's two columns
                    radial = cw.use[r, b] * ux + cw.use[r, b + 1] * uy
                    cw.use[r, b] -= radial * ux
                    cw.use[r, b + 1] -= radial * uy
                dropped = True
        k = cv.len_at[i]
        if k >= 0 and ((cw.x[k] <= cv.lo[k] and cw.dx[k] < 0.0) or (cw.x[k] >= cv.hi[k] and cw.dx[k] > 0.0)):
            for r in range(rows):
                cw.use[r, k] = 0.0
            dropped = True
    return not dropped or damped_step(cw.use, cw.r, rows, cv.nx, mu, cw.dx, cw.work)


@entry_kernel
def clear_configuration(blob: np.ndarray, cfg: np.ndarray, target: np.ndarray, params: np.ndarray, spheres: np.ndarray, body: np.ndarray,
                        out: np.ndarray) -> int:
    """From the configuration ``cfg`` (n, 3), a nearby one that meets ``target`` (TARGET_WIDTH,
    checked and normalized as the solves' are: ``entry.checked_target``) with every segment's
    body ``goal`` clear of the spheres (k, 4), into ``out`` (n, 3); ``params`` (N_CLEAR_PARAMS,):
    ClearParam. Returns the steps taken, negated when no such configuration was reached (``out``
    then holds the last point, or ``cfg`` for a target that fails the check)."""
    base, table = read_blob(blob)
    kind, goal, margin, tol, max_steps = read_clear_params(params)
    aim = np.empty(TARGET_WIDTH)
    if checked_target(target, kind, aim) != Fault.NONE:
        copy2(out, cfg)
        return -1
    scale = 0.0
    for i in range(table.shape[0]):
        scale += table[i, Col.LENGTH_MAX]
    scale = max(scale, 1e-300)
    task = ClearTask(table, base, aim, kind, spheres, body, goal, margin, tol, scale)
    cv = _clear_vars(table, scale)
    rows = _pose_rows(kind) + table.shape[0]
    cw = _clear_work(cv, rows, cfg)
    _pack(cv, scale, cfg, cw.x)
    _project(cv, table, cw.x)
    steps, met = _descend(task, cv, cw, rows, max_steps)
    _unpack(cv, scale, cw.x, cw.cfg)
    for i in range(table.shape[0]):
        for c in range(3):
            out[i, c] = cw.cfg[i, c]
        if out[i, 0] == 0.0:
            out[i, 1] = cfg[i, 1]  # a straight segment keeps its given δ (the trials' last one is arbitrary)
    return steps if met else -max(steps, 1)
