"""Compiled Jacobian baselines on the same model and limits as FABRIKc.

- ``jacobian``: the generalized-inverse Jacobian method the paper compares with
  (Section IV): x ← x + J⁺ e on the full tip pose, steps capped, limits
  enforced by projection. No line search, no damping beyond a tiny
  singularity-robust term.
- ``dls``: damped least squares / Levenberg–Marquardt on the same residual,
  with adaptive damping, accept/reject, an active set at the limits and, with
  more variables than residuals, Broyden updates of the Jacobian between its
  measurements — the honest rival.

Variables are those of the Gauss–Newton finish (``_polish``): a bending vector
b = θ(cos δ, sin δ) per continuum segment (limit: a disc), extensible lengths
and variable straight gaps in units of the robot's reach. The residual is
e = [p - p*, w (ẑ - ẑ*)] with w the reach (direction in length units), or the
position alone for position-only targets. Jacobian by forward differences.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._kernels import cfg_from_params, chain_layout, params_from_cfg
from ._polish import _damped_step, _project, _tip_x, broyden_update, length_bounds, pack, unpack, variables

METHOD_JACOBIAN = 2
METHOD_DLS = 3

_FD_STEP = 1e-7
_MAX_STEP = 0.3  # jacobian: cap on |Δx| per iteration (rad, or reach units)
_DIR_TOL = 1e-6  # stop when the direction is this close (rad), as the solution check requires


@njit(cache=True, error_model="numpy")
def _residual(x, ext_pos, var_pos, base, tp, tz, has_dir, L, S, scale, R, e):
    """Fill e with the pose residual; return (position error, direction error)."""
    m = L.shape[0]
    px, py, pz, _t = _tip_x(x, m, ext_pos, var_pos, base, 0.0, 0.0, 0.0, False, L, S, scale, R)
    e[0] = px - tp[0]
    e[1] = py - tp[1]
    e[2] = pz - tp[2]
    pos = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    ang = 0.0
    if has_dir:
        e[3] = scale * (R[0, 2] - tz[0])
        e[4] = scale * (R[1, 2] - tz[1])
        e[5] = scale * (R[2, 2] - tz[2])
        cx = R[1, 2] * tz[2] - R[2, 2] * tz[1]
        cy = R[2, 2] * tz[0] - R[0, 2] * tz[2]
        cz = R[0, 2] * tz[1] - R[1, 2] * tz[0]
        dot = R[0, 2] * tz[0] + R[1, 2] * tz[1] + R[2, 2] * tz[2]
        ang = math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), dot)
    return pos, ang


@njit(cache=True, error_model="numpy")
def baseline_kernel(table, base, tp, tz, has_dir, init_cfg, tol, max_iter, method, hist):
    """Solve one target with ``jacobian`` or ``dls``; same outputs as ``solve_kernel``."""
    n = table.shape[0]
    m, cidx, gap_of, gmin, gmax = chain_layout(table)
    bmax = np.empty(m)
    Lmin = np.empty(m)
    Lmax = np.empty(m)
    for k in range(m):
        bmax[k] = table[cidx[k], 3]
        Lmin[k] = table[cidx[k], 1]
        Lmax[k] = table[cidx[k], 2]
    th = np.zeros(m)
    de = np.zeros(m)
    L = np.zeros(m)
    S = np.zeros(m + 1)
    params_from_cfg(table, init_cfg, cidx, gap_of, gmin, gmax, th, de, L, S)
    ext_pos, var_pos, nx, scale = variables(m, Lmin, Lmax, gmin, gmax)
    lo, hi = length_bounds(nx, ext_pos, var_pos, Lmin, Lmax, gmin, gmax, scale)
    x = np.empty(nx)
    pack(x, m, ext_pos, var_pos, th, de, L, S, scale)
    _project(x, m, bmax, lo, hi)
    rows = 6 if has_dir else 3
    R = np.empty((3, 3))
    e = np.zeros(6)
    e2 = np.zeros(6)
    jac = np.zeros((6, nx))
    dx = np.zeros(nx)
    xt = np.empty(nx)
    kmax = max(rows, nx)
    work = np.empty((kmax, kmax + 1))
    pos, ang = _residual(x, ext_pos, var_pos, base, tp, tz, has_dir, L, S, scale, R, e)
    cost = 0.0
    for i in range(rows):
        cost += e[i] * e[i]
    nh = hist.shape[0]
    n_hist = 0
    if nh > 0:
        hist[0] = pos
        n_hist = 1
    # With more variables than residuals (position targets, long robots) DLS measures the
    # Jacobian less often: Broyden updates after accepted steps, measured anew after a
    # refused Broyden step or a poor one (the cost not below a quarter). A measurement costs
    # nx residuals there; with as many residuals as variables (three-segment pose) measuring
    # at every iteration was faster.
    broyden = method == METHOD_DLS and nx > rows
    jx = np.zeros((6, nx))  # with broyden, the Jacobian at x: measured, or Broyden-updated
    have_jx = False
    measured = False
    it = 0
    lam = 1e-3
    while it < max_iter and not (pos <= tol and (not has_dir or ang <= _DIR_TOL)) and nx > 0:
        it += 1
        if have_jx:
            jac[:, :] = jx  # the step's copy, which the active set edits
        else:
            for j in range(nx):
                for i in range(nx):
                    xt[i] = x[i]
                xt[j] += _FD_STEP
                _residual(xt, ext_pos, var_pos, base, tp, tz, has_dir, L, S, scale, R, e2)
                for i in range(rows):
                    jac[i, j] = (e2[i] - e[i]) / _FD_STEP
            measured = True
            if broyden:
                have_jx = True
                jx[:, :] = jac
        if method == METHOD_DLS:
            # active set: variables on a limit that the step pushes outwards lose that freedom
            if not _damped_step(jac, e, rows, nx, lam, dx, work):
                break
            for k in range(m):
                t = math.sqrt(x[2 * k] ** 2 + x[2 * k + 1] ** 2)
                if t >= bmax[k] * (1.0 - 1e-9) and t > 0.0:
                    n0 = x[2 * k] / t
                    n1 = x[2 * k + 1] / t
                    if dx[2 * k] * n0 + dx[2 * k + 1] * n1 > 0.0:
                        for i in range(rows):
                            proj = jac[i, 2 * k] * n0 + jac[i, 2 * k + 1] * n1
                            jac[i, 2 * k] -= proj * n0
                            jac[i, 2 * k + 1] -= proj * n1
            for j in range(2 * m, nx):
                if (x[j] <= lo[j] and dx[j] < 0.0) or (x[j] >= hi[j] and dx[j] > 0.0):
                    for i in range(rows):
                        jac[i, j] = 0.0
            if not _damped_step(jac, e, rows, nx, lam, dx, work):
                break
        else:
            if not _damped_step(jac, e, rows, nx, 1e-9, dx, work):
                break
            norm = 0.0
            for j in range(nx):
                norm += dx[j] * dx[j]
            norm = math.sqrt(norm)
            if norm > _MAX_STEP:
                for j in range(nx):
                    dx[j] *= _MAX_STEP / norm
        for j in range(nx):
            xt[j] = x[j] + dx[j]
        _project(xt, m, bmax, lo, hi)
        p2, a2 = _residual(xt, ext_pos, var_pos, base, tp, tz, has_dir, L, S, scale, R, e2)
        c2 = 0.0
        for i in range(rows):
            c2 += e2[i] * e2[i]
        if method != METHOD_DLS or c2 < cost:
            if broyden:
                broyden_update(jx, x, xt, e, e2, rows)
                measured = False
                if c2 > 0.25 * cost:
                    have_jx = False
            for j in range(nx):
                x[j] = xt[j]
            for i in range(rows):
                e[i] = e2[i]
            cost = c2
            pos = p2
            ang = a2
            lam = max(lam * 0.3, 1e-12)
        elif broyden and not measured:
            have_jx = False  # a refused Broyden step: measure the Jacobian, damping as it was
        else:
            lam *= 10.0
            if lam > 1e8:
                break
        if n_hist < nh:
            hist[n_hist] = pos
            n_hist += 1
    unpack(x, m, ext_pos, var_pos, th, de, L, S, scale)
    cfg = np.empty((n, 3))
    cfg_from_params(table, cidx, gap_of, gmin, gmax, th, de, L, S, cfg)
    info = np.empty(5)
    info[0] = it
    info[1] = pos
    info[2] = 0.0
    info[3] = 0.0
    info[4] = n_hist
    return cfg, info
