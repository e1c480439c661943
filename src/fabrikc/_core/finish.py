"""The Gauss–Newton finish (beyond the paper): damped steps on the same constant-curvature model.

The reaching phases converge linearly; near the target a few Gauss–Newton steps reach
the tolerance faster, and from a shape pinned on a limit they can find the solution
inside. With a target direction the last continuum segment is not a variable: its
θ, δ follow from ẑ* (as in the backward phase, eqs. 6–7), so the tip direction stays
exact; a step that would bend it past its limit is re-aimed with that limit as a
fourth row, pulled back onto the limit along its gradient, and halved only if that fails.

With a full-pose target the roll ψ about ẑ* (``target.roll_error``) is one more row, after
the position's, weighted by ROLL_WEIGHT × the robot's reach: the phases meet p* and ẑ*,
and the finish turns the shape along its self-motion onto the roll. Steps are then
accepted on |[p - p*, ROLL_WEIGHT·reach·ψ]|, and the attempt ends when both the position
and the roll (ROLL_TOL) are met.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import inlined_kernel, leaf_kernel
from .arrays import copy1, copy2
from .chain import chain_from_params
from .problem import note_step
from .constraints import drop_outward, drop_outward_of, project
from .layout import ROLL_TOL
from .lsq import broyden_update, step_from
from .target import roll_error
from .varmodel import TipModel, VarModel, Vars, fd_jacobian, model_values, pack_vars, tip_of, unpack_vars, variables

__all__ = ["FinishSpace", "finish_space", "finish", "goal_error", "last_row", "FINISH_WINDOW", "FINISH_RHO"]

#: The last bend is steered to stay this far (rad) inside its limit when the limit is active.
LAST_MARGIN = 1e-5
#: Stagnation: every FINISH_WINDOW steps the error must have fallen below FINISH_RHO times its
#: value at the window's start, or the attempt is given up (a run that is going to reach the
#: tolerance does so in a few steps; one stuck in a local minimum on the limits would
#: otherwise spend its whole step budget there).
FINISH_WINDOW = 8
FINISH_RHO = 0.5
#: The roll's row is ROLL_WEIGHT·reach·ψ (a length, beside the position's rows).
ROLL_WEIGHT = 0.3
#: The first damping of a finish with a roll (1e-4 without): its first full step, which
#: turns the shape along the self-motion, overshoots more often than a position step.
ROLL_MU = 1e-2


class FinishWork(NamedTuple):
    """The finish's arrays, for nx variables."""

    x: np.ndarray  # (nx,) the current point
    xt: np.ndarray  # (nx,) the trial point
    dx: np.ndarray  # (nx,) a step
    f0: np.ndarray  # (w,) values at x: tip position, (ψ,) θ_last (row ``last_row``); w = 4, 5 with a roll
    r: np.ndarray  # (w,) residual at x: tip - p*, (ROLL_WEIGHT·reach·ψ,) θ_last
    r2: np.ndarray  # (w,) a trial's residual
    jac: np.ndarray  # (w, nx) Jacobian of the values at x
    use: np.ndarray  # (w, nx) the Jacobian a step is computed with (active set applied)
    work: np.ndarray  # (max(w, nx), max(w, nx) + 1) the normal equations


class FinishSpace(NamedTuple):
    """The finish's variables and arrays, built once per solve (the target's kind fixes nx)."""

    var: Vars
    fw: FinishWork


@inlined_kernel
def finish_space(lim, has_dir, has_roll):
    """The FinishSpace for these limits and a target with or without a direction (and a roll)."""
    m = lim.bmax.shape[0]
    var = variables(m - 1 if has_dir and m > 0 else m, lim)  # a straight-only robot (m = 0) is never finished
    nx = var.nx
    w = 5 if has_roll else 4  # the values: position, (roll,) θ_last
    kw = max(w, nx)
    vec = np.empty((3, nx))
    rows = np.empty((3, w))
    jacs = np.empty((2 * w, nx))
    return FinishSpace(var, FinishWork(vec[0], vec[1], vec[2], rows[0], rows[1], rows[2], jacs[0:w], jacs[w : 2 * w], np.empty((kw, kw + 1))))


@inlined_kernel
def last_row(tgt):
    """The row of θ_last among the values (after the position's, and the roll's with a pose)."""
    return 4 if tgt.has_roll else 3


@leaf_kernel
def goal_error(pos, psi, tgt, tol):
    """The error a solve is judged by: the position error, or with a full pose
    max(pos, |ψ|·tol/ROLL_TOL), which is ≤ tol exactly when both are met."""
    if tgt.has_roll:
        return max(pos, abs(psi) * tol / ROLL_TOL)
    return pos


