"""The Gauss–Newton finish (beyond the paper): damped steps on the same constant-curvature model.

The reaching phases converge linearly; near the target a few Gauss–Newton steps reach
the tolerance faster, and from a shape pinned on a limit they can find the solution
inside. With a target direction the last continuum segment is not a variable: its
θ, δ follow from ẑ* (as in the backward phase, eqs. 6–7), so the tip direction stays
exact; a step that would bend it past its limit is re-aimed with that limit as a
fourth row, pulled back onto the limit along its gradient, and halved only if that fails.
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
from .lsq import broyden_update, step_from
from .varmodel import TipModel, VarModel, Vars, fd_jacobian, pack_vars, tip_of, tip_values, unpack_vars, variables

__all__ = ["FinishSpace", "finish_space", "finish", "FINISH_WINDOW", "FINISH_RHO"]

#: The last bend is steered to stay this far (rad) inside its limit when the limit is active.
LAST_MARGIN = 1e-5
#: Stagnation: every FINISH_WINDOW steps the error must have fallen below FINISH_RHO times its
#: value at the window's start, or the attempt is given up (a run that is going to reach the
#: tolerance does so in a few steps; one stuck in a local minimum on the limits would
#: otherwise spend its whole step budget there).
FINISH_WINDOW = 8
FINISH_RHO = 0.5


class FinishWork(NamedTuple):
    """The finish's arrays, for nx variables."""

    x: np.ndarray  # (nx,) the current point
    xt: np.ndarray  # (nx,) the trial point
    dx: np.ndarray  # (nx,) a step
    f0: np.ndarray  # (4,) values at x: tip position, θ_last
    r: np.ndarray  # (4,) residual at x: tip - p*, θ_last
    r2: np.ndarray  # (4,) a trial's residual
    jac: np.ndarray  # (4, nx) Jacobian of the values at x
    use: np.ndarray  # (4, nx) the Jacobian a step is computed with (active set applied)
    work: np.ndarray  # (max(4, nx), max(4, nx) + 1) the normal equations


class FinishSpace(NamedTuple):
    """The finish's variables and arrays, built once per solve (the target's kind fixes nx)."""

    var: Vars
    fw: FinishWork


@inlined_kernel
def finish_space(lim, has_dir):
    """The FinishSpace for these limits and a target with or without a direction."""
    m = lim.bmax.shape[0]
    var = variables(m - 1 if has_dir and m > 0 else m, lim)  # a straight-only robot (m = 0) is never finished
    nx = var.nx
    kw = max(4, nx)
    vec = np.empty((3, nx))
    rows = np.empty((3, 4))
    jacs = np.empty((8, nx))
    return FinishSpace(var, FinishWork(vec[0], vec[1], vec[2], rows[0], rows[1], rows[2], jacs[0:4], jacs[4:8], np.empty((kw, kw + 1))))


