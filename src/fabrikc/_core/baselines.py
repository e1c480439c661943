"""The compiled Jacobian baselines on the same model and limits as FABRIKc (beyond the paper).

- ``jacobian``: the generalized-inverse Jacobian method the paper compares with
  (Section IV): x ← x + J⁺ e on the full tip pose, steps capped, limits enforced by
  projection. No line search, no damping beyond a tiny singularity-robust term.
- ``dls``: damped least squares / Levenberg–Marquardt on the same residual, with
  adaptive damping, accept/reject, an active set at the limits and, with more
  variables than residuals, Broyden updates of the Jacobian between its
  measurements: the honest rival, and FABRIKc's own least-squares escape.

Variables are the toolkit's (``varmodel.Vars``), every bend free; the residual is
``varmodel.pose_residual``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import inlined_kernel, kernel, leaf_kernel
from .arrays import copy1, copy2, fill1, fill2
from .chain import Chain, cfg_from_params, chain_from_params, chain_in, chain_sizes, params_from_cfg
from .problem import note_step
from .constraints import drop_outward, project
from .layout import KernelInfo, MethodCode, Unreachable
from .lsq import broyden_update, damped_step
from .varmodel import TipModel, VarModel, Vars, fd_jacobian, pack_vars, pose_residual, unpack_vars, variables

__all__ = ["BaselineSpace", "baseline_space", "solve_baseline", "run_baseline"]

_MAX_STEP = 0.3  # jacobian: cap on |Δx| per iteration (rad, or reach units)
_DIR_TOL = 1e-6  # stop when the direction is this close (rad), as the solution check requires


class BaselineWork(NamedTuple):
    x: np.ndarray  # (nx,)
    xt: np.ndarray  # (nx,) trial
    dx: np.ndarray  # (nx,) step
    e: np.ndarray  # (6,) residual at x
    e2: np.ndarray  # (6,) residual at the trial
    jac: np.ndarray  # (6, nx) the step's Jacobian (the active set edits it)
    jx: np.ndarray  # (6, nx) with Broyden updates: the Jacobian at x
    work: np.ndarray  # (k, k+1) normal equations


class BaselineSpace(NamedTuple):
    """A baseline's chain, frame, variables and arrays, built once per solve."""

    ch: Chain
    R: np.ndarray  # (3, 3)
    var: Vars
    bw: BaselineWork


@inlined_kernel
def baseline_space(lim, has_dir):
    """The BaselineSpace for these limits (every bend free) and a target with or without a direction."""
    m = lim.bmax.shape[0]
    var = variables(m, lim)
    nx = var.nx
    kmax = max(6 if has_dir else 3, nx)
    cf, cr = chain_sizes(m)
    flat = np.zeros(cf + 3 * nx + 12)
    rows = np.zeros((cr + 3, 3))
    ch, f, r = chain_in(flat, 0, rows, 0, m)
    jacs = np.zeros((12, nx))
    work = BaselineWork(flat[f : f + nx], flat[f + nx : f + 2 * nx], flat[f + 2 * nx : f + 3 * nx], flat[f + 3 * nx : f + 3 * nx + 6],
                        flat[f + 3 * nx + 6 : f + 3 * nx + 12], jacs[0:6], jacs[6:12], np.empty((kmax, kmax + 1)))
    return BaselineSpace(ch, rows[r : r + 3], var, work)


@kernel
def run_baseline(pb, start, rec):
    """:func:`solve_baseline` in a space of its own, built here (for a caller without one:
    the FABRIKc strategy's rare least-squares escape)."""
    return solve_baseline(pb, baseline_space(pb.lim, pb.tgt.has_dir), start, rec)


