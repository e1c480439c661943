"""Compiled FABRIKc solver: the reaching phases (Section III), the limit-aware
variant, the damped Gauss–Newton finish and the restart driver.

See ``_kernels`` for the joint-chain layout (J, D, l, L, S arrays).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._baselines import METHOD_DLS, baseline_kernel
from ._polish import polish
from ._kernels import (
    LINK_CAP,
    METHOD_FABRIKC,
    _bend,
    _clamp_cone,
    _clamp_two_cones,
    _clip,
    angles_from_chain,
    cfg_from_params,
    chain_from_params,
    chain_layout,
    chain_reach,
    link_factor,
    params_from_cfg,
)


# Stall detection: every _WINDOW iterations of one run, the error must have
# fallen below _RHO times its value at the window's start. (Reaching beyond a few
# iterations only happens while the error is above the Gauss–Newton switch, i.e.
# when the phases are caught on the limits: a short window costs nothing else.)
_WINDOW = 4
_RHO = 0.5
# Damped Gauss–Newton finish: at most this many steps per attempt.
_POLISH_STEPS = 60
# A start within the Gauss–Newton switch of the target is finished by Gauss–Newton at
# once if some segment is bent at least this much (rad).
_WARM_MIN_BEND = 0.1
# Restarts that first pull bends pinned on their limits inwards (by 4%·q·restart).
_PULL_RESTARTS = 4
# At every restart, damped least squares (the dls baseline, at most _DLS_ITER iterations) is
# tried from the start of the run that stalled.
_DLS_ITER = 100


@njit(cache=True, inline="always", error_model="numpy")
def forward_phase(base, tp, tz, has_dir, limited, bmax, cosb, sinb, Lmin, Lmax, gmin, gmax, th, L, S, l, J, D):
    """Forward reaching phase (Section III, eqs. 5, 7, 3, 9, 10; Fig. 3b–f).

    The tip is put on the target (p_ne = p*, ẑ_ne = ẑ*) and the chain is pulled
    back segment by segment towards the old joints; the base drifts. With
    ``limited`` the free normal of every joint is clamped into the cone of its
    bending limit around the fixed normal. A prismatic (or any variable) gap
    takes the length that leaves the next joint where it was (Section IV-B);
    the base gap takes the length that corrects the drift along the base axis
    (Fig. 7b).
    """
    m = th.shape[0]
    if has_dir:
        D[m, 0] = tz[0]
        D[m, 1] = tz[1]
        D[m, 2] = tz[2]
    else:
        ux = tp[0] - J[m - 1, 0]
        uy = tp[1] - J[m - 1, 1]
        uz = tp[2] - J[m - 1, 2]
        un = math.sqrt(ux * ux + uy * uy + uz * uz)
        if un > 1e-300:
            D[m, 0] = ux / un
            D[m, 1] = uy / un
            D[m, 2] = uz / un
    if gmax[m] > gmin[m]:
        a = (tp[0] - J[m - 1, 0]) * D[m, 0] + (tp[1] - J[m - 1, 1]) * D[m, 1] + (tp[2] - J[m - 1, 2]) * D[m, 2]
        S[m] = _clip(a - l[m - 1], gmin[m], gmax[m])
    qx = tp[0] - S[m] * D[m, 0]
    qy = tp[1] - S[m] * D[m, 1]
    qz = tp[2] - S[m] * D[m, 2]
    for k in range(m - 1, -1, -1):
        ex = D[k + 1, 0]
        ey = D[k + 1, 1]
        ez = D[k + 1, 2]
        if Lmax[k] > Lmin[k]:  # extensible: the length that keeps the joint's depth
            g = link_factor(min(th[k], LINK_CAP))
            ldes = (qx - J[k, 0]) * ex + (qy - J[k, 1]) * ey + (qz - J[k, 2]) * ez
            L[k] = _clip(ldes / g, Lmin[k], Lmax[k])
            l[k] = L[k] * g
        jx = qx - l[k] * ex  # eq. (5)
        jy = qy - l[k] * ey
        jz = qz - l[k] * ez
        if k > 0:
            ux = jx - J[k - 1, 0]  # eqs. (9), (10)
            uy = jy - J[k - 1, 1]
            uz = jz - J[k - 1, 2]
            un = math.sqrt(ux * ux + uy * uy + uz * uz)
            if un > 1e-300:
                ux /= un
                uy /= un
                uz /= un
            else:
                ux, uy, uz = ex, ey, ez
            if limited:
                if k == 1:
                    ux, uy, uz = _clamp_two_cones(
                        ux, uy, uz, ex, ey, ez, bmax[k], cosb[k], sinb[k], D[0, 0], D[0, 1], D[0, 2], bmax[0], cosb[0], sinb[0]
                    )
                else:
                    ux, uy, uz = _clamp_cone(ux, uy, uz, ex, ey, ez, cosb[k], sinb[k])
        else:
            ux = D[0, 0]
            uy = D[0, 1]
            uz = D[0, 2]
        t, g = _bend(ux, uy, uz, ex, ey, ez, LINK_CAP)  # eqs. (7), (3)
        th[k] = t
        l[k] = L[k] * g
        J[k, 0] = qx - l[k] * ex  # eq. (5)
        J[k, 1] = qy - l[k] * ey
        J[k, 2] = qz - l[k] * ez
        if k > 0:
            D[k, 0] = ux
            D[k, 1] = uy
            D[k, 2] = uz
        bx = J[k, 0] - l[k] * ux
        by = J[k, 1] - l[k] * uy
        bz = J[k, 2] - l[k] * uz
        if k > 0:
            if gmax[k] > gmin[k]:
                a = (bx - J[k - 1, 0]) * ux + (by - J[k - 1, 1]) * uy + (bz - J[k - 1, 2]) * uz
                S[k] = _clip(a - l[k - 1], gmin[k], gmax[k])
            qx = bx - S[k] * ux
            qy = by - S[k] * uy
            qz = bz - S[k] * uz
        elif gmax[0] > gmin[0]:
            a = (bx - base[0, 3]) * D[0, 0] + (by - base[1, 3]) * D[0, 1] + (bz - base[2, 3]) * D[0, 2]
            S[0] = _clip(a, gmin[0], gmax[0])


@njit(cache=True, inline="always", error_model="numpy")
def backward_phase(base, tp, tz, has_dir, limited, bmax, cosb, sinb, Lmin, Lmax, gmin, gmax, th, L, S, l, J, D):
    """Backward reaching phase (Section III, eqs. 4, 7, 3, 11, 12; Fig. 3g–i).

    The base goes back to the robot's base and the chain is pushed out towards
    the joints of the forward phase; the last normal is ẑ* (exact tip direction).
    With ``limited``, the free normal is clamped into its bending cone and, for
    the second-to-last joint, also into the cone of the last one around ẑ*, so
    the last segment's limit holds too. Returns the tip position: after this
    phase the chain is exactly the forward kinematics of (θ, δ, L, S).
    """
    m = th.shape[0]
    bx = base[0, 3] + S[0] * D[0, 0]
    by = base[1, 3] + S[0] * D[0, 1]
    bz = base[2, 3] + S[0] * D[0, 2]
    px = bx
    py = by
    pz = bz
    for k in range(m):
        dx = D[k, 0]
        dy = D[k, 1]
        dz = D[k, 2]
        if Lmax[k] > Lmin[k]:
            g = link_factor(min(th[k], LINK_CAP))
            ldes = (J[k, 0] - bx) * dx + (J[k, 1] - by) * dy + (J[k, 2] - bz) * dz
            L[k] = _clip(ldes / g, Lmin[k], Lmax[k])
            l[k] = L[k] * g
        jx = bx + l[k] * dx  # eq. (4)
        jy = by + l[k] * dy
        jz = bz + l[k] * dz
        if k < m - 1:
            ux = J[k + 1, 0] - jx  # eqs. (11), (12)
            uy = J[k + 1, 1] - jy
            uz = J[k + 1, 2] - jz
        elif has_dir:
            ux = tz[0]
            uy = tz[1]
            uz = tz[2]
        else:
            ux = tp[0] - jx
            uy = tp[1] - jy
            uz = tp[2] - jz
        un = math.sqrt(ux * ux + uy * uy + uz * uz)
        if un > 1e-300:
            ux /= un
            uy /= un
            uz /= un
        else:
            ux, uy, uz = dx, dy, dz
        if limited:
            if k == m - 2 and has_dir:
                ux, uy, uz = _clamp_two_cones(
                    ux, uy, uz, dx, dy, dz, bmax[k], cosb[k], sinb[k], tz[0], tz[1], tz[2], bmax[k + 1], cosb[k + 1], sinb[k + 1]
                )
            else:
                ux, uy, uz = _clamp_cone(ux, uy, uz, dx, dy, dz, cosb[k], sinb[k])
        t, g = _bend(dx, dy, dz, ux, uy, uz, LINK_CAP)  # eqs. (7), (3)
        th[k] = t
        l[k] = L[k] * g
        J[k, 0] = bx + l[k] * dx  # eq. (4)
        J[k, 1] = by + l[k] * dy
        J[k, 2] = bz + l[k] * dz
        D[k + 1, 0] = ux
        D[k + 1, 1] = uy
        D[k + 1, 2] = uz
        ex = J[k, 0] + l[k] * ux
        ey = J[k, 1] + l[k] * uy
        ez = J[k, 2] + l[k] * uz
        g = k + 1
        if gmax[g] > gmin[g]:
            if k < m - 1:
                a = (J[k + 1, 0] - ex) * ux + (J[k + 1, 1] - ey) * uy + (J[k + 1, 2] - ez) * uz
                S[g] = _clip(a - l[k + 1], gmin[g], gmax[g])
            else:
                a = (tp[0] - ex) * ux + (tp[1] - ey) * uy + (tp[2] - ez) * uz
                S[g] = _clip(a, gmin[g], gmax[g])
        bx = ex + S[g] * ux
        by = ey + S[g] * uy
        bz = ez + S[g] * uz
        px = bx
        py = by
        pz = bz
    return px, py, pz


# ---------------------------------------------------------------------------
# Driver.
# ---------------------------------------------------------------------------


@njit(cache=True, inline="always", error_model="numpy")
def _lcg(state):
    """One step of a 64-bit LCG (wrapping int64); returns (state, uniform in [0, 1))."""
    state = state * 6364136223846793005 + 1442695040888963407
    return state, ((state >> 11) & 0x1FFFFFFFFFFFFF) / 9007199254740992.0


@njit(cache=True, error_model="numpy")
def _seed_start(restart, bmax, Lmin, Lmax, gmin, gmax, th, de, L, S):
    """A deterministic, diverse start inside the limits for restart number ``restart``."""
    state = np.int64(0x5DEECE66D) + np.int64(restart) * np.int64(0x9E3779B97F4A7C15 >> 1)
    for _ in range(3):
        state, _u = _lcg(state)
    m = th.shape[0]
    for k in range(m):
        state, u = _lcg(state)
        th[k] = bmax[k] * math.sqrt(u)
        state, u = _lcg(state)
        de[k] = 2.0 * math.pi * u - math.pi
        state, u = _lcg(state)
        L[k] = Lmin[k] + u * (Lmax[k] - Lmin[k])
    for g in range(m + 1):
        state, u = _lcg(state)
        S[g] = gmin[g] + u * (gmax[g] - gmin[g])


@njit(cache=True, inline="always", error_model="numpy")
def _copy_chain(D, L, S, to_D, to_L, to_S):
    """Keep a chain state (directions, lengths, gaps)."""
    to_D[:, :] = D
    to_L[:] = L
    to_S[:] = S


@njit(cache=True, inline="always", error_model="numpy")
def _load_chain(base, D, L, S, th, de, to_L, to_S, R):
    """Parameters (θ, δ, L, S) of a kept chain state, for the Gauss–Newton finish."""
    angles_from_chain(base, D, th, de, R)
    to_L[:] = L
    to_S[:] = S


@njit(cache=True, inline="always", error_model="numpy")
def _finish_kept(
    base, tp, tz, has_dir, bmax, Lmin, Lmax, gmin, gmax, th, de, L, S, tol, l, J, D, R, best_err, best_D, best_L, best_S, it, polish_steps, max_iter
):
    """Gauss–Newton finish from (θ, δ, L, S) within what is left of max_iter; the chain
    is kept as the best if it is.

    Returns (error, best error so far, it, polish_steps), the counters advanced by its steps.
    """
    e2, steps = polish(
        base, tp, tz, has_dir, bmax, Lmin, Lmax, gmin, gmax, th, de, L, S, tol, min(_POLISH_STEPS, max_iter - it), l, J, D, R
    )
    if e2 < best_err:
        best_err = e2
        _copy_chain(D, L, S, best_D, best_L, best_S)
    return e2, best_err, it + steps, polish_steps + steps


@njit(cache=True, error_model="numpy")
def _snapshot(trace, row, base, J, D, l, L, S):
    """Record the joint chain in trace[row]: [J (3m), D (3(m+1)), l (m), L (m), S (m+1)]."""
    m = l.shape[0]
    o = 0
    for k in range(m):
        for c in range(3):
            trace[row, o] = J[k, c]
            o += 1
    for k in range(m + 1):
        for c in range(3):
            trace[row, o] = D[k, c]
            o += 1
    for k in range(m):
        trace[row, o] = l[k]
        o += 1
    for k in range(m):
        trace[row, o] = L[k]
        o += 1
    for g in range(m + 1):
        trace[row, o] = S[g]
        o += 1


@njit(cache=True, error_model="numpy")
def solve_kernel(table, base, tp, tz, has_dir, init_cfg, tol, max_iter, method, hist, switch_frac, trace):
    """Solve one target. Returns (cfg (n, 3), info) with info =
    [iterations, chain position error, restarts, polish steps, history length].

    ``hist`` (length ≥ 0) receives the error before the first and after every
    reaching iteration, as far as it has room; ``trace`` (rows ≥ 0) the joint
    chain at the start and after every forward and every backward phase.
    """
    n = table.shape[0]
    m, cidx, gap_of, gmin, gmax = chain_layout(table)
    limited = method == METHOD_FABRIKC
    # One workspace for every small array (allocations cost more than the arithmetic here).
    ws = np.zeros(15 * m + 16 * (m + 1) + 9 + 3 * n)
    o = 0
    bmax = ws[o : o + m]
    o += m
    cosb = ws[o : o + m]
    o += m
    sinb = ws[o : o + m]
    o += m
    Lmin = ws[o : o + m]
    o += m
    Lmax = ws[o : o + m]
    o += m
    th = ws[o : o + m]
    o += m
    de = ws[o : o + m]
    o += m
    L = ws[o : o + m]
    o += m
    l = ws[o : o + m]
    o += m
    best_L = ws[o : o + m]
    o += m
    keep_L = ws[o : o + m]
    o += m
    glob_L = ws[o : o + m]
    o += m
    J = ws[o : o + 3 * m].reshape((m, 3))
    o += 3 * m  # 15 m so far
    S = ws[o : o + m + 1]
    o += m + 1
    best_S = ws[o : o + m + 1]
    o += m + 1
    keep_S = ws[o : o + m + 1]
    o += m + 1
    glob_S = ws[o : o + m + 1]
    o += m + 1
    D = ws[o : o + 3 * (m + 1)].reshape((m + 1, 3))
    o += 3 * (m + 1)
    best_D = ws[o : o + 3 * (m + 1)].reshape((m + 1, 3))
    o += 3 * (m + 1)
    keep_D = ws[o : o + 3 * (m + 1)].reshape((m + 1, 3))
    o += 3 * (m + 1)
    glob_D = ws[o : o + 3 * (m + 1)].reshape((m + 1, 3))
    o += 3 * (m + 1)  # 16 (m + 1)
    R = ws[o : o + 9].reshape((3, 3))
    o += 9
    run_start = ws[o : o + 3 * n].reshape((n, 3))  # the start of the current run (n, 3)
    run_start[:, :] = init_cfg
    for k in range(m):
        bmax[k] = table[cidx[k], 3]
        cosb[k] = math.cos(bmax[k])
        sinb[k] = math.sin(bmax[k])
        Lmin[k] = table[cidx[k], 1]
        Lmax[k] = table[cidx[k], 2]
    params_from_cfg(table, init_cfg, cidx, gap_of, gmin, gmax, th, de, L, S)
    if limited:
        for k in range(m):
            th[k] = min(th[k], bmax[k])
    px, py, pz = chain_from_params(base, th, de, L, S, l, J, D, False, 0.0, 0.0, 0.0, R)
    err = math.sqrt((px - tp[0]) ** 2 + (py - tp[1]) ** 2 + (pz - tp[2]) ** 2)
    nh = hist.shape[0]
    if nh > 0:
        hist[0] = err
    n_hist = 1 if nh > 0 else 0
    nt = trace.shape[0]
    n_trace = 0
    if nt > 0:
        _snapshot(trace, 0, base, J, D, l, L, S)
        n_trace = 1
    # best_*: the best chain of the current run (from the start or the latest restart),
    # which the Gauss–Newton finish starts from; glob_*: the best of the earlier runs.
    best_err = err
    _copy_chain(D, L, S, best_D, best_L, best_S)
    glob_err = np.inf
    it = 0
    restarts = 0
    polish_steps = 0
    if m == 0:
        # Only straight segments: the tip moves along the base axis.
        if gmax[0] > gmin[0]:
            a = (tp[0] - base[0, 3]) * D[0, 0] + (tp[1] - base[1, 3]) * D[0, 1] + (tp[2] - base[2, 3]) * D[0, 2]
            S[0] = _clip(a, gmin[0], gmax[0])
        best_S[0] = S[0]
    else:
        window_err = err
        run_it = 0
        polished = False
        switch = switch_frac * chain_reach(Lmax, gmax)
        bent = 0.0
        for k in range(m):
            bent = max(bent, th[k])
        # A bent start already near the target (in a control loop, the previous solution)
        # goes to the Gauss–Newton finish at once; a reaching iteration first costs more
        # than a step and brings it no nearer. Not a straight start (the default): there
        # the tip's shortening is second order in the bends, invisible to the Jacobian,
        # and the reaching phases do better.
        warm = limited and err > tol and err < switch and bent >= _WARM_MIN_BEND
        while err > tol and it < max_iter:
            if warm:
                warm = False
                stalled = False
            else:
                forward_phase(base, tp, tz, has_dir, limited, bmax, cosb, sinb, Lmin, Lmax, gmin, gmax, th, L, S, l, J, D)
                if n_trace < nt:
                    _snapshot(trace, n_trace, base, J, D, l, L, S)
                    n_trace += 1
                px, py, pz = backward_phase(base, tp, tz, has_dir, limited, bmax, cosb, sinb, Lmin, Lmax, gmin, gmax, th, L, S, l, J, D)
                if n_trace < nt:
                    _snapshot(trace, n_trace, base, J, D, l, L, S)
                    n_trace += 1
                it += 1
                run_it += 1
                err = math.sqrt((px - tp[0]) ** 2 + (py - tp[1]) ** 2 + (pz - tp[2]) ** 2)
                if n_hist < nh:
                    hist[n_hist] = err
                    n_hist += 1
                if not limited or err < best_err:
                    best_err = err
                    _copy_chain(D, L, S, best_D, best_L, best_S)
                if not limited or err <= tol:
                    continue
                stalled = False
                if run_it % _WINDOW == 0:
                    stalled = err > _RHO * window_err
                    window_err = err
                near = err < switch and not polished
                if not (stalled or near):
                    continue
            # Close to the target (or stalled): finish the best shape so far with
            # damped Gauss–Newton, which converges faster than the linear tail of
            # the reaching iteration ...
            if not stalled:
                _copy_chain(D, L, S, keep_D, keep_L, keep_S)
            _load_chain(base, best_D, best_L, best_S, th, de, L, S, R)
            e2, steps = polish(
                base, tp, tz, has_dir, bmax, Lmin, Lmax, gmin, gmax, th, de, L, S, tol, min(_POLISH_STEPS, max_iter - it), l, J, D, R
            )
            it += steps
            polish_steps += steps
            if e2 <= tol:
                best_err = e2
                _copy_chain(D, L, S, best_D, best_L, best_S)
                err = e2
                break
            if not stalled:
                # Not there yet: forget the attempt, go on reaching from the same chain
                # (after an attempt from the start itself, another may follow when near).
                polished = run_it > 0
                _load_chain(base, keep_D, keep_L, keep_S, th, de, L, S, R)
                chain_from_params(base, th, de, L, S, l, J, D, False, 0.0, 0.0, 0.0, R)
                continue
            if e2 < best_err:
                best_err = e2
                _copy_chain(D, L, S, best_D, best_L, best_S)
            # Stalled and not finished: the reaching phases have run into a limit-made
            # local minimum (bends pinned on their limits, often a feed at its end).
            restarts += 1
            if it < max_iter:
                # First escape: damped least squares on the full pose from this run's start
                # (the caller's, or a seeded one), then the Gauss–Newton finish (exact
                # direction) from its answer. Shapes with several bends close to their limits,
                # and position targets near a feed's base, defeat the reaching phases.
                cfg_d, info_d = baseline_kernel(
                    table, base, tp, tz, has_dir, run_start, tol, min(_DLS_ITER, max_iter - it), METHOD_DLS, np.empty(0)
                )
                it += int(info_d[0])
                params_from_cfg(table, cfg_d, cidx, gap_of, gmin, gmax, th, de, L, S)
                for k in range(m):
                    th[k] = min(th[k], bmax[k])
                e2, best_err, it, polish_steps = _finish_kept(
                    base, tp, tz, has_dir, bmax, Lmin, Lmax, gmin, gmax, th, de, L, S, tol, l, J, D, R,
                    best_err, best_D, best_L, best_S, it, polish_steps, max_iter,
                )
                if e2 <= tol:
                    err = e2
                    break
            # Then, since a solution often lies just inside the limits, pull the pinned
            # bends inwards and let Gauss–Newton look from there.
            done = False
            for q in range(4 if restarts <= _PULL_RESTARTS else 0):
                if it >= max_iter:
                    break
                _load_chain(base, best_D, best_L, best_S, th, de, L, S, R)
                pinned = False
                for k in range(m):
                    if th[k] >= bmax[k] * (1.0 - 1e-6):
                        pinned = True
                        th[k] = bmax[k] * (1.0 - 0.04 * (q + 1) * restarts)
                if not pinned:
                    break
                e2, best_err, it, polish_steps = _finish_kept(
                    base, tp, tz, has_dir, bmax, Lmin, Lmax, gmin, gmax, th, de, L, S, tol, l, J, D, R,
                    best_err, best_D, best_L, best_S, it, polish_steps, max_iter,
                )
                if e2 <= tol:
                    err = e2
                    done = True
                    break
            if done:
                break
            # ... and otherwise restart from a seeded start inside the limits: a new run,
            # whose own best chain the finish will start from (not the stuck one).
            if best_err < glob_err:
                glob_err = best_err
                _copy_chain(best_D, best_L, best_S, glob_D, glob_L, glob_S)
            _seed_start(restarts, bmax, Lmin, Lmax, gmin, gmax, th, de, L, S)
            cfg_from_params(table, cidx, gap_of, gmin, gmax, th, de, L, S, run_start)
            px, py, pz = chain_from_params(base, th, de, L, S, l, J, D, False, 0.0, 0.0, 0.0, R)
            err = math.sqrt((px - tp[0]) ** 2 + (py - tp[1]) ** 2 + (pz - tp[2]) ** 2)
            best_err = err
            _copy_chain(D, L, S, best_D, best_L, best_S)
            window_err = err
            run_it = 0
            polished = False
        if glob_err < best_err:
            best_err = glob_err
            _copy_chain(glob_D, glob_L, glob_S, best_D, best_L, best_S)
    # Configuration of the best chain: θ, δ from its directions (eqs. 6, 7, 13).
    params_from_cfg(table, init_cfg, cidx, gap_of, gmin, gmax, th, de, L, S)  # δ for straight segments
    angles_from_chain(base, best_D, th, de, R)
    cfg = np.empty((n, 3))
    cfg_from_params(table, cidx, gap_of, gmin, gmax, th, de, best_L, best_S, cfg)
    info = np.empty(5)
    info[0] = it
    info[1] = best_err
    info[2] = restarts
    info[3] = polish_steps
    info[4] = n_hist
    return cfg, info