@leaf_kernel
def finish(fs, ch, pb, max_steps, R, rec):
    """Damped Gauss–Newton on the tip position (and roll) from the chain's (θ, δ, L, S) for the
    problem ``pb``; returns (error (:func:`goal_error`), steps, records), every step recorded
    (``problem.note_step``).

    Steps are projected into the limits, with an active set; the Jacobian is by
    forward differences, refreshed by Broyden updates after accepted steps and measured
    anew after a refused Broyden step. On return (θ, δ, L, S) and the chain (l, J, D)
    are those of the best point; from an infeasible start (the last bend past its limit)
    nothing is changed and the error returned is +inf. ``fs``: :func:`finish_space`.
    """
    m = ch.th.shape[0]
    tgt = pb.tgt
    var = fs.var
    fw = fs.fw
    pack_vars(var, ch, fw.x)
    project(pb.lim, var, fw.x)
    model = TipModel(var, pb.base, tgt.z, ch.L, ch.S, R)
    model_values(VarModel(model, tgt.p, tgt.z, tgt.has_dir, False, tgt.has_roll, tgt.x, tgt.y), fw.x, fw.f0)
    err = _residual(fw.f0, tgt, var.scale, fw.r)
    steps = 0
    if tgt.has_dir and fw.f0[last_row(tgt)] > pb.lim.bfull[m - 1] + 1e-12:
        # ẑ* bends the last segment past its limit from here: no feasible start.
        return np.inf, 0, rec
    if var.nx > 0:
        err, steps, rec = _gauss_newton(fs, model, pb, err, max_steps, rec, ch)
    unpack_vars(var, fw.x, ch)
    chain_from_params(pb.base, ch, tgt.has_dir, tgt.z, R)
    return _goal_of(err, fw, tgt, var.scale, pb.opts.tol), steps, rec


@inlined_kernel
def _goal_of(err, fw, tgt, scale, tol):
    """The :func:`goal_error` at x, whose merit is err: err itself without a roll (the
    position error), else from the residual fw.r at x."""
    if not tgt.has_roll:
        return err
    r = fw.r
    pos = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    return goal_error(pos, r[3] / (ROLL_WEIGHT * scale), tgt, tol)


@inlined_kernel
def _note(fs, model, pb, err, rec, ch):
    """Record a step: its error, and (when configurations are recorded) the chain at x."""
    if rec.n_hist < pb.out.steps.shape[0]:
        unpack_vars(fs.var, fs.fw.x, ch)
        chain_from_params(pb.base, ch, pb.tgt.has_dir, pb.tgt.z, model.R)
    return note_step(pb, rec, err, ch, model.R)


@leaf_kernel
def _residual(values, tgt, scale, r):
    """r = [tip - p*, θ_last] from the values [tip, θ_last], or with the roll [tip - p*,
    scale·ψ, θ_last] from [tip, ψ, θ_last]; returns the merit |[tip - p*, scale·ψ]|."""
    r[0] = values[0] - tgt.p[0]
    r[1] = values[1] - tgt.p[1]
    r[2] = values[2] - tgt.p[2]
    if tgt.has_roll:
        r[3] = ROLL_WEIGHT * scale * values[3]
        r[4] = values[4]
        return math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3])
    r[3] = values[3]
    return math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])


@leaf_kernel
def _gauss_newton(fs, model, pb, err, max_steps, rec, ch):
    """The finish's iteration from a feasible x (merit err); returns (merit, steps, records) of
    the best point (x, its residual fw.r). A kernel of its own, not inlined: see
    ``_jit.inlined_kernel`` on the compile time of inlining a large body."""
    fw = fs.fw
    lim = pb.lim
    tgt = pb.tgt
    last_max = lim.bfull[lim.bfull.shape[0] - 1]
    lr = last_row(tgt)
    mu = ROLL_MU if tgt.has_roll else 1e-4
    fresh = False  # jac is usable at x (measured there, or Broyden-updated to it)
    exact = False  # jac is the finite-difference Jacobian measured at x
    window_err = err
    steps = 0
    while steps < max_steps and _goal_of(err, fw, tgt, model.var.scale, pb.opts.tol) > pb.opts.tol:
        steps += 1
        if not fresh:
            fd_jacobian(VarModel(model, tgt.p, tgt.z, tgt.has_dir, False, tgt.has_roll, tgt.x, tgt.y), fw.x, fw.f0, lr + 1, fw.jac, fw.xt, fw.r2)
            fresh = True
            exact = True
        stop = not _trial(fw, model.var, lim, tgt, mu)
        if not stop:
            q, qt = _keep_last_bend(fw, model, lim, tgt, tip_of(model, fw.xt))
            psi = roll_error(model.R, tgt.x, tgt.y) if tgt.has_roll else 0.0  # R: the trial's tip frame
            w = ROLL_WEIGHT * model.var.scale * psi
            e2 = math.sqrt((q[0] - tgt.p[0]) ** 2 + (q[1] - tgt.p[1]) ** 2 + (q[2] - tgt.p[2]) ** 2 + w * w)
            if e2 < err and not (tgt.has_dir and qt > last_max + 1e-12):
                fw.f0[0] = q[0]
                fw.f0[1] = q[1]
                fw.f0[2] = q[2]
                fw.f0[3] = psi
                fw.f0[lr] = qt
                _residual(fw.f0, tgt, model.var.scale, fw.r2)
                broyden_update(fw.jac, fw.x, fw.xt, fw.r, fw.r2, lr + 1)
                exact = False
                copy1(fw.x, fw.xt, fw.x.shape[0])
                copy1(fw.r, fw.r2, lr + 1)
                err = e2
                mu = max(mu * 0.2, 1e-12)
            else:
                mu *= 8.0
                # A refused Broyden step: measure the Jacobian anew (one measured at x stays
                # valid, so a refused step from it only damps harder).
                fresh = fresh and exact
                stop = mu > 1e6
            if not stop and steps % FINISH_WINDOW == 0:
                stop = err > FINISH_RHO * window_err
                window_err = err
        rec = _note(fs, model, pb, _goal_of(err, fw, tgt, model.var.scale, pb.opts.tol), rec, ch)
        if stop:
            break
    return err, steps, rec


