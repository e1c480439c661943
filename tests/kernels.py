"""Python-callable shims of internal kernels, for the tests of the numerical pieces.

The core's internal kernels have no CPython wrapper (they are only called from other
kernels); each shim here is a small jitted function that calls one of them. Not cached:
numba would key a shim's cache on this file alone and run a stale copy of the kernel.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from fabrikc._core import chain, clear_rows, clearance, clearing, constraints, geometry, jacobian, problem, proofs, shell, target
from fabrikc._core.layout import TARGET_WIDTH, MethodCode, SolveOptions, read_blob


@njit
def sinc(x):
    return geometry.sinc(x)


@njit
def one_minus_cos_over(theta):
    return geometry.one_minus_cos_over(theta)


@njit
def link_factor(theta):
    return geometry.link_factor(theta)


@njit
def link_slope(theta):
    return geometry.link_slope(theta)


@njit
def pair_unreachable(table, base, p, z, tol):
    topo = chain.topology(table)
    lim = constraints.limits_of(table, topo)
    tgt = target.Target(p, z, True, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), False)
    return proofs.pair_unreachable(table, topo, lim, base, tgt, tol)


@njit
def _problem(blob, p, z, tol):
    """The Problem of a robot blob and a target with a direction (world frame)."""
    robot = problem.view_of(blob)
    n = robot.table.shape[0]
    out = problem.Outputs(np.zeros((n, 3)), np.empty(0), np.empty((0, 1)), np.empty((0, n, 3)))
    tgt = target.Target(p, z, True, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), False)
    return problem.problem_of(robot, tgt, SolveOptions(tol, 1000, MethodCode.FABRIKC.value, 0.0), out)


@njit
def shell_unreachable(blob, p, z, tol):
    return shell.shell_unreachable(_problem(blob, p, z, tol))


@njit
def wrist_unreachable(blob, p, z, tol):
    return proofs.wrist_unreachable(_problem(blob, p, z, tol))


@njit
def segment_transform(theta, delta, length, out):
    geometry.segment_transform(theta, delta, length, out)


@njit
def bend_frame(R, ct, st, cd, sd):
    geometry.bend_frame(R, ct, st, cd, sd)


@njit
def bend_of_direction(wx, wy, wz, de_old):
    return geometry.bend_of_direction((wx, wy, wz), de_old)


@njit
def segment_clearance(table, base, cfg, i, body, spheres, cutoff):
    return clearance.segment_clearance(table, geometry.forward_frames(table, base, cfg), cfg, i, body, spheres, cutoff)


@njit
def bend_factors(theta):
    return jacobian.bend_factors(theta)


@njit
def _linearized(blob, cfg, target, params, spheres, body):
    """The clearing prepared at ``cfg`` with its rows and their Jacobian formed (the target taken
    as given: unit direction and x axis): (task, cv, cw, rows)."""
    base, table = read_blob(blob)
    aim = np.empty(TARGET_WIDTH)
    for i in range(TARGET_WIDTH):
        aim[i] = target[i]
    task, cv, cw, rows = clearing.prepare(table, base, aim, params, spheres, body, cfg)
    clear_rows.residual_rows(task, cv, cw, cw.x, cw.r, cw.fx)
    clear_rows.jacobian(task, cv, cw)
    return task, cv, cw, rows


@njit
def clearing_rows(blob, cfg, target, params, spheres, body, rows_out, jac_out):
    """The clearing's rows at ``cfg`` and their Jacobian in its variables (``clear_rows.jacobian``);
    returns nx (the target taken as given: unit direction and x axis)."""
    task, cv, cw, rows = _linearized(blob, cfg, target, params, spheres, body)
    for i in range(rows):
        rows_out[i] = cw.r[i]
        for j in range(cv.nx):
            jac_out[i, j] = cw.jac[i, j]
    return cv.nx


@njit
def clearing_step(blob, cfg, target, params, spheres, body, mu, dx_out):
    """The clearing's damped step at ``cfg`` (``clearing._step``, its rows in force only) into
    dx_out; returns (nx, whether its normal equations were solved) (the target taken as given:
    unit direction and x axis)."""
    task, cv, cw, rows = _linearized(blob, cfg, target, params, spheres, body)
    solved = clearing._step(task, cv, cw, rows, mu)
    for j in range(cv.nx):
        dx_out[j] = cw.dx[j]
    return cv.nx, solved
