"""Constraints: what a chain may do, for the reaching phases and for the finish alike.

Today these are the robot's limits: a bending cone per continuum segment (θ ≤ θ_max)
and a length range per extensible segment and per straight gap. The reaching phases
ask :func:`admissible_normal` for the nearest allowed direction of a free normal and
:func:`clip_length` / :func:`clip_gap` for lengths; the Gauss–Newton finish and the
least-squares baselines ask :func:`project` to bring variables inside and
:func:`drop_outward` for the active set. A new inequality constraint (obstacles, say)
is a new field of :class:`Limits` and a new branch in these functions: the phases and
the finish then honour it without further change.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import inlined_kernel, leaf_kernel
from .geometry import FIT_CAP
from .layout import Col, Kind
from .vec3 import add, angle, cross, dot, mul, norm, sub

__all__ = [
    "Limits",
    "limits_of",
    "reach_of",
    "clip",
    "clip_length",
    "clip_gap",
    "clamp_cone",
    "clamp_two_cones",
    "admissible_normal",
    "project",
    "drop_outward",
    "drop_outward_of",
]


class Limits(NamedTuple):
    """The robot's limits, per continuum segment k (m,) and per gap g (m+1,)."""

    bmax: np.ndarray  # (m,) working bend limit (rad), capped at the link cap
    cosb: np.ndarray  # (m,) cos of bmax
    sinb: np.ndarray  # (m,) sin of bmax
    Lmin: np.ndarray  # (m,) arc length range
    Lmax: np.ndarray
    gmin: np.ndarray  # (m+1,) gap length range: the sums of its straight segments' ranges
    gmax: np.ndarray
    bfull: np.ndarray  # (m,) the robot's own bend limit up to geometry.FIT_CAP (rad): the
    # least-squares steps' (``project``, ``drop_outward``), which use no virtual link


@inlined_kernel
def limits_of(table, topo):
    """The Limits of a robot table (one buffer for all of its arrays)."""
    m = topo.m
    buf = np.zeros(6 * m + 2 * (m + 1))
    bmax = buf[0:m]
    cosb = buf[m : 2 * m]
    sinb = buf[2 * m : 3 * m]
    Lmin = buf[3 * m : 4 * m]
    Lmax = buf[4 * m : 5 * m]
    gmin = buf[5 * m : 6 * m + 1]
    gmax = buf[6 * m + 1 : 7 * m + 2]
    bfull = buf[7 * m + 2 : 8 * m + 2]
    for k in range(m):
        i = topo.cidx[k]
        bmax[k] = table[i, Col.BEND_WORK]
        bfull[k] = min(table[i, Col.BEND_LIMIT], FIT_CAP)
        cosb[k] = math.cos(bmax[k])
        sinb[k] = math.sin(bmax[k])
        Lmin[k] = table[i, Col.LENGTH_MIN]
        Lmax[k] = table[i, Col.LENGTH_MAX]
    k = 0
    for i in range(table.shape[0]):
        if table[i, Col.KIND] == Kind.CONTINUUM.value:
            k += 1
        else:
            gmin[k] += table[i, Col.LENGTH_MIN]
            gmax[k] += table[i, Col.LENGTH_MAX]
    return Limits(bmax, cosb, sinb, Lmin, Lmax, gmin, gmax, bfull)


@leaf_kernel
def reach_of(lim):
    """Sum of the longest arc lengths and gaps: the robot's reach (robot units)."""
    reach = lim.gmax[lim.gmax.shape[0] - 1]
    for k in range(lim.Lmax.shape[0]):
        reach += lim.Lmax[k] + lim.gmax[k]
    return reach


@leaf_kernel
def clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@leaf_kernel
def clip_length(lim, k, value):
    """Arc length of continuum segment k, inside its range."""
    return clip(value, lim.Lmin[k], lim.Lmax[k])


@leaf_kernel
def clip_gap(lim, g, value):
    """Length of gap g, inside its range."""
    return clip(value, lim.gmin[g], lim.gmax[g])


@leaf_kernel
def clamp_cone(u, c, ca, sa):
    """The unit vector nearest to u inside the cone around unit c whose half-angle has cosine ca, sine sa."""
    d = dot(u, c)
    if d >= ca:
        return u
    w = sub(u, mul(d, c))
    wn = norm(w)
    if wn < 1e-12:  # u = -c: any direction on the cone is nearest; pick one perpendicular to c
        if abs(c[0]) < 0.9:
            w = (0.0, c[2], -c[1])
        else:
            w = (-c[2], 0.0, c[0])
        wn = norm(w)
    f = sa / wn
    return add(mul(ca, c), mul(f, w))


