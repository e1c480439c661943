"""Compiled damped Gauss–Newton (Levenberg–Marquardt) finish on the FABRIKc model.

The reaching phases converge linearly; near the target a few Gauss–Newton
steps on the same constant-curvature model reach the tolerance faster, and
from a shape pinned on a limit they can find the solution inside.

Variables: per continuum segment whose bending is free, the bending vector
b = θ(cos δ, sin δ) (smooth at θ = 0, its limit a disc |b| ≤ θ_max); each
extensible length and each variable straight gap, in units of the robot's
reach (so that every Jacobian column has the same size). With a target
direction the last continuum segment is not a variable: its θ, δ follow from
ẑ* (as in the backward phase, eqs. 6–7), so the tip direction stays exact.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._kernels import LINK_CAP, _clip, bend_frame, chain_from_params, chain_reach, to_local

_LINK_AT_CAP = 0.5 * math.tan(0.5 * LINK_CAP) / (0.5 * LINK_CAP)
# The last bend is steered to stay this far (rad) inside its limit when the limit is active.
_LAST_MARGIN = 1e-5
_FD_STEP = 1e-7
# Stagnation: every _WINDOW steps the error must have fallen below _RHO times its
# value at the window's start, or the attempt is given up (a Gauss–Newton run that
# is going to reach the tolerance does so in a few steps; one stuck in a local
# minimum on the limits would otherwise spend its whole step budget there).
_WINDOW = 8
_RHO = 0.5


@njit(cache=True, error_model="numpy")
def _tip_x(x, nb, ext_pos, var_pos, base, zx, zy, zz, has_dir, L, S, scale, R):
    """Tip position and last bend θ for variables x: forward kinematics (eqs. 1–3).

    Written on the bending vector so that it needs one sin/cos pair per segment:
    cos δ = b_x/θ, sin δ = b_y/θ, tan(θ/2) = sin θ/(1 + cos θ).
    """
    m = L.shape[0]
    for r in range(3):
        for c in range(3):
            R[r, c] = base[r, c]
    s0 = x[var_pos[0]] * scale if var_pos[0] >= 0 else S[0]
    px = base[0, 3] + s0 * R[0, 2]
    py = base[1, 3] + s0 * R[1, 2]
    pz = base[2, 3] + s0 * R[2, 2]
    t = 0.0
    for k in range(m):
        if k < nb:
            bx = x[2 * k]
            by = x[2 * k + 1]
            t = math.sqrt(bx * bx + by * by)
            if t > 1e-300:
                cd = bx / t
                sd = by / t
            else:
                cd = 1.0
                sd = 0.0
            st = math.sin(t)
            ct = math.cos(t)
        else:  # derived from ẑ*: w = Rᵀ ẑ* is the end direction in the segment's base frame
            wx, wy, wz = to_local(R, zx, zy, zz)
            st = math.sqrt(wx * wx + wy * wy)
            ct = wz
            t = math.atan2(st, ct)
            if st > 1e-15:
                cd = wx / st
                sd = -wy / st
            else:
                cd = 1.0
                sd = 0.0
        if t > LINK_CAP:
            g = _LINK_AT_CAP
        elif t < 2e-4:
            g = 0.5 + t * t / 24.0
        else:
            g = st / ((1.0 + ct) * t)
        Lk = x[ext_pos[k]] * scale if ext_pos[k] >= 0 else L[k]
        lk = Lk * g
        px += lk * R[0, 2]
        py += lk * R[1, 2]
        pz += lk * R[2, 2]
        bend_frame(R, ct, st, cd, sd)
        sk = x[var_pos[k + 1]] * scale if var_pos[k + 1] >= 0 else S[k + 1]
        step = lk + sk
        px += step * R[0, 2]
        py += step * R[1, 2]
        pz += step * R[2, 2]
    return px, py, pz, t


@njit(cache=True, inline="always", error_model="numpy")
def _project(x, nb, bmax, lo, hi):
    """Project the variables into the limits: a disc per bending vector, [lo, hi] for the rest."""
    for k in range(nb):
        bx = x[2 * k]
        by = x[2 * k + 1]
        t = math.sqrt(bx * bx + by * by)
        if t > bmax[k]:
            x[2 * k] = bx * bmax[k] / t
            x[2 * k + 1] = by * bmax[k] / t
    for j in range(2 * nb, x.shape[0]):
        x[j] = _clip(x[j], lo[j], hi[j])


@njit(cache=True, inline="always", error_model="numpy")
def _damped_step(jac, e, rows, nx, lam_rel, dx, work):
    """dx = -Jᵀ (J Jᵀ + λ I)⁻¹ e (rows ≤ nx) or -(JᵀJ + λ I)⁻¹ Jᵀ e; λ = lam_rel·trace/k."""
    dual = rows <= nx
    k = rows if dual else nx
    tr = 0.0
    for a in range(k):
        for b in range(k):
            acc = 0.0
            if dual:
                for j in range(nx):
                    acc += jac[a, j] * jac[b, j]
            else:
                for i in range(rows):
                    acc += jac[i, a] * jac[i, b]
            work[a, b] = acc
        if dual:
            work[a, k] = e[a]
        else:
            acc = 0.0
            for i in range(rows):
                acc += jac[i, a] * e[i]
            work[a, k] = acc
        tr += work[a, a]
    lam = lam_rel * tr / k + 1e-300
    for a in range(k):
        work[a, a] += lam
    for c in range(k):
        piv = c
        for a in range(c + 1, k):
            if abs(work[a, c]) > abs(work[piv, c]):
                piv = a
        if not (abs(work[piv, c]) > 0.0):
            return False
        if piv != c:
            for b in range(k + 1):
                tmp = work[c, b]
                work[c, b] = work[piv, b]
                work[piv, b] = tmp
        for a in range(c + 1, k):
            f = work[a, c] / work[c, c]
            for b in range(c, k + 1):
                work[a, b] -= f * work[c, b]
    for a in range(k - 1, -1, -1):
        acc = work[a, k]
        for b in range(a + 1, k):
            acc -= work[a, b] * work[b, k]
        work[a, k] = acc / work[a, a]
    if dual:
        for j in range(nx):
            acc = 0.0
            for a in range(k):
                acc += jac[a, j] * work[a, k]
            dx[j] = -acc
    else:
        for j in range(nx):
            dx[j] = -work[j, k]
    return True


@njit(cache=True, inline="always", error_model="numpy")
def _step(jac, r, rows, nx, mu, x, xt, dx, work):
    """xt = x + the damped least-squares step for the first ``rows`` residuals."""
    if not _damped_step(jac, r, rows, nx, mu, dx, work):
        return False
    for j in range(nx):
        xt[j] = x[j] + dx[j]
    return True


@njit(cache=True, inline="always", error_model="numpy")
def broyden_update(jac, x, xt, e, e2, rows):
    """Broyden's rank-one update of jac (rows × nx) for the step x → xt, residuals e → e2."""
    nx = x.shape[0]
    ss = 0.0
    for j in range(nx):
        ss += (xt[j] - x[j]) ** 2
    if ss > 0.0:
        for i in range(rows):
            miss = e2[i] - e[i]
            for j in range(nx):
                miss -= jac[i, j] * (xt[j] - x[j])
            for j in range(nx):
                jac[i, j] += miss * (xt[j] - x[j]) / ss


