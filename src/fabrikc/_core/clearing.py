"""Clearing a solution off the obstacles (beyond the paper): a solution that meets its target
but whose body enters a sphere is moved along its self-motion until the body keeps its
clearance, the target kept.

Damped Gauss–Newton (``lsq.damped_step``) on the clearing's rows (``clear_rows``: the target's,
and one inequality row per segment, zero where its body keeps the goal, so a clear segment adds
nothing to the step and is left out of its normal equations). The rows all vanish exactly at a
clear solution; a redundant robot usually has one next to a colliding one. Their exact Jacobian
is computed anew after every accepted step; where a step and half of it both fail, the Jacobian
is kept and the step damped more. A variable on its limit keeps only the motions that stay
inside it (the active set), and steps are projected into the limits. The caller verifies what
it returns (forward kinematics and the clearance, computed again).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import entry_kernel, kernel, leaf_kernel
from .arrays import copy1, copy2
from .clear_rows import ClearTask, clear_vars, clear_work, jacobian, met, pack, pose_rows, project, residual_rows, unpack
from .entry import checked_target
from .layout import TARGET_WIDTH, Col, Fault, read_blob, read_clear_params
from .lsq import damped_step, normal_size

__all__ = ["clear_configuration", "prepare"]

#: The first damping (relative to the normal matrix's mean diagonal).
CLEAR_MU = 1e-3
#: Stagnation: every CLEAR_WINDOW steps the merit must have fallen below CLEAR_RHO times its
#: value at the window's start.
CLEAR_WINDOW = 8
CLEAR_RHO = 0.9


@leaf_kernel
def _merit(r, rows):
    """Σ r_i² over the first ``rows`` rows."""
    acc = 0.0
    for i in range(rows):
        acc += r[i] * r[i]
    return acc


@leaf_kernel
def _copy_frames(to, frm):
    """Frames 1.. of ``frm`` into ``to`` (frame 0, the base, is the same in both)."""
    for i in range(1, to.shape[0]):
        for r in range(4):
            for c in range(4):
                to[i, r, c] = frm[i, r, c]


@kernel
def _descend(task, cv, cw, rows, max_steps):
    """Damped Gauss–Newton from x to a clear solution; returns (steps, whether met)."""
    err = residual_rows(task, cv, cw, cw.x, cw.r, cw.fx)
    merit = _merit(cw.r, rows)
    window = merit
    mu = CLEAR_MU
    steps = 0
    stale = True  # jac is not yet the Jacobian at x
    while steps < max_steps and cv.nx > 0 and not met(task, err, rows, cw.r):
        if steps > 0 and steps % CLEAR_WINDOW == 0:
            if merit > CLEAR_RHO * window:
                break  # stuck (a local minimum with the body in contact)
            window = merit
        steps += 1
        if stale:
            jacobian(task, cv, cw)
            stale = False
        if not _step(task, cv, cw, rows, mu):
            break
        trial, trial_err = _trial(task, cv, cw, rows, 1.0)
        if not trial < merit:  # the full step overshot: half of it, before damping more
            trial, trial_err = _trial(task, cv, cw, rows, 0.5)
        if trial < merit:
            copy1(cw.x, cw.xt, cv.nx)
            copy1(cw.r, cw.rt, rows)
            _copy_frames(cw.fx, cw.ft)
            merit, err = trial, trial_err
            mu = max(0.3 * mu, 1e-12)
            stale = True
        else:
            mu *= 4.0  # refused: the same Jacobian, more damping
            if mu > 1e8:
                break
    return steps, met(task, err, rows, cw.r)


@leaf_kernel
def _trial(task, cv, cw, rows, share):
    """The trial point x + share·dx, projected into the limits, into cw.xt, its rows into cw.rt
    and its frames into cw.ft: (its merit, its errors as ``residual_rows`` gives them)."""
    for j in range(cv.nx):
        cw.xt[j] = cw.x[j] + share * cw.dx[j]
    project(cv, task.table, cw.xt)
    err = residual_rows(task, cv, cw, cw.xt, cw.rt, cw.ft)
    return _merit(cw.rt, rows), err


@leaf_kernel
def _rows_in_force(task, cv, cw, rows):
    """The rows of a step into cw.use and cw.ru: the target's, and the clearance rows of the
    segments short of the goal (a clear segment's row and its Jacobian's are zero: they would
    only enlarge the normal equations). Returns their count."""
    first = pose_rows(task.kind)
    count = 0
    for r in range(rows):
        if r < first or cw.r[r] > 0.0:
            for j in range(cv.nx):
                cw.use[count, j] = cw.jac[r, j]
            cw.ru[count] = cw.r[r]
            count += 1
    return count


@leaf_kernel
def _step(task, cv, cw, rows, mu):
    """The damped step dx at x on the rows in force, computed again without the motions that
    would push a variable on its limit outwards (the active set: a bending vector on its disc's
    rim keeps only its motion along the rim, a length at an end of its range stays there)."""
    count = _rows_in_force(task, cv, cw, rows)
    # The rows left out are zero with zero Jacobian rows: the normal matrix's trace is that of
    # all the rows, so damped_step's λ = mu·trace/normal_size is all the rows' λ with this mu.
    mu *= normal_size(count, cv.nx) / normal_size(rows, cv.nx)
    if not damped_step(cw.use, cw.ru, count, cv.nx, mu, cw.dx, cw.work):
        return False
    dropped = False
    for i in range(task.table.shape[0]):
        b = cv.bend_at[i]
        if b >= 0:
            t = math.sqrt(cw.x[b] ** 2 + cw.x[b + 1] ** 2)
            if t > 0.0 and t >= task.table[i, Col.BEND_WORK] * (1.0 - 1e-9) and cw.x[b] * cw.dx[b] + cw.x[b + 1] * cw.dx[b + 1] > 0.0:
                ux, uy = cw.x[b] / t, cw.x[b + 1] / t
                for r in range(count):  # J ← J (I - u uᵀ) on this segment's two columns
                    radial = cw.use[r, b] * ux + cw.use[r, b + 1] * uy
                    cw.use[r, b] -= radial * ux
                    cw.use[r, b + 1] -= radial * uy
                dropped = True
        k = cv.len_at[i]
        if k >= 0 and ((cw.x[k] <= cv.lo[k] and cw.dx[k] < 0.0) or (cw.x[k] >= cv.hi[k] and cw.dx[k] > 0.0)):
            for r in range(count):
                cw.use[r, k] = 0.0
            dropped = True
    return not dropped or damped_step(cw.use, cw.ru, count, cv.nx, mu, cw.dx, cw.work)


@kernel
def prepare(table, base, aim, params, spheres, body, cfg):
    """(the ClearTask, ClearVars, ClearWork and row count) of clearing ``cfg`` towards ``aim``
    (``params``: ClearParam); x = cfg's variables, projected into the limits."""
    kind, goal, margin, tol, _max_steps = read_clear_params(params)
    scale = 0.0
    for i in range(table.shape[0]):
        scale += table[i, Col.LENGTH_MAX]
    scale = max(scale, 1e-300)
    task = ClearTask(table, base, aim, kind, spheres, body, goal, margin, tol, scale)
    cv = clear_vars(table, scale)
    rows = pose_rows(kind) + table.shape[0]
    cw = clear_work(cv, rows, cfg, base)
    pack(cv, scale, cfg, cw.x)
    project(cv, table, cw.x)
    return task, cv, cw, rows


