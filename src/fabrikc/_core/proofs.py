"""Proofs that no configuration meets a target: the reasons of a fast, honest "no".

- ``unreachable`` (before a solve, a few operations): beyond the robot's reach, or a
  direction turned from the base axis by more than all bends together;
- ``wrist_unreachable`` (at the first stall): the last segment, ending on the target,
  cannot bring its base within reach of the segments before it;
- ``pair_unreachable`` (at the first stall, after the wrist): exact for a robot of two
  continuum segments of fixed length with fixed straight segments after the first (a feed
  before it allowed): a branch and bound over the last segment's bend, the first segment
  and the feed then following in closed form;
- ``shell.shell_unreachable`` (at the first stall, last): for three continuum segments of
  fixed length, the last segment's base misses the band the first two segments' end lies in.

Each says "no" only where no configuration inside the limits (as ``check.verify`` reads
them) meets the target within the tolerances; otherwise the solver searches on.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import kernel, leaf_kernel
from .constraints import clip
from .geometry import LINK_CAP, link_factor, link_slope, one_minus_cos_over, sinc
from .layout import DIRECTION_TOL, Col, Kind, Unreachable
from .vec3 import across, add, angle, dot, mul, norm, scaled_norm, sub

__all__ = ["unreachable", "wrist_unreachable", "pair_unreachable", "PAIR_EVALS", "BEND_SLACK", "first_cells", "halve_cell"]

#: The pair proof's bound on evaluated cells (its worst case, about 0.5 ms), its stack of
#: cells, and its first grid (bends × planes).
PAIR_EVALS = 5000
PAIR_CELLS = 256
PAIR_GRID = (4, 16)
#: A bend limit's tolerance in the solution check (``check.verify``), rad.
BEND_SLACK = 1e-9


@leaf_kernel
def _feed_distance(q, base, lim):
    """Distance from q to the points the first gap (the straight segments before the first
    continuum segment, a feed among them) can put the chain's next point on: a piece of the
    base axis. Returns (that distance, the longest such gap)."""
    o = (base[0, 3], base[1, 3], base[2, 3])
    z = (base[0, 2], base[1, 2], base[2, 2])
    t = min(max(dot(sub(q, o), z), lim.gmin[0]), lim.gmax[0])
    return scaled_norm(sub(q, (o[0] + t * z[0], o[1] + t * z[1], o[2] + t * z[2]))), lim.gmax[0]


@leaf_kernel
def unreachable(table, base, tgt, tol, lim):
    """Why no configuration can meet the target, where that is provable (a layout.Unreachable code).

    Beyond reach: the tip is never farther from the first gap's piece of the base axis than
    the rest of the robot is long. Outside the bending limits: the tip's direction is never
    turned from the base axis by more than the sum of the bending limits (each bend turns it
    by at most θ_max). (``wrist_unreachable`` proves more, at a price paid only on a stall.)
    """
    reach = 0.0
    bends = 0.0
    for i in range(table.shape[0]):
        reach += table[i, Col.LENGTH_MAX]
        if table[i, Col.KIND] == Kind.CONTINUUM.value:
            bends += table[i, Col.BEND_LIMIT]
    dist, first = _feed_distance(tgt.p, base, lim)
    if dist > reach - first + tol:
        return Unreachable.BEYOND_REACH.value
    if tgt.has_dir and angle(tgt.z, (base[0, 2], base[1, 2], base[2, 2])) > bends + DIRECTION_TOL:
        return Unreachable.OUTSIDE_BENDING_LIMITS.value
    return Unreachable.NO.value


@leaf_kernel
def wrist_unreachable(pb):
    """Whether the target's direction provably cannot be met where its position is: the last
    continuum segment, ending on the target with the target's direction (a straight tail after
    it lying along ẑ*), cannot bring its base within reach of the segments before it, which
    start on the first gap's piece of the base axis.

    Its base lies at axial offset -(s + L sinc θ) and radial offset L (1 - cos θ)/θ from p*
    (ẑ* the axis, the bending plane free): the distance from a point of the base axis is
    minimised on a grid of θ ≤ θ_max, L and the first gap's length, the tail's length s in
    closed form, and the grid's error bound (L Δθ/2 + ΔL/2 + Δgap/2: each distance changes
    at most that fast) subtracted before the comparison with the others' reach.
    """
    m = pb.topo.m
    tgt = pb.tgt
    if m == 0 or not tgt.has_dir:
        return False
    lim = pb.lim
    rest = 0.0  # the reach of what lies between the first gap and the last continuum segment
    for g in range(1, m):
        rest += lim.gmax[g]
    for k in range(m - 1):
        rest += lim.Lmax[k]
    theta_max = pb.table[pb.topo.cidx[m - 1], Col.BEND_LIMIT] + BEND_SLACK
    lo, hi = lim.Lmin[m - 1], lim.Lmax[m - 1]
    n_theta, n_len, n_feed = 32, (4 if hi > lo else 0), (16 if lim.gmax[0] > lim.gmin[0] else 0)
    best = np.inf
    for f in range(n_feed + 1):  # the first gap's end on the base axis
        t = lim.gmin[0] + (lim.gmax[0] - lim.gmin[0]) * f / max(n_feed, 1)
        o = (pb.base[0, 3] + t * pb.base[0, 2], pb.base[1, 3] + t * pb.base[1, 2], pb.base[2, 3] + t * pb.base[2, 2])
        v = sub(o, tgt.p)
        a = dot(v, tgt.z)
        rho = math.sqrt(max(dot(v, v) - a * a, 0.0))
        for j in range(n_theta + 1):
            th = theta_max * j / n_theta
            for i in range(n_len + 1):
                L = lo + (hi - lo) * i / max(n_len, 1)
                axial = a + L * sinc(th)
                s_tail = min(max(-axial, lim.gmin[m]), lim.gmax[m])
                best = min(best, math.hypot(axial + s_tail, rho - L * one_minus_cos_over(th)))
    margin = hi * 0.5 * theta_max / n_theta + 0.5 * (hi - lo) / max(n_len, 1) + 0.5 * (lim.gmax[0] - lim.gmin[0]) / max(n_feed, 1)
    # the tolerances: the direction's (the last segment and its tail turned about p*), the lengths' 1e-9 each (check.verify)
    margin += DIRECTION_TOL * (hi + lim.gmax[m]) + 1e-9 * pb.table.shape[0]
    return best - margin > rest + pb.opts.tol


class Pair(NamedTuple):
    """The target seen from the second segment (``pair_unreachable``): its end t (the target
    less the tail along ẑ*), ẑ* and two unit vectors e1, e2 across it; the first segment's
    base axis o + s ẑ₀ (s from smin to smax: the first gap); the lengths L1, L2 and the middle
    gap g1; the bend limits; K, the scale of the bend-limit term; link1 = L1 (2 l₁' + l₁) at the
    first limit, how fast the first segment's base moves with z₁; the margin a cell's lower
    bound must exceed (the tolerances and rounding)."""

    t: tuple[float, float, float]
    zs: tuple[float, float, float]
    e1: tuple[float, float, float]
    e2: tuple[float, float, float]
    o: tuple[float, float, float]
    z0: tuple[float, float, float]
    smin: float
    smax: float
    L1: float
    L2: float
    g1: float
    b1: float
    b2: float
    K: float
    link1: float
    margin: float


@leaf_kernel
def _pair_applies(table, topo, lim, tgt):
    """Two continuum segments of fixed length, the straight segments after the first of fixed
    length, bend limits within the link cap, a target with a direction."""
    if topo.m != 2 or not tgt.has_dir:
        return False
    for k in range(2):
        if lim.Lmin[k] != lim.Lmax[k] or table[topo.cidx[k], Col.BEND_LIMIT] > LINK_CAP:
            return False
    return lim.gmin[1] == lim.gmax[1] and lim.gmin[2] == lim.gmax[2]


@leaf_kernel
def _pair_of(table, topo, lim, base, tgt, tol):
    z = tgt.z
    e1, e2 = across(z)
    b1 = table[topo.cidx[0], Col.BEND_LIMIT] + BEND_SLACK
    b2 = table[topo.cidx[1], Col.BEND_LIMIT] + BEND_SLACK
    L1, L2, g1 = lim.Lmax[0], lim.Lmax[1], lim.gmax[1]
    K = L1 * link_factor(b1) + L2 * link_factor(b2) + g1
    link1 = L1 * (2.0 * link_slope(b1) + link_factor(b1))
    reach = L1 + L2 + g1 + lim.gmax[0] + lim.gmax[2]
    # A configuration that meets (p', ẑ') within tol of p* and ε = DIRECTION_TOL of ẑ* has R = 0
    # there. The construction for (p*, ẑ*) is that one turned by ε about p' and moved by p* − p'
    # up to the first segment's end (at most a reach from the tip): that end moves by at most
    # tol + ε·reach, θ₁ by ε, the first segment's base by (2 l₁' + l₁)·ε more, and K·θ₁ by K·ε.
    margin = tol + DIRECTION_TOL * (reach + link1 + K) + 1e-12 * reach
    t = sub(tgt.p, mul(lim.gmax[2], z))
    o = (base[0, 3], base[1, 3], base[2, 3])
    z0 = (base[0, 2], base[1, 2], base[2, 2])
    return Pair(t, z, e1, e2, o, z0, lim.gmin[0], lim.gmax[0], L1, L2, g1, b1, b2, K, link1, margin)


@leaf_kernel
def _pair_slopes(g, hi):
    """Upper bounds of |∂R/∂θ₂| and |∂R/∂φ₂| over θ₂ ≤ hi: the second link's change
    (2 l₂' + l₂ along θ₂, l₂ sin θ₂ across), the middle gap's, the first segment's base's
    (``Pair.link1``: its bend moves no faster than z₁), and K's; across, all times sin θ₂."""
    along = max(g.L2 * (2.0 * link_slope(hi) + link_factor(hi)) + (g.link1 + g.g1), g.K)
    across_ = math.sin(min(hi, 0.5 * math.pi)) * max(g.L2 * link_factor(hi) + g.link1 + g.g1, g.K)
    return along, across_


@leaf_kernel
def _pair_residual(g, th, ph):
    """R(θ₂, φ₂) ≥ 0, zero exactly where a configuration meets the target. The second
    segment, bent by θ₂ in the plane at φ₂ about ẑ*, has its base direction
    z₁ = cos θ₂ ẑ* − sin θ₂ (cos φ₂ e1 + sin φ₂ e2) and, by eq. (3), its base at
    t − l₂(z₁ + ẑ*); the middle gap runs back along z₁; the first segment then bends by
    θ₁ = ∠(ẑ₀, z₁) and its base, that end less l₁(z₁ + ẑ₀), must lie on the first gap's piece
    of the base axis. R: the distance from it, or K·(θ₁ − its limit) where that is larger."""
    r = add(mul(math.cos(ph), g.e1), mul(math.sin(ph), g.e2))
    z1 = sub(mul(math.cos(th), g.zs), mul(math.sin(th), r))
    end1 = sub(sub(g.t, mul(g.L2 * link_factor(th), add(z1, g.zs))), mul(g.g1, z1))
    th1 = angle(g.z0, z1)
    q = sub(sub(end1, mul(g.L1 * link_factor(min(th1, g.b1)), add(g.z0, z1))), g.o)
    s = clip(dot(q, g.z0), g.smin, g.smax)
    return max(norm(sub(q, mul(s, g.z0))), g.K * max(th1 - g.b1, 0.0))


@leaf_kernel
def first_cells(cells, bend_max, grid):
    """The first cells of a branch and bound over (bend ≤ bend_max) × (plane in [0, 2π]): a
    grid of grid = (bends, planes) cells into ``cells`` (rows [bend lo, hi, plane lo, hi]);
    returns their count."""
    nt, npl = grid
    n = 0
    for i in range(nt):
        for j in range(npl):
            cells[n, 0], cells[n, 1] = bend_max * i / nt, bend_max * (i + 1) / nt
            cells[n, 2], cells[n, 3] = 2.0 * math.pi * j / npl, 2.0 * math.pi * (j + 1) / npl
            n += 1
    return n


@leaf_kernel
def halve_cell(cells, n, along_bend):
    """Cell n halved, along its bend or its plane, into cells n and n + 1."""
    for c in range(4):
        cells[n + 1, c] = cells[n, c]
    k = 0 if along_bend else 2
    mid = 0.5 * (cells[n, k] + cells[n, k + 1])
    cells[n, k + 1] = mid
    cells[n + 1, k] = mid


@kernel
def pair_unreachable(table, topo, lim, base, tgt, tol):
    """Whether the target is provably out of reach of a two-segment robot (``_pair_applies``;
    False otherwise, and False where the search runs past PAIR_EVALS cells or finds a
    cell too small to decide): every cell of (θ₂ ≤ its limit) × (φ₂ ∈ [0, 2π]) whose
    residual at the centre exceeds the slopes times its half-widths plus the margin holds
    no solution; the others are halved along their wider term, depth first."""
    if not _pair_applies(table, topo, lim, tgt):
        return False
    g = _pair_of(table, topo, lim, base, tgt, tol)
    cells = np.empty((PAIR_CELLS, 4))
    n = first_cells(cells, g.b2, PAIR_GRID)
    for _ in range(PAIR_EVALS):
        if n == 0:
            return True
        n -= 1
        lo, hi, a, b = cells[n, 0], cells[n, 1], cells[n, 2], cells[n, 3]
        r = _pair_residual(g, 0.5 * (lo + hi), 0.5 * (a + b))
        along, across_ = _pair_slopes(g, hi)
        wt = along * 0.5 * (hi - lo)
        wp = across_ * 0.5 * (b - a)
        if r - wt - wp > g.margin:
            continue
        if r <= 10.0 * g.margin or n + 2 > PAIR_CELLS:
            return False  # a configuration (nearly) meets the target, or no room left
        halve_cell(cells, n, wt >= wp)
        n += 2
    return False
