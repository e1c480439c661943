"""The paper's virtual-joint chain (Fig. 1) and its conversions to and from configurations.

Each continuum segment k becomes a virtual joint J[k] with two virtual links of length
l[k] = L[k]·tan(θ/2)/θ (eq. 3). Straight segments between continuum segments lengthen
the straight line between two joints; they are grouped into *gaps* (gap 0 before the
first continuum segment, gap m after the last), each with a total length S[g]. D[k] is
the unit direction of the line leaving joint k-1 and entering joint k: D[0] is the base
z axis and D[m] the tip direction; continuum segment k bends from D[k] to D[k+1].

Shapes, for m continuum segments: θ, δ, L, l (m,); J (m, 3); S (m+1,); D (m+1, 3).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import inlined_kernel, leaf_kernel
from .arrays import copy1, copy2
from .constraints import clip
from .geometry import bend_frame, bend_of_direction, link_factor, to_local
from .layout import Col, Kind
from .vec3 import axpy, row

__all__ = [
    "Topology",
    "Chain",
    "Kept",
    "topology",
    "chain_sizes",
    "kept_sizes",
    "chain_in",
    "kept_in",
    "params_from_cfg",
    "start_deltas",
    "cfg_from_params",
    "chain_from_params",
    "angles_from_chain",
    "keep",
    "load_kept",
    "tip_error",
]


class Topology(NamedTuple):
    """Where the continuum segments are: m of them, at table rows cidx (m,); gap_of (n,)
    gives each straight segment's gap (-1 for a continuum segment)."""

    m: int
    cidx: np.ndarray
    gap_of: np.ndarray


class Chain(NamedTuple):
    """The joint chain and its parameters (arrays written in place by the phases)."""

    th: np.ndarray  # (m,) θ per continuum segment
    de: np.ndarray  # (m,) δ
    L: np.ndarray  # (m,) arc lengths
    S: np.ndarray  # (m+1,) gap lengths
    l: np.ndarray  # (m,) virtual link lengths (eq. 3)
    J: np.ndarray  # (m, 3) virtual joints (eqs. 4, 5)
    D: np.ndarray  # (m+1, 3) line directions


class Kept(NamedTuple):
    """A chain kept for later: its directions, arc lengths and gaps (θ, δ follow from D)."""

    D: np.ndarray
    L: np.ndarray
    S: np.ndarray


@inlined_kernel
def topology(table):
    """The continuum segments' table rows and every straight segment's gap."""
    n = table.shape[0]
    m = 0
    for i in range(n):
        if table[i, Col.KIND] == Kind.CONTINUUM.value:
            m += 1
    cidx = np.empty(m, dtype=np.int64)
    gap_of = np.empty(n, dtype=np.int64)
    k = 0
    for i in range(n):
        if table[i, Col.KIND] == Kind.CONTINUUM.value:
            cidx[k] = i
            gap_of[i] = -1
            k += 1
        else:
            gap_of[i] = k
    return Topology(m, cidx, gap_of)


@inlined_kernel
def chain_sizes(m):
    """(floats, rows of three) a Chain of m continuum segments takes (see :func:`chain_in`)."""
    return 4 * m + (m + 1), m + (m + 1)


@inlined_kernel
def kept_sizes(m):
    """(floats, rows of three) a Kept takes (see :func:`kept_in`)."""
    return m + (m + 1), m + 1


@inlined_kernel
def chain_in(flat, f, rows, r, m):
    """A Chain cut from the 1-D buffer ``flat`` at f and the (·, 3) buffer ``rows`` at row r;
    returns (chain, next f, next r). Row slices, not reshapes: they cost less."""
    th = flat[f : f + m]
    de = flat[f + m : f + 2 * m]
    L = flat[f + 2 * m : f + 3 * m]
    l = flat[f + 3 * m : f + 4 * m]
    S = flat[f + 4 * m : f + 5 * m + 1]
    J = rows[r : r + m]
    D = rows[r + m : r + 2 * m + 1]
    return Chain(th, de, L, S, l, J, D), f + 5 * m + 1, r + 2 * m + 1


@inlined_kernel
def kept_in(flat, f, rows, r, m):
    """A Kept cut from ``flat`` at f and ``rows`` at r; returns (kept, next f, next r)."""
    return Kept(rows[r : r + m + 1], flat[f : f + m], flat[f + m : f + 2 * m + 1]), f + 2 * m + 1, r + m + 1


@leaf_kernel
def params_from_cfg(table, topo, lim, cfg, ch):
    """θ, δ, L per continuum segment and S per gap (into ch) from an (n, 3) configuration."""
    m = topo.m
    for g in range(m + 1):
        ch.S[g] = 0.0
    for i in range(table.shape[0]):
        if topo.gap_of[i] >= 0:
            ch.S[topo.gap_of[i]] += cfg[i, 2]
    for g in range(m + 1):
        ch.S[g] = clip(ch.S[g], lim.gmin[g], lim.gmax[g])
    start_deltas(table, topo, cfg, ch.de)
    for k in range(m):
        i = topo.cidx[k]
        t = cfg[i, 0]
        ch.th[k] = -t if t < 0.0 else t
        ch.L[k] = clip(cfg[i, 2], table[i, Col.LENGTH_MIN], table[i, Col.LENGTH_MAX])