@leaf_kernel
def solve_baseline(pb, bs, start, rec):
    """Solve the problem with ``jacobian`` or ``dls`` (pb.opts.method) from ``start`` (n, 3)
    into pb.out; records (``problem.note_step``) the start, if nothing is recorded yet, and
    every iteration. ``bs``: :func:`baseline_space`. Returns (KernelInfo, records)."""
    ch = bs.ch
    bw = bs.bw
    fill1(bw.dx, 0.0)  # every run starts as from fresh arrays
    fill1(bw.e, 0.0)
    fill1(bw.e2, 0.0)
    fill2(bw.jac, 0.0)
    fill2(bw.jx, 0.0)
    params_from_cfg(pb.table, pb.topo, pb.lim, start, ch)
    pack_vars(bs.var, ch, bw.x)
    project(pb.lim, bs.var, bw.x)
    model = VarModel(TipModel(bs.var, pb.base, (0.0, 0.0, 0.0), ch.L, ch.S, bs.R), pb.tgt.p, pb.tgt.z, pb.tgt.has_dir, True, False, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    it, rec = _iterate(bs, model, pb, 6 if pb.tgt.has_dir else 3, rec)
    unpack_vars(bs.var, bw.x, ch)
    cfg_from_params(pb.table, pb.topo, pb.lim, ch.th, ch.de, ch.L, ch.S, pb.out.cfg)
    return KernelInfo(it, 0, 0, rec.n_hist, rec.n_trace, Unreachable.NO.value), rec


@inlined_kernel
def _note(bs, pb, pos, rec):
    """Record an iteration: its position error, and (when configurations are recorded) the chain at x."""
    if rec.n_hist < pb.out.steps.shape[0]:
        unpack_vars(bs.var, bs.bw.x, bs.ch)
        chain_from_params(pb.base, bs.ch, False, pb.tgt.z, bs.R)
    return note_step(pb, rec, pos, bs.ch, bs.R)


@inlined_kernel
def _iterate(bs, model, pb, rows, rec):
    """The baseline's iteration from x; returns (iterations, records)."""
    bw = bs.bw
    opts = pb.opts
    x = bw.x
    nx = x.shape[0]
    dls = opts.method == MethodCode.DLS
    pos, ang = pose_residual(model, x, bw.e)
    cost = 0.0
    for i in range(rows):
        cost += bw.e[i] * bw.e[i]
    if rec.n_hist == 0:
        rec = _note(bs, pb, pos, rec)
    # With more variables than residuals (position targets, long robots) DLS measures the
    # Jacobian less often: Broyden updates after accepted steps, measured anew after a
    # refused Broyden step or a poor one (the cost not below a quarter). A measurement costs
    # nx residuals there; with as many residuals as variables (three-segment pose) measuring
    # at every iteration was faster.
    broyden = dls and nx > rows
    have_jx = False
    measured = False
    it = 0
    lam = 1e-3
    while it < opts.max_iter and not (pos <= opts.tol and (not model.has_dir or ang <= _DIR_TOL)) and nx > 0:
        it += 1
        if have_jx:
            copy2(bw.jac, bw.jx)
        else:
            fd_jacobian(model, x, bw.e, rows, bw.jac, bw.xt, bw.e2)
            measured = True
            if broyden:
                have_jx = True
                copy2(bw.jx, bw.jac)
        stop = not _step(bw, model.tip.var, pb.lim, rows, lam, dls)
        if not stop:
            for j in range(nx):
                bw.xt[j] = x[j] + bw.dx[j]
            project(pb.lim, model.tip.var, bw.xt)
            p2, a2 = pose_residual(model, bw.xt, bw.e2)
            c2 = 0.0
            for i in range(rows):
                c2 += bw.e2[i] * bw.e2[i]
            if not dls or c2 < cost:
                if broyden:
                    broyden_update(bw.jx, x, bw.xt, bw.e, bw.e2, rows)
                    measured = False
                    if c2 > 0.25 * cost:
                        have_jx = False
                copy1(x, bw.xt, nx)
                copy1(bw.e, bw.e2, rows)
                cost = c2
                pos = p2
                ang = a2
                lam = max(lam * 0.3, 1e-12)
            elif broyden and not measured:
                have_jx = False  # a refused Broyden step: measure the Jacobian, damping as it was
            else:
                lam *= 10.0
                stop = lam > 1e8
        rec = _note(bs, pb, pos, rec)
        if stop:
            break
    return it, rec


@inlined_kernel
def _step(bw, var, lim, rows, lam, dls):
    """The step dx: damped with the active set (dls), or J⁺e capped in length (jacobian)."""
    if dls:
        # the active set: variables on a limit that the step pushes outwards lose that freedom
        if not damped_step(bw.jac, bw.e, rows, var.nx, lam, bw.dx, bw.work):
            return False
        if drop_outward(lim, var, bw.x, bw.dx, bw.jac, rows):
            return damped_step(bw.jac, bw.e, rows, var.nx, lam, bw.dx, bw.work)
        return True
    if not damped_step(bw.jac, bw.e, rows, var.nx, 1e-9, bw.dx, bw.work):
        return False
    norm = 0.0
    for j in range(var.nx):
        norm += bw.dx[j] * bw.dx[j]
    norm = math.sqrt(norm)
    if norm > _MAX_STEP:
        for j in range(var.nx):
            bw.dx[j] *= _MAX_STEP / norm
    return True