@njit(cache=True, inline="always", error_model="numpy")
def variables(nb, Lmin, Lmax, gmin, gmax):
    """Layout of the variables: (ext_pos, var_pos, nx, scale).

    2·nb bending components first, then one per extensible length (ext_pos[k],
    -1 if fixed) and per variable gap (var_pos[g]); scale is the robot's reach.
    """
    m = Lmin.shape[0]
    ext_pos = np.full(m, -1, dtype=np.int64)
    var_pos = np.full(m + 1, -1, dtype=np.int64)
    nx = 2 * nb
    for k in range(m):
        if Lmax[k] > Lmin[k]:
            ext_pos[k] = nx
            nx += 1
    for g in range(m + 1):
        if gmax[g] > gmin[g]:
            var_pos[g] = nx
            nx += 1
    return ext_pos, var_pos, nx, max(chain_reach(Lmax, gmax), 1e-300)


@njit(cache=True, inline="always", error_model="numpy")
def length_bounds(nx, ext_pos, var_pos, Lmin, Lmax, gmin, gmax, scale):
    """Per variable (lo, hi) in variable units: the length ranges; ±inf for bending components."""
    lo = np.full(nx, -np.inf)
    hi = np.full(nx, np.inf)
    for k in range(ext_pos.shape[0]):
        if ext_pos[k] >= 0:
            lo[ext_pos[k]] = Lmin[k] / scale
            hi[ext_pos[k]] = Lmax[k] / scale
    for g in range(var_pos.shape[0]):
        if var_pos[g] >= 0:
            lo[var_pos[g]] = gmin[g] / scale
            hi[var_pos[g]] = gmax[g] / scale
    return lo, hi