@leaf_kernel
def start_deltas(table, topo, cfg, de):
    """δ per continuum segment of an (n, 3) configuration, in (-π, π]; (-θ, δ) is the
    same shape as (θ, δ + π)."""
    for k in range(topo.m):
        i = topo.cidx[k]
        d = cfg[i, 1]
        if cfg[i, 0] < 0.0:
            d = d + math.pi
        if not -math.pi < d <= math.pi:
            d = math.atan2(math.sin(d), math.cos(d))  # into (-π, π]
        de[k] = d


@leaf_kernel
def cfg_from_params(table, topo, lim, th, de, L, S, cfg):
    """Write the (n, 3) configuration; a gap's length is shared out in proportion to each range."""
    for i in range(table.shape[0]):
        g = topo.gap_of[i]
        cfg[i, 0] = 0.0
        cfg[i, 1] = 0.0
        if g >= 0:
            span = lim.gmax[g] - lim.gmin[g]
            frac = (S[g] - lim.gmin[g]) / span if span > 0.0 else 0.0
            cfg[i, 2] = table[i, Col.LENGTH_MIN] + frac * (table[i, Col.LENGTH_MAX] - table[i, Col.LENGTH_MIN])
    for k in range(topo.m):
        i = topo.cidx[k]
        cfg[i, 0] = th[k]
        cfg[i, 1] = de[k]
        cfg[i, 2] = L[k]


@leaf_kernel
def chain_from_params(base, ch, derive_last, z, R):
    """Place the joint chain for its parameters; return the tip position.

    eqs. (3)–(4): J[k] = p_kb + l[k]·D[k]; the end frame follows eq. (2). With
    ``derive_last`` the last continuum segment's θ, δ are set so that its end
    direction is exactly z (a unit 3-vector): the direction is met exactly.
    R is a 3x3 work array (the current frame's axes as columns).
    """
    m = ch.th.shape[0]
    for r in range(3):
        for c in range(3):
            R[r, c] = base[r, c]
    D = ch.D
    D[0, 0] = R[0, 2]
    D[0, 1] = R[1, 2]
    D[0, 2] = R[2, 2]
    p = axpy((base[0, 3], base[1, 3], base[2, 3]), ch.S[0], row(D, 0))
    for k in range(m):
        if derive_last and k == m - 1:
            ch.th[k], ch.de[k], ct, st, cd, sd = bend_of_direction(to_local(R, z), ch.de[k])
        else:
            ct = math.cos(ch.th[k])
            st = math.sin(ch.th[k])
            cd = math.cos(ch.de[k])
            sd = math.sin(ch.de[k])
        lk = ch.L[k] * link_factor(ch.th[k])
        ch.l[k] = lk
        j = axpy(p, lk, row(D, k))
        ch.J[k, 0] = j[0]
        ch.J[k, 1] = j[1]
        ch.J[k, 2] = j[2]
        bend_frame(R, ct, st, cd, sd)  # eq. (2)
        D[k + 1, 0] = R[0, 2]
        D[k + 1, 1] = R[1, 2]
        D[k + 1, 2] = R[2, 2]
        p = axpy(j, lk + ch.S[k + 1], row(D, k + 1))
    return p


@leaf_kernel
def angles_from_chain(base, D, th, de, R):
    """θ, δ of every continuum segment from a chain's line directions D (eqs. 6, 7, 13).

    Walks the frames (eq. 2) from the base; δ is kept where θ = 0 (δ is then free).
    """
    m = th.shape[0]
    for r in range(3):
        for c in range(3):
            R[r, c] = base[r, c]
    for k in range(m):
        th[k], de[k], ct, st, cd, sd = bend_of_direction(to_local(R, row(D, k + 1)), de[k])
        bend_frame(R, ct, st, cd, sd)


@leaf_kernel
def keep(src, dst):
    """Copy a chain's directions, lengths and gaps (a Chain or a Kept) into the Kept dst."""
    copy2(dst.D, src.D)
    copy1(dst.L, src.L, src.L.shape[0])
    copy1(dst.S, src.S, src.S.shape[0])


@leaf_kernel
def load_kept(base, kept, ch, R):
    """The parameters (θ, δ, L, S) of a kept chain into ch (its J, l are not placed)."""
    angles_from_chain(base, kept.D, ch.th, ch.de, R)
    copy1(ch.L, kept.L, kept.L.shape[0])
    copy1(ch.S, kept.S, kept.S.shape[0])


@leaf_kernel
def tip_error(p, tp):
    """|p - p*| (eq. 8)."""
    return math.sqrt((p[0] - tp[0]) ** 2 + (p[1] - tp[1]) ** 2 + (p[2] - tp[2]) ** 2)
