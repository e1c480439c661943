"""The forward and backward reaching phases (Section III, Fig. 3), with limits as an option.

One FABRIKc iteration is :func:`forward_phase` then :func:`backward_phase`. With
``limited`` the free normal of every joint is moved to the nearest direction the
constraints allow (``constraints.admissible_normal``) before the joint is placed;
without it this is the algorithm exactly as published. Variable lengths (extensible
segments, prismatic feeds and other straight gaps) take the length that keeps the
next joint where it was (Section IV-B, Fig. 7).
"""

from __future__ import annotations

from ._jit import leaf_kernel
from .constraints import admissible_normal, clip_gap, clip_length
from .geometry import LINK_CAP, bend_between, link_factor
from .vec3 import axpy, dot, mul, put, row, sub, unit_or

__all__ = ["forward_phase", "backward_phase", "iterate"]


@leaf_kernel
def forward_phase(ch, lim, tgt, base, limited):
    """Forward reaching phase (eqs. 5, 7, 3, 9, 10; Fig. 3b–f).

    The tip is put on the target (p_ne = p*, ẑ_ne = ẑ*) and the chain is pulled back
    segment by segment towards the old joints; the base drifts, and the base gap takes
    the length that corrects the drift along the base axis (Fig. 7b).
    """
    m = ch.th.shape[0]
    D = ch.D
    J = ch.J
    if tgt.has_dir:
        put(D, m, tgt.z)
    else:
        put(D, m, unit_or(sub(tgt.p, row(J, m - 1)), row(D, m)))
    if lim.gmax[m] > lim.gmin[m]:
        ch.S[m] = clip_gap(lim, m, dot(sub(tgt.p, row(J, m - 1)), row(D, m)) - ch.l[m - 1])
    q = sub(tgt.p, mul(ch.S[m], row(D, m)))
    for k in range(m - 1, -1, -1):
        e = row(D, k + 1)
        if lim.Lmax[k] > lim.Lmin[k]:  # extensible: the length that keeps the joint's depth
            g = link_factor(min(ch.th[k], LINK_CAP))
            ch.L[k] = clip_length(lim, k, dot(sub(q, row(J, k)), e) / g)
            ch.l[k] = ch.L[k] * g
        if k > 0:
            u = unit_or(sub(sub(q, mul(ch.l[k], e)), row(J, k - 1)), e)  # eqs. (5), (9), (10)
            if limited:
                u = admissible_normal(lim, k, u, e, 0 if k == 1 else -1, row(D, 0))
        else:
            u = row(D, 0)
        t, g = bend_between(u, e)  # eqs. (7), (3)
        ch.th[k] = t
        ch.l[k] = ch.L[k] * g
        j = sub(q, mul(ch.l[k], e))  # eq. (5)
        put(J, k, j)
        b = sub(j, mul(ch.l[k], u))
        if k > 0:
            put(D, k, u)
            if lim.gmax[k] > lim.gmin[k]:
                ch.S[k] = clip_gap(lim, k, dot(sub(b, row(J, k - 1)), u) - ch.l[k - 1])
            q = sub(b, mul(ch.S[k], u))
        elif lim.gmax[0] > lim.gmin[0]:
            ch.S[0] = clip_gap(lim, 0, dot(sub(b, (base[0, 3], base[1, 3], base[2, 3])), row(D, 0)))


@leaf_kernel
def backward_phase(ch, lim, tgt, base, limited):
    """Backward reaching phase (eqs. 4, 7, 3, 11, 12; Fig. 3g–i); returns the tip position.

    The base goes back to the robot's base and the chain is pushed out towards the
    joints of the forward phase; the last normal is ẑ* (an exact tip direction). With
    ``limited`` the second-to-last joint's normal also respects the last segment's cone
    around ẑ*. Afterwards the chain is exactly the forward kinematics of (θ, δ, L, S).
    """
    m = ch.th.shape[0]
    D = ch.D
    J = ch.J
    b = axpy((base[0, 3], base[1, 3], base[2, 3]), ch.S[0], row(D, 0))
    p = b
    for k in range(m):
        d = row(D, k)
        if lim.Lmax[k] > lim.Lmin[k]:
            g = link_factor(min(ch.th[k], LINK_CAP))
            ch.L[k] = clip_length(lim, k, dot(sub(row(J, k), b), d) / g)
            ch.l[k] = ch.L[k] * g
        j = axpy(b, ch.l[k], d)  # eq. (4)
        if k < m - 1:
            u = sub(row(J, k + 1), j)  # eqs. (11), (12)
        elif tgt.has_dir:
            u = tgt.z
        else:
            u = sub(tgt.p, j)
        u = unit_or(u, d)
        if limited:
            u = admissible_normal(lim, k, u, d, k + 1 if (k == m - 2 and tgt.has_dir) else -1, tgt.z)
        t, g = bend_between(d, u)  # eqs. (7), (3)
        ch.th[k] = t
        ch.l[k] = ch.L[k] * g
        j = axpy(b, ch.l[k], d)  # eq. (4)
        put(J, k, j)
        put(D, k + 1, u)
        e = axpy(j, ch.l[k], u)
        if lim.gmax[k + 1] > lim.gmin[k + 1]:
            if k < m - 1:
                ch.S[k + 1] = clip_gap(lim, k + 1, dot(sub(row(J, k + 1), e), u) - ch.l[k + 1])
            else:
                ch.S[k + 1] = clip_gap(lim, k + 1, dot(sub(tgt.p, e), u))
        b = axpy(e, ch.S[k + 1], u)
        p = b
    return p


@leaf_kernel
def iterate(ch, lim, tgt, base, limited):
    """One FABRIKc iteration: the forward then the backward phase; returns the tip position."""
    forward_phase(ch, lim, tgt, base, limited)
    return backward_phase(ch, lim, tgt, base, limited)