@njit(cache=True, inline="always", error_model="numpy")
def pack(x, nb, ext_pos, var_pos, th, de, L, S, scale):
    """(θ, δ, L, S) -> variables x."""
    for k in range(nb):
        x[2 * k] = th[k] * math.cos(de[k])
        x[2 * k + 1] = th[k] * math.sin(de[k])
    for k in range(L.shape[0]):
        if ext_pos[k] >= 0:
            x[ext_pos[k]] = L[k] / scale
    for g in range(S.shape[0]):
        if var_pos[g] >= 0:
            x[var_pos[g]] = S[g] / scale


@njit(cache=True, inline="always", error_model="numpy")
def unpack(x, nb, ext_pos, var_pos, th, de, L, S, scale):
    """Variables x -> (θ, δ, L, S); δ is kept where θ = 0."""
    for k in range(nb):
        t = math.sqrt(x[2 * k] ** 2 + x[2 * k + 1] ** 2)
        th[k] = t
        if t > 0.0:
            de[k] = math.atan2(x[2 * k + 1], x[2 * k])
    for k in range(L.shape[0]):
        if ext_pos[k] >= 0:
            L[k] = x[ext_pos[k]] * scale
    for g in range(S.shape[0]):
        if var_pos[g] >= 0:
            S[g] = x[var_pos[g]] * scale


