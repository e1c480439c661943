"""Compiled kernels: forward kinematics and the FABRIKc reaching phases.

Everything here is numba ``nopython`` code over plain float arrays (no Python
objects in the loops), compiled once and cached on disk (``cache=True``).
Every kernel module compiles with ``error_model="numpy"``: a float division
then carries no zero check (numba's default raises ZeroDivisionError, at the
cost of a branch per division, ~15 % of the run time here). Each division in
these modules is guarded by its own small-value branch instead.
Equation numbers refer to Zhang, Xu et al., "FABRIKc: an Efficient Iterative
Inverse Kinematics Solver for Continuum Robots" (``docs/conventions.md``).

Robot layout (see ``Robot.table``): one row per segment
``[kind, length_min, length_max, bend_limit_rad]`` with kind 0 continuum,
1 rigid, 2 prismatic; ``base`` is the 4x4 base frame. A configuration is an
(n, 3) array of rows ``[theta, delta, length]``.

The solver works on the *joint chain* of the paper (Fig. 1): each continuum
segment k becomes a virtual joint J[k] with two virtual links of length
l[k] = L[k]·tan(θ/2)/θ (eq. 3). Straight segments between continuum segments
lengthen the straight line between two joints; they are grouped into *gaps*
(gap 0 before the first continuum segment, gap m after the last), each with a
total length S[g] in [gmin[g], gmax[g]]. D[k] is the unit direction of the line
leaving joint k-1 and entering joint k: D[0] is the base z axis and D[m] the
tip direction; continuum segment k bends from D[k] to D[k+1].
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

KIND_CONTINUUM = 0
KIND_RIGID = 1
KIND_PRISMATIC = 2

# Below this |x| the series branches are used (their truncation error is < 1e-16).
_SMALL = 1e-4

METHOD_PAPER = 0
METHOD_FABRIKC = 1

#: The solver never evaluates the virtual link (eq. 3) beyond this bend: l = L/θ·tan(θ/2)
#: grows without bound at π. Robot limits are capped here too (``Robot.table`` column 3).
LINK_CAP = math.radians(179.0)


# ---------------------------------------------------------------------------
# Single-segment kinematics, eqs. (1)–(3), NaN-safe at θ → 0.
# ---------------------------------------------------------------------------


@njit(cache=True, inline="always", error_model="numpy")
def sinc(x: float) -> float:
    """sin(x)/x, with its Taylor series near 0 (no 0/0)."""
    if abs(x) < _SMALL:
        return 1.0 - x * x / 6.0
    return math.sin(x) / x


@njit(cache=True, inline="always", error_model="numpy")
def one_minus_cos_over(theta: float) -> float:
    """(1 - cos θ)/θ = sin(θ/2)·sinc(θ/2): exact for θ → 0 (no cancellation)."""
    h = 0.5 * theta
    return math.sin(h) * sinc(h)


@njit(cache=True, inline="always", error_model="numpy")
def link_factor(theta: float) -> float:
    """Virtual link length per unit segment length, tan(θ/2)/θ (eq. 3); 1/2 at θ = 0."""
    h = 0.5 * theta
    if abs(h) < _SMALL:
        return 0.5 * (1.0 + h * h / 3.0)
    return 0.5 * math.tan(h) / h


@njit(cache=True, error_model="numpy")
def segment_transform(theta: float, delta: float, length: float, out: np.ndarray) -> None:
    """Write the 4x4 transform from a continuum segment's base to its end frame.

    Position eq. (1): L/θ·[cos δ (1-cos θ), sin δ (cos θ-1), sin θ];
    rotation eq. (2): R_t1 Rz(θ) R_t1ᵀ, i.e. a rotation by θ about the base-frame
    axis (sin δ, cos δ, 0) (Rodrigues' formula, written out).
    """
    c = math.cos(theta)
    s = math.sin(theta)
    v = 1.0 - c
    sd = math.sin(delta)
    cd = math.cos(delta)
    out[0, 0] = c + sd * sd * v
    out[0, 1] = sd * cd * v
    out[0, 2] = cd * s
    out[1, 0] = sd * cd * v
    out[1, 1] = c + cd * cd * v
    out[1, 2] = -sd * s
    out[2, 0] = -cd * s
    out[2, 1] = sd * s
    out[2, 2] = c
    a = length * one_minus_cos_over(theta)
    out[0, 3] = cd * a
    out[1, 3] = -sd * a
    out[2, 3] = length * sinc(theta)
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True, error_model="numpy")
def forward_frames(table: np.ndarray, base: np.ndarray, cfg: np.ndarray) -> np.ndarray:
    """Frames of the base (index 0) and of every segment end (index i+1), shape (n+1, 4, 4).

    Each segment's base frame is the previous segment's end frame; straight
    segments translate along their base z axis.
    """
    n = table.shape[0]
    frames = np.empty((n + 1, 4, 4))
    frames[0] = base
    local = np.empty((4, 4))
    for i in range(n):
        prev = frames[i]
        cur = frames[i + 1]
        if table[i, 0] == KIND_CONTINUUM:
            segment_transform(cfg[i, 0], cfg[i, 1], cfg[i, 2], local)
            for r in range(4):
                for c in range(4):
                    acc = 0.0
                    for q in range(4):
                        acc += prev[r, q] * local[q, c]
                    cur[r, c] = acc
        else:
            cur[:, :] = prev
            ln = cfg[i, 2]
            for r in range(3):
                cur[r, 3] = prev[r, 3] + ln * prev[r, 2]
    return frames


# ---------------------------------------------------------------------------
# Small vector helpers on scalars (no allocation in the loops).
# ---------------------------------------------------------------------------


@njit(cache=True, inline="always", error_model="numpy")
def _angle(ax, ay, az, bx, by, bz):
    """Angle between unit vectors, eq. (7) written as atan2(|a×b|, a·b) (accurate near 0 and π)."""
    cx = ay * bz - az * by
    cy = az * bx - ax * bz
    cz = ax * by - ay * bx
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)


@njit(cache=True, inline="always", error_model="numpy")
def _bend(ax, ay, az, bx, by, bz, cap):
    """(θ, tan(θ/2)/θ) between unit vectors a and b: eqs. (7) and (3) without tan.

    θ = atan2(|a×b|, a·b) (accurate near 0 and π); tan(θ/2) = |a×b|/(1 + a·b).
    Above ``cap`` the link factor is taken at the cap (it grows without bound at π).
    """
    cx = ay * bz - az * by
    cy = az * bx - ax * bz
    cz = ax * by - ay * bx
    s = math.sqrt(cx * cx + cy * cy + cz * cz)
    c = ax * bx + ay * by + az * bz
    t = math.atan2(s, c)
    if t > cap:
        return t, link_factor(cap)
    if t < 2.0 * _SMALL:
        return t, 0.5 + t * t / 24.0
    return t, s / ((1.0 + c) * t)


@njit(cache=True, inline="always", error_model="numpy")
def _clamp_cone(ux, uy, uz, cx, cy, cz, ca, sa):
    """The unit vector nearest to u inside the cone around unit c whose half-angle has cosine ca, sine sa."""
    dot = ux * cx + uy * cy + uz * cz
    if dot >= ca:
        return ux, uy, uz
    wx = ux - dot * cx
    wy = uy - dot * cy
    wz = uz - dot * cz
    wn = math.sqrt(wx * wx + wy * wy + wz * wz)
    if wn < 1e-12:  # u = -c: any direction on the cone is nearest; pick one perpendicular to c
        if abs(cx) < 0.9:
            wx, wy, wz = 0.0, cz, -cy
        else:
            wx, wy, wz = -cz, 0.0, cx
        wn = math.sqrt(wx * wx + wy * wy + wz * wz)
    f = sa / wn
    return ca * cx + f * wx, ca * cy + f * wy, ca * cz + f * wz


@njit(cache=True, error_model="numpy")
def _clamp_two_cones(ux, uy, uz, ax, ay, az, alpha, ca, sa, bx, by, bz, beta, cb, sb):
    """Nearest unit vector to u inside both cones (a, alpha) and (b, beta).

    (ca, sa) and (cb, sb) are the cosines and sines of alpha and beta. Used when
    the free normal of one virtual joint also fixes the bending of its neighbour
    whose other normal is fixed (the base axis or the target direction), so that
    both bending limits hold. Where the cones do not meet, the first cone wins
    and the vector leans as far towards b as it allows.
    """
    slack = 1e-12
    vx, vy, vz = _clamp_cone(ux, uy, uz, ax, ay, az, ca, sa)
    if vx * bx + vy * by + vz * bz >= cb - slack:
        return vx, vy, vz
    vx, vy, vz = _clamp_cone(ux, uy, uz, bx, by, bz, cb, sb)
    if vx * ax + vy * ay + vz * az >= ca - slack:
        return vx, vy, vz
    c = ax * bx + ay * by + az * bz
    gap = _angle(ax, ay, az, bx, by, bz)
    if gap >= alpha + beta or 1.0 - c * c < 1e-24:
        # No common direction: lean from a towards b by alpha.
        return _clamp_cone(bx, by, bz, ax, ay, az, ca, sa)
    # Intersections of the two boundary circles: x = p·a + q·b ± r·(a×b).
    den = 1.0 - c * c
    p = (ca - c * cb) / den
    q = (cb - c * ca) / den
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    r2 = (1.0 - (p * p + q * q + 2.0 * p * q * c)) / den
    r = math.sqrt(r2) if r2 > 0.0 else 0.0
    x1 = p * ax + q * bx
    y1 = p * ay + q * by
    z1 = p * az + q * bz
    side = 1.0 if ux * nx + uy * ny + uz * nz >= 0.0 else -1.0
    x1 += side * r * nx
    y1 += side * r * ny
    z1 += side * r * nz
    nrm = math.sqrt(x1 * x1 + y1 * y1 + z1 * z1)
    return x1 / nrm, y1 / nrm, z1 / nrm


@njit(cache=True, inline="always", error_model="numpy")
def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


# ---------------------------------------------------------------------------
# Joint-chain layout and conversions.
# ---------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def chain_layout(table):
    """(m, cidx, gap_of, gmin, gmax): continuum indices and straight-gap length ranges."""
    n = table.shape[0]
    m = 0
    for i in range(n):
        if table[i, 0] == KIND_CONTINUUM:
            m += 1
    cidx = np.empty(m, dtype=np.int64)
    gap_of = np.empty(n, dtype=np.int64)
    gmin = np.zeros(m + 1)
    gmax = np.zeros(m + 1)
    k = 0
    for i in range(n):
        if table[i, 0] == KIND_CONTINUUM:
            cidx[k] = i
            gap_of[i] = -1
            k += 1
        else:
            gap_of[i] = k
            gmin[k] += table[i, 1]
            gmax[k] += table[i, 2]
    return m, cidx, gap_of, gmin, gmax


@njit(cache=True, inline="always", error_model="numpy")
def chain_reach(Lmax, gmax):
    """Sum of the longest continuum lengths and straight gaps: the robot's reach (robot units)."""
    reach = gmax[gmax.shape[0] - 1]
    for k in range(Lmax.shape[0]):
        reach += Lmax[k] + gmax[k]
    return reach


@njit(cache=True, error_model="numpy")
def params_from_cfg(table, cfg, cidx, gap_of, gmin, gmax, th, de, L, S):
    """Chain parameters (θ, δ, L per continuum segment; S per gap) from an (n, 3) configuration."""
    m = cidx.shape[0]
    for g in range(m + 1):
        S[g] = 0.0
    for i in range(table.shape[0]):
        if gap_of[i] >= 0:
            S[gap_of[i]] += cfg[i, 2]
    for g in range(m + 1):
        S[g] = _clip(S[g], gmin[g], gmax[g])
    for k in range(m):
        i = cidx[k]
        t = cfg[i, 0]
        d = cfg[i, 1]
        if t < 0.0:  # (-θ, δ) is the same shape as (θ, δ + π)
            t = -t
            d = d + math.pi
        th[k] = t
        if not -math.pi < d <= math.pi:
            d = math.atan2(math.sin(d), math.cos(d))  # into (-π, π]
        de[k] = d
        L[k] = _clip(cfg[i, 2], table[i, 1], table[i, 2])


@njit(cache=True, error_model="numpy")
def cfg_from_params(table, cidx, gap_of, gmin, gmax, th, de, L, S, cfg):
    """Write the (n, 3) configuration; a gap's length is shared out in proportion to each range."""
    for i in range(table.shape[0]):
        g = gap_of[i]
        cfg[i, 0] = 0.0
        cfg[i, 1] = 0.0
        if g >= 0:
            span = gmax[g] - gmin[g]
            frac = (S[g] - gmin[g]) / span if span > 0.0 else 0.0
            cfg[i, 2] = table[i, 1] + frac * (table[i, 2] - table[i, 1])
    for k in range(cidx.shape[0]):
        i = cidx[k]
        cfg[i, 0] = th[k]
        cfg[i, 1] = de[k]
        cfg[i, 2] = L[k]


@njit(cache=True, inline="always", error_model="numpy")
def bend_frame(R, ct, st, cd, sd):
    """R <- R · (eq. 2's rotation for cos θ, sin θ, cos δ, sin δ), in place (R: 3x3 axes as columns)."""
    v = 1.0 - ct
    l00 = ct + sd * sd * v
    l01 = sd * cd * v
    l02 = cd * st
    l11 = ct + cd * cd * v
    l12 = -sd * st
    l20 = -cd * st
    l21 = sd * st
    for r in range(3):
        r0 = R[r, 0]
        r1 = R[r, 1]
        r2 = R[r, 2]
        R[r, 0] = r0 * l00 + r1 * l01 + r2 * l20
        R[r, 1] = r0 * l01 + r1 * l11 + r2 * l21
        R[r, 2] = r0 * l02 + r1 * l12 + r2 * ct


@njit(cache=True, inline="always", error_model="numpy")
def to_local(R, zx, zy, zz):
    """Rᵀ z: a world direction in the frame R."""
    return (
        R[0, 0] * zx + R[1, 0] * zy + R[2, 0] * zz,
        R[0, 1] * zx + R[1, 1] * zy + R[2, 1] * zz,
        R[0, 2] * zx + R[1, 2] * zy + R[2, 2] * zz,
    )


@njit(cache=True, inline="always", error_model="numpy")
def bend_of_direction(wx, wy, wz, de_old):
    """The bend (θ, δ, cos θ, sin θ, cos δ, sin δ) that turns a segment's base axis onto
    the direction w given in its base frame (eqs. 6, 7): the cosines and sines come from w
    itself, without a round trip through the angles. δ is free where θ = 0 (or π): de_old
    is kept there.
    """
    sxy = math.sqrt(wx * wx + wy * wy)
    norm = math.sqrt(sxy * sxy + wz * wz)
    t = math.atan2(sxy, wz)
    if norm > 0.0:
        ct = wz / norm
        st = sxy / norm
    else:  # not a direction: no bend
        ct = 1.0
        st = 0.0
    if sxy > 1e-15:
        return t, math.atan2(-wy, wx), ct, st, wx / sxy, -wy / sxy
    return t, de_old, ct, st, math.cos(de_old), math.sin(de_old)


@njit(cache=True, error_model="numpy")
def chain_from_params(base, th, de, L, S, l, J, D, derive_last, zx, zy, zz, R):
    """Place the joint chain for the parameters; return the tip position (x, y, z).

    eqs. (3)–(4): J[k] = p_kb + l[k]·D[k]; the end frame follows eq. (2).
    With ``derive_last`` the last continuum segment's θ, δ are set (in th, de) so
    that its end direction is exactly (zx, zy, zz): the direction is met exactly.
    R is a 3x3 work array (the current frame's axes as columns).
    """
    m = th.shape[0]
    for r in range(3):
        for c in range(3):
            R[r, c] = base[r, c]
    D[0, 0] = R[0, 2]
    D[0, 1] = R[1, 2]
    D[0, 2] = R[2, 2]
    px = base[0, 3] + S[0] * D[0, 0]
    py = base[1, 3] + S[0] * D[0, 1]
    pz = base[2, 3] + S[0] * D[0, 2]
    for k in range(m):
        if derive_last and k == m - 1:
            wx, wy, wz = to_local(R, zx, zy, zz)
            th[k], de[k], ct, st, cd, sd = bend_of_direction(wx, wy, wz, de[k])
        else:
            ct = math.cos(th[k])
            st = math.sin(th[k])
            cd = math.cos(de[k])
            sd = math.sin(de[k])
        lk = L[k] * link_factor(th[k])
        l[k] = lk
        J[k, 0] = px + lk * D[k, 0]
        J[k, 1] = py + lk * D[k, 1]
        J[k, 2] = pz + lk * D[k, 2]
        bend_frame(R, ct, st, cd, sd)  # eq. (2)
        D[k + 1, 0] = R[0, 2]
        D[k + 1, 1] = R[1, 2]
        D[k + 1, 2] = R[2, 2]
        step = lk + S[k + 1]
        px = J[k, 0] + step * D[k + 1, 0]
        py = J[k, 1] + step * D[k + 1, 1]
        pz = J[k, 2] + step * D[k + 1, 2]
    return px, py, pz


@njit(cache=True, error_model="numpy")
def angles_from_chain(base, D, th, de, R):
    """θ, δ of every continuum segment from the chain's line directions (eqs. 6, 7, 13).

    Walks the frames (eq. 2) from the base; δ is kept where θ = 0 (δ is then free).
    """
    m = th.shape[0]
    for r in range(3):
        for c in range(3):
            R[r, c] = base[r, c]
    for k in range(m):
        wx, wy, wz = to_local(R, D[k + 1, 0], D[k + 1, 1], D[k + 1, 2])
        th[k], de[k], ct, st, cd, sd = bend_of_direction(wx, wy, wz, de[k])
        bend_frame(R, ct, st, cd, sd)