@leaf_kernel
def clamp_two_cones(u, a, b, lim, i, j):
    """Nearest unit vector to u inside both cone i of the limits around a and cone j around b.

    Used where the free normal of one virtual joint also fixes the bending of its
    neighbour whose other normal is fixed (the base axis or the target direction), so
    that both bending limits hold. Where the cones do not meet, the first cone wins and
    the vector leans as far towards b as it allows.
    """
    alpha = lim.bmax[i]
    ca = lim.cosb[i]
    sa = lim.sinb[i]
    beta = lim.bmax[j]
    cb = lim.cosb[j]
    sb = lim.sinb[j]
    slack = 1e-12
    v = clamp_cone(u, a, ca, sa)
    if dot(v, b) >= cb - slack:
        return v
    v = clamp_cone(u, b, cb, sb)
    if dot(v, a) >= ca - slack:
        return v
    c = dot(a, b)
    if angle(a, b) >= alpha + beta or 1.0 - c * c < 1e-24:
        return clamp_cone(b, a, ca, sa)  # no common direction: lean from a towards b by alpha
    # Intersections of the two boundary circles: x = p·a + q·b ± r·(a×b).
    den = 1.0 - c * c
    p = (ca - c * cb) / den
    q = (cb - c * ca) / den
    n = cross(a, b)
    r2 = (1.0 - (p * p + q * q + 2.0 * p * q * c)) / den
    r = math.sqrt(r2) if r2 > 0.0 else 0.0
    x = add(mul(p, a), mul(q, b))
    side = 1.0 if dot(u, n) >= 0.0 else -1.0
    x = add(x, mul(side * r, n))
    nrm = norm(x)
    return (x[0] / nrm, x[1] / nrm, x[2] / nrm)


@leaf_kernel
def admissible_normal(lim, k, u, a, j, b):
    """The allowed direction nearest to the free normal u of continuum segment k.

    Segment k's other normal is a: u must lie in its bending cone around a. With j ≥ 0,
    u is also the fixed-side normal of segment j whose other normal is b (the base axis
    or the target direction), and must lie in that cone too.
    """
    if j >= 0:
        return clamp_two_cones(u, a, b, lim, k, j)
    return clamp_cone(u, a, lim.cosb[k], lim.sinb[k])


@leaf_kernel
def project(lim, var, x):
    """Variables x inside the limits: a disc |b| ≤ θ_max per bending vector (the robot's own
    limit, ``Limits.bfull``), [lo, hi] for lengths."""
    bmax = lim.bfull
    for k in range(var.nb):
        bx = x[2 * k]
        by = x[2 * k + 1]
        t = math.sqrt(bx * bx + by * by)
        if t > bmax[k]:
            x[2 * k] = bx * bmax[k] / t
            x[2 * k + 1] = by * bmax[k] / t
    for j in range(2 * var.nb, x.shape[0]):
        x[j] = clip(x[j], var.lo[j], var.hi[j])


@leaf_kernel
def drop_outward(lim, var, x, step, jac, rows):
    """The active set: remove from ``jac`` (its first ``rows`` rows) what a step would push
    outwards at a limit x is on. A bending vector on its limit keeps only its sliding along
    the limit circle; a length on a bound loses its column. Returns whether any did.
    """
    active = False
    for k in range(var.nb):
        bx = x[2 * k]
        by = x[2 * k + 1]
        t = math.sqrt(bx * bx + by * by)
        if t >= lim.bfull[k] * (1.0 - 1e-9) and t > 0.0:
            n0 = bx / t
            n1 = by / t
            if step[2 * k] * n0 + step[2 * k + 1] * n1 > 0.0:
                active = True
                for i in range(rows):
                    proj = jac[i, 2 * k] * n0 + jac[i, 2 * k + 1] * n1
                    jac[i, 2 * k] -= proj * n0
                    jac[i, 2 * k + 1] -= proj * n1
    for j in range(2 * var.nb, var.nx):
        if (x[j] <= var.lo[j] and step[j] < 0.0) or (x[j] >= var.hi[j] and step[j] > 0.0):
            active = True
            for i in range(rows):
                jac[i, j] = 0.0
    return active


@leaf_kernel
def drop_outward_of(lim, var, x, v):
    """Remove from the direction v (in place) what would push a variable that x has on a
    limit outwards: the radial part of a bending vector on its disc's edge, and a length
    component pointing out of its range."""
    for k in range(var.nb):
        bx = x[2 * k]
        by = x[2 * k + 1]
        t = math.sqrt(bx * bx + by * by)
        if t >= lim.bfull[k] * (1.0 - 1e-9) and t > 0.0:
            radial = (v[2 * k] * bx + v[2 * k + 1] * by) / t
            if radial > 0.0:
                v[2 * k] -= radial * bx / t
                v[2 * k + 1] -= radial * by / t
    for j in range(2 * var.nb, var.nx):
        if (x[j] <= var.lo[j] and v[j] < 0.0) or (x[j] >= var.hi[j] and v[j] > 0.0):
            v[j] = 0.0