@njit(cache=True, error_model="numpy")
def polish(base, tp, tz, has_dir, bmax, Lmin, Lmax, gmin, gmax, th, de, L, S, tol, max_steps, l, J, D, R):
    """Damped Gauss–Newton on the tip position from (θ, δ, L, S); returns (error, steps).

    Steps are projected into the limits, with an active set: a bending vector on
    its limit that the step pushes outwards keeps only its sliding along the
    limit circle, a length on a bound loses its column. A step that would bend
    the derived last segment past its limit is re-aimed with that limit as a
    fourth row; if it still overshoots (the row is first-order), it is pulled back
    onto the limit along the last bend's gradient, and shortened only if that
    fails. The Jacobian is by forward differences, refreshed by Broyden updates
    after accepted steps and measured anew after a refused Broyden step.
    On return (θ, δ, L, S) and the chain (l, J, D) are those of the best point;
    from an infeasible start (the last bend past its limit) nothing is changed
    and the error returned is +inf.
    """
    m = th.shape[0]
    nb = m - 1 if has_dir else m
    ext_pos, var_pos, nx, scale = variables(nb, Lmin, Lmax, gmin, gmax)
    lo, hi = length_bounds(nx, ext_pos, var_pos, Lmin, Lmax, gmin, gmax, scale)
    x = np.empty(nx)
    pack(x, nb, ext_pos, var_pos, th, de, L, S, scale)
    _project(x, nb, bmax, lo, hi)
    zx = tz[0]
    zy = tz[1]
    zz = tz[2]
    r = np.empty(4)
    r2 = np.empty(4)
    jac = np.empty((4, nx))  # rows: tip x, y, z and (direction targets) θ_last
    use = np.empty((4, nx))  # the Jacobian the step is computed with (active set applied)
    kw = max(4, nx)
    work = np.empty((kw, kw + 1))
    xt = np.empty(nx)
    dx = np.empty(nx)
    px, py, pz, t_last = _tip_x(x, nb, ext_pos, var_pos, base, zx, zy, zz, has_dir, L, S, scale, R)
    r[0] = px - tp[0]
    r[1] = py - tp[1]
    r[2] = pz - tp[2]
    r[3] = t_last
    err = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    steps = 0
    if has_dir and t_last > bmax[m - 1] + 1e-12:
        # ẑ* bends the last segment past its limit from here: no feasible start.
        # Nothing is changed; the error reported is +inf (never a solution).
        return np.inf, 0
    if nx > 0:
        mu = 1e-4
        fresh = False  # jac is usable at x (measured there, or Broyden-updated to it)
        exact = False  # jac is the finite-difference Jacobian measured at x
        window_err = err
        while steps < max_steps and err > tol:
            steps += 1
            if not fresh:
                for j in range(nx):
                    for i in range(nx):
                        xt[i] = x[i]
                    xt[j] += _FD_STEP
                    qx, qy, qz, qt = _tip_x(xt, nb, ext_pos, var_pos, base, zx, zy, zz, has_dir, L, S, scale, R)
                    jac[0, j] = (qx - px) / _FD_STEP
                    jac[1, j] = (qy - py) / _FD_STEP
                    jac[2, j] = (qz - pz) / _FD_STEP
                    jac[3, j] = (qt - t_last) / _FD_STEP
                fresh = True
                exact = True
            use[:, :] = jac
            if not _step(use, r, 3, nx, mu, x, xt, dx, work):
                break
            # Active set: a variable on its limit that the step pushes outwards.
            active = False
            for k in range(nb):
                bx = x[2 * k]
                by = x[2 * k + 1]
                t = math.sqrt(bx * bx + by * by)
                if t >= bmax[k] * (1.0 - 1e-9) and t > 0.0:
                    n0 = bx / t
                    n1 = by / t
                    if (xt[2 * k] - bx) * n0 + (xt[2 * k + 1] - by) * n1 > 0.0:
                        active = True
                        for i in range(4):
                            proj = use[i, 2 * k] * n0 + use[i, 2 * k + 1] * n1
                            use[i, 2 * k] -= proj * n0
                            use[i, 2 * k + 1] -= proj * n1
            for j in range(2 * nb, nx):
                if (x[j] <= lo[j] and xt[j] < x[j]) or (x[j] >= hi[j] and xt[j] > x[j]):
                    active = True
                    for i in range(4):
                        use[i, j] = 0.0
            if active and not _step(use, r, 3, nx, mu, x, xt, dx, work):
                break
            if has_dir:
                # The last bend is fixed by ẑ*: if the step would bend it past its limit
                # (to first order), add θ_last = limit - margin as a fourth row,
                # weighted to the size of a length.
                dt = 0.0
                for j in range(nx):
                    dt += use[3, j] * (xt[j] - x[j])
                if t_last + dt > bmax[m - 1] - _LAST_MARGIN:
                    for j in range(nx):
                        use[3, j] *= scale
                    r2[0] = r[0]
                    r2[1] = r[1]
                    r2[2] = r[2]
                    r2[3] = scale * (t_last - (bmax[m - 1] - _LAST_MARGIN))
                    if not _step(use, r2, 4, nx, mu, x, xt, dx, work):
                        break
            _project(xt, nb, bmax, lo, hi)
            qx, qy, qz, qt = _tip_x(xt, nb, ext_pos, var_pos, base, zx, zy, zz, has_dir, L, S, scale, R)
            restore = 0
            while has_dir and qt > bmax[m - 1] + 1e-12 and restore < 3:
                # Past the limit all the same, by the curvature of θ_last along the step
                # (which the first-order row cannot see; from a start on the limit, halving
                # the step keeps it past): pull the trial back onto θ_last = limit - margin
                # along the gradient of θ_last (a Newton step on that one equation), less
                # what would push a variable on its own limit outwards.
                restore += 1
                for j in range(nx):
                    dx[j] = -jac[3, j]
                for k in range(nb):
                    bx = xt[2 * k]
                    by = xt[2 * k + 1]
                    t = math.sqrt(bx * bx + by * by)
                    if t >= bmax[k] * (1.0 - 1e-9) and t > 0.0:
                        radial = (dx[2 * k] * bx + dx[2 * k + 1] * by) / t
                        if radial > 0.0:
                            dx[2 * k] -= radial * bx / t
                            dx[2 * k + 1] -= radial * by / t
                for j in range(2 * nb, nx):
                    if (xt[j] <= lo[j] and dx[j] < 0.0) or (xt[j] >= hi[j] and dx[j] > 0.0):
                        dx[j] = 0.0
                slope = 0.0  # d θ_last / d(step along dx) = -|g'|² to first order
                for j in range(nx):
                    slope += jac[3, j] * dx[j]
                if not slope < 0.0:
                    break
                f = (qt - (bmax[m - 1] - _LAST_MARGIN)) / -slope
                for j in range(nx):
                    xt[j] += f * dx[j]
                _project(xt, nb, bmax, lo, hi)
                qx, qy, qz, qt = _tip_x(xt, nb, ext_pos, var_pos, base, zx, zy, zz, has_dir, L, S, scale, R)
            back = 0
            while has_dir and qt > bmax[m - 1] + 1e-12 and back < 6:  # still past the limit: shorten
                back += 1
                for j in range(nx):
                    xt[j] = 0.5 * (x[j] + xt[j])
                qx, qy, qz, qt = _tip_x(xt, nb, ext_pos, var_pos, base, zx, zy, zz, has_dir, L, S, scale, R)
            e2 = math.sqrt((qx - tp[0]) ** 2 + (qy - tp[1]) ** 2 + (qz - tp[2]) ** 2)
            if e2 < err and not (has_dir and qt > bmax[m - 1] + 1e-12):
                # Broyden update of the Jacobian with the accepted step.
                r2[0] = qx - tp[0]
                r2[1] = qy - tp[1]
                r2[2] = qz - tp[2]
                r2[3] = qt
                broyden_update(jac, x, xt, r, r2, 4)
                exact = False
                for j in range(nx):
                    x[j] = xt[j]
                px = qx
                py = qy
                pz = qz
                t_last = qt
                r[0] = px - tp[0]
                r[1] = py - tp[1]
                r[2] = pz - tp[2]
                r[3] = t_last
                err = e2
                mu = max(mu * 0.2, 1e-12)
            else:
                mu *= 8.0
                if not exact:
                    # A refused Broyden step: measure the Jacobian anew (one measured at x
                    # stays valid, so a refused step from it only damps harder).
                    fresh = False
                if mu > 1e6:
                    break
            if steps % _WINDOW == 0:
                if err > _RHO * window_err:
                    break
                window_err = err
    # Back to (θ, δ, L, S) and the joint chain of the best point.
    unpack(x, nb, ext_pos, var_pos, th, de, L, S, scale)
    chain_from_params(base, th, de, L, S, l, J, D, has_dir, zx, zy, zz, R)
    return err, steps