@entry_kernel
def clear_configuration(blob: np.ndarray, cfg: np.ndarray, target: np.ndarray, params: np.ndarray, spheres: np.ndarray, body: np.ndarray,
                        out: np.ndarray) -> int:
    """From the configuration ``cfg`` (n, 3), a nearby one that meets ``target`` (TARGET_WIDTH,
    checked and normalized as the solves' are: ``entry.checked_target``) with every segment's
    body ``goal`` clear of the spheres (k, 4), into ``out`` (n, 3); ``params`` (N_CLEAR_PARAMS,):
    ClearParam. Returns the steps taken, negated when no such configuration was reached (``out``
    then holds the last point, or ``cfg`` for a target that fails the check)."""
    base, table = read_blob(blob)
    kind, _goal, _margin, _tol, max_steps = read_clear_params(params)
    aim = np.empty(TARGET_WIDTH)
    if checked_target(target, kind, aim) != Fault.NONE:
        copy2(out, cfg)
        return -1
    task, cv, cw, rows = prepare(table, base, aim, params, spheres, body, cfg)
    steps, met = _descend(task, cv, cw, rows, max_steps)
    unpack(cv, task.scale, cw.x, cw.cfg)
    for i in range(table.shape[0]):
        for c in range(3):
            out[i, c] = cw.cfg[i, c]
        if out[i, 0] == 0.0:
            out[i, 1] = cfg[i, 1]  # a straight segment keeps its given δ (the trials' last one is arbitrary)
    return steps if met else -max(steps, 1)