@inlined_kernel
def _trial(fw, var, lim, tgt, mu):
    """The trial point xt: a damped step on the position rows (and the roll's), the active set
    applied, the last bend's limit as one more row where the step would cross it, projected
    into the limits."""
    lr = last_row(tgt)
    copy2(fw.use, fw.jac)
    if not step_from(fw.use, fw.r, lr, mu, fw.x, fw.xt, fw.dx, fw.work):
        return False
    for j in range(var.nx):
        fw.dx[j] = fw.xt[j] - fw.x[j]  # the step as taken
    if drop_outward(lim, var, fw.x, fw.dx, fw.use, lr + 1) and not step_from(fw.use, fw.r, lr, mu, fw.x, fw.xt, fw.dx, fw.work):
        return False
    if tgt.has_dir:
        # The last bend is fixed by ẑ*: if the step would bend it past its limit (to first
        # order), add θ_last = limit - margin as a row, weighted to the size of a length.
        last_max = lim.bfull[lim.bfull.shape[0] - 1]
        dt = 0.0
        for j in range(var.nx):
            dt += fw.use[lr, j] * (fw.xt[j] - fw.x[j])
        if fw.r[lr] + dt > last_max - LAST_MARGIN:
            for j in range(var.nx):
                fw.use[lr, j] *= var.scale
            for i in range(lr):
                fw.r2[i] = fw.r[i]
            fw.r2[lr] = var.scale * (fw.r[lr] - (last_max - LAST_MARGIN))
            if not step_from(fw.use, fw.r2, lr + 1, mu, fw.x, fw.xt, fw.dx, fw.work):
                return False
    project(lim, var, fw.xt)
    return True


@inlined_kernel
def _keep_last_bend(fw, model, lim, tgt, trial):
    """A trial past the last bend's limit all the same (by the curvature of θ_last along the
    step, which the first-order row cannot see): pull it back onto θ_last = limit - margin
    along the gradient of θ_last (a Newton step on that one equation), less what would push
    a variable on its own limit outwards; halve the step if that fails. Returns (tip, θ_last),
    model.R the tip frame of the trial."""
    q, qt = trial
    last_max = lim.bfull[lim.bfull.shape[0] - 1]
    var = model.var
    lr = last_row(tgt)
    has_dir = tgt.has_dir
    restore = 0
    while has_dir and qt > last_max + 1e-12 and restore < 3:
        restore += 1
        for j in range(var.nx):
            fw.dx[j] = -fw.jac[lr, j]
        drop_outward_of(lim, var, fw.xt, fw.dx)
        slope = 0.0  # d θ_last / d(step along dx) = -|g'|² to first order
        for j in range(var.nx):
            slope += fw.jac[lr, j] * fw.dx[j]
        if not slope < 0.0:
            break
        f = (qt - (last_max - LAST_MARGIN)) / -slope
        for j in range(var.nx):
            fw.xt[j] += f * fw.dx[j]
        project(lim, var, fw.xt)
        q, qt = tip_of(model, fw.xt)
    back = 0
    while has_dir and qt > last_max + 1e-12 and back < 6:  # still past the limit: shorten
        back += 1
        for j in range(var.nx):
            fw.xt[j] = 0.5 * (fw.x[j] + fw.xt[j])
        q, qt = tip_of(model, fw.xt)
    return q, qt
