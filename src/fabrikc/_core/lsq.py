"""Linear algebra of the least-squares toolkit, shared by the Gauss–Newton finish and the baselines.

A step is damped least squares (Levenberg–Marquardt) on a Jacobian that Broyden's
update refreshes between measurements (``varmodel.fd_jacobian``); the active set at
the limits and the projection into them are ``constraints.drop_outward`` and
``constraints.project``.
"""

from __future__ import annotations

from ._jit import inlined_kernel, leaf_kernel

__all__ = ["damped_step", "normal_size", "step_from", "broyden_update"]


@inlined_kernel
def normal_size(rows, nx):
    """k = min(rows, nx), the size of :func:`damped_step`'s normal equations and the divisor of
    its damping (at least 1: the size of a work array)."""
    return max(min(rows, nx), 1)


@leaf_kernel
def damped_step(jac, e, rows, nx, lam_rel, dx, work):
    """dx = -Jᵀ (J Jᵀ + λ I)⁻¹ e (rows ≤ nx) or -(JᵀJ + λ I)⁻¹ Jᵀ e; λ = lam_rel·trace/k.

    jac (≥ rows, nx), e (≥ rows,), work (≥ k, k+1) with k = normal_size(rows, nx) (rows ≥ 1):
    the normal equations solved by Gaussian elimination with partial pivoting. False if singular.
    """
    dual = rows <= nx
    k = normal_size(rows, nx)
    tr = 0.0
    for a in range(k):
        for b in range(a + 1):  # the normal matrix is symmetric: each product once
            acc = 0.0
            if dual:
                for j in range(nx):
                    acc += jac[a, j] * jac[b, j]
            else:
                for i in range(rows):
                    acc += jac[i, a] * jac[i, b]
            work[a, b] = acc
            work[b, a] = acc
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
    if not _solve_in_place(work, k):
        return False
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


@inlined_kernel
def _solve_in_place(work, k):
    """Solve the k×k system in work[:, :k] for the right-hand side work[:, k], in place."""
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
    return True


@leaf_kernel
def step_from(jac, e, rows, mu, x, xt, dx, work):
    """xt = x + the damped least-squares step for the first ``rows`` residuals e."""
    if not damped_step(jac, e, rows, x.shape[0], mu, dx, work):
        return False
    for j in range(x.shape[0]):
        xt[j] = x[j] + dx[j]
    return True


@leaf_kernel
def broyden_update(jac, x, xt, e, e2, rows):
    """Broyden's rank-one update of jac (rows × nx) for the step x → xt, values e → e2.

    Afterwards jac·(xt - x) = e2 - e (the secant condition) on those rows.
    """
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