@leaf_kernel
def finish(fs, ch, pb, max_steps, R, rec):
    """Damped Gauss–Newton on the tip position from the chain's (θ, δ, L, S) for the problem
    ``pb``; returns (error, steps, records), every step recorded (``problem.note_step``).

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
    tip_values(model, fw.x, fw.f0)
    err = _residual(fw.f0, tgt, fw.r)
    steps = 0
    if tgt.has_dir and fw.f0[3] > pb.lim.bmax[m - 1] + 1e-12:
        # ẑ* bends the last segment past its limit from here: no feasible start.
        return np.inf, 0, rec
    if var.nx > 0:
        err, steps, rec = _gauss_newton(fs, model, pb, err, max_steps, rec, ch)
    unpack_vars(var, fw.x, ch)
    chain_from_params(pb.base, ch, tgt.has_dir, tgt.z, R)
    return err, steps, rec


@inlined_kernel
def _note(fs, model, pb, err, rec, ch):
    """Record a step: its error, and (when configurations are recorded) the chain at x."""
    if rec.n_hist < pb.out.steps.shape[0]:
        unpack_vars(fs.var, fs.fw.x, ch)
        chain_from_params(pb.base, ch, pb.tgt.has_dir, pb.tgt.z, model.R)
    return note_step(pb, rec, err, ch, model.R)


@leaf_kernel
def _residual(values, tgt, r):
    """r = [tip - p*, θ_last] from the values [tip, θ_last]; returns |tip - p*|."""
    r[0] = values[0] - tgt.p[0]
    r[1] = values[1] - tgt.p[1]
    r[2] = values[2] - tgt.p[2]
    r[3] = values[3]
    return math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])


@inlined_kernel
def _gauss_newton(fs, model, pb, err, max_steps, rec, ch):
    """The finish's iteration from a feasible x; returns (error, steps, records) of the best point (x)."""
    fw = fs.fw
    lim = pb.lim
    tgt = pb.tgt
    last_max = lim.bmax[lim.bmax.shape[0] - 1]
    mu = 1e-4
    fresh = False  # jac is usable at x (measured there, or Broyden-updated to it)
    exact = False  # jac is the finite-difference Jacobian measured at x
    window_err = err
    steps = 0
    while steps < max_steps and err > pb.opts.tol:
        steps += 1
        if not fresh:
            fd_jacobian(VarModel(model, tgt.p, tgt.z, tgt.has_dir, False), fw.x, fw.f0, 4, fw.jac, fw.xt, fw.r2)
            fresh = True
            exact = True
        stop = not _trial(fw, model.var, lim, tgt.has_dir, mu)
        if not stop:
            q, qt = _keep_last_bend(fw, model, lim, tgt.has_dir, tip_of(model, fw.xt))
            e2 = math.sqrt((q[0] - tgt.p[0]) ** 2 + (q[1] - tgt.p[1]) ** 2 + (q[2] - tgt.p[2]) ** 2)
            if e2 < err and not (tgt.has_dir and qt > last_max + 1e-12):
                fw.f0[0] = q[0]
                fw.f0[1] = q[1]
                fw.f0[2] = q[2]
                fw.f0[3] = qt
                _residual(fw.f0, tgt, fw.r2)
                broyden_update(fw.jac, fw.x, fw.xt, fw.r, fw.r2, 4)
                exact = False
                copy1(fw.x, fw.xt, fw.x.shape[0])
                copy1(fw.r, fw.r2, 4)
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
        rec = _note(fs, model, pb, err, rec, ch)
        if stop:
            break
    return err, steps, rec


@inlined_kernel
def _trial(fw, var, lim, has_dir, mu):
    """The trial point xt: a damped step on the position rows, the active set applied, the last
    bend's limit as a fourth row where the step would cross it, projected into the limits."""
    copy2(fw.use, fw.jac)
    if not step_from(fw.use, fw.r, 3, mu, fw.x, fw.xt, fw.dx, fw.work):
        return False
    for j in range(var.nx):
        fw.dx[j] = fw.xt[j] - fw.x[j]  # the step as taken
    if drop_outward(lim, var, fw.x, fw.dx, fw.use, 4) and not step_from(fw.use, fw.r, 3, mu, fw.x, fw.xt, fw.dx, fw.work):
        return False
    if has_dir:
        # The last bend is fixed by ẑ*: if the step would bend it past its limit (to first
        # order), add θ_last = limit - margin as a fourth row, weighted to the size of a length.
        last_max = lim.bmax[lim.bmax.shape[0] - 1]
        dt = 0.0
        for j in range(var.nx):
            dt += fw.use[3, j] * (fw.xt[j] - fw.x[j])
        if fw.r[3] + dt > last_max - LAST_MARGIN:
            for j in range(var.nx):
                fw.use[3, j] *= var.scale
            fw.r2[0] = fw.r[0]
            fw.r2[1] = fw.r[1]
            fw.r2[2] = fw.r[2]
            fw.r2[3] = var.scale * (fw.r[3] - (last_max - LAST_MARGIN))
            if not step_from(fw.use, fw.r2, 4, mu, fw.x, fw.xt, fw.dx, fw.work):
                return False
    project(lim, var, fw.xt)
    return True


@inlined_kernel
def _keep_last_bend(fw, model, lim, has_dir, trial):
    """A trial past the last bend's limit all the same (by the curvature of θ_last along the
    step, which the first-order row cannot see): pull it back onto θ_last = limit - margin
    along the gradient of θ_last (a Newton step on that one equation), less what would push
    a variable on its own limit outwards; halve the step if that fails. Returns (tip, θ_last)."""
    q, qt = trial
    last_max = lim.bmax[lim.bmax.shape[0] - 1]
    var = model.var
    restore = 0
    while has_dir and qt > last_max + 1e-12 and restore < 3:
        restore += 1
        for j in range(var.nx):
            fw.dx[j] = -fw.jac[3, j]
        drop_outward_of(lim, var, fw.xt, fw.dx)
        slope = 0.0  # d θ_last / d(step along dx) = -|g'|² to first order
        for j in range(var.nx):
            slope += fw.jac[3, j] * fw.dx[j]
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
