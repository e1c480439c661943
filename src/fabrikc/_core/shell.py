"""The shell proof: a three-segment robot's direction that the first two segments cannot
carry, however the last one bends.

For a robot of exactly three continuum segments of fixed length, the first two segments'
ends fill a thin shell around the base (a crescent in every plane through the base axis).
Its **band** (:func:`shell_band`) bounds, for every bin of polar angle γ from the base
axis, the distance from the base of every point the first two segments can reach. It
depends only on the robot, so it is built once with the robot's arrays and carried in the
robot blob (``layout.pack_blob``).

A target with a direction is then provably unreachable (:func:`shell_unreachable`) when
the last segment, ending on the target with the target's direction, cannot start inside
the band: its base lies at p* − c(θ₃) u, c(θ) = L₃ sinc(θ/2) the chord (eq. (3): the chord
is L₃ tan(θ/2)/θ (t₂ + ẑ*)) and u the unit vector at θ₃/2 from ẑ* towards t₂, over every
θ₃ ≤ its limit and every plane. A branch and bound over (θ₃, plane) proves it.

Both halves are bounded by one fact: the chord vector c(θ) u(θ/2) of a segment of length L
moves at most L/2 per radian of θ (|d/dθ| = (L/2)·√(sinc² + sinc'²) at θ/2, and
j₀² + j₁² ≤ 1 for the spherical Bessel functions j₀ = sinc, j₁ = −sinc').

The band relaxes the problem (the tangent at the second segment's end is not matched), so it
proves only part of what is unreachable; it never says "no" where a configuration inside the
limits (as ``check.verify`` reads them) meets the target within the tolerances.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import entry_kernel, kernel, leaf_kernel
from .geometry import sinc, to_local
from .layout import DIRECTION_TOL, Col, Kind
from .proofs import BEND_SLACK, first_cells, halve_cell
from .vec3 import across, add, dot, mul, norm, sub

__all__ = ["shell_band", "shell_unreachable", "shell_applies", "BAND_BINS", "SHELL_EVALS"]

#: Bins of polar angle over [0, π] in the band.
BAND_BINS = 256
#: The band's covering radius per unit length of the first two segments: every point they
#: reach lies within this × (L₁ + L₂) of a sampled one (1/120: 0.75 mm on the paper's case 1).
BAND_RADIUS = 1.0 / 120.0
#: The band's bound on samples (about 0.1 s to build; the paper's case 1 needs 1,200,000).
BAND_SAMPLES = 3_000_000
#: The proof's bound on evaluated cells (about 20 µs), its stack of cells, its first grid.
SHELL_EVALS = 1000
SHELL_CELLS = 256
SHELL_GRID = (4, 16)


@leaf_kernel
def shell_applies(table):
    """Three continuum segments of fixed length, nothing else."""
    if table.shape[0] != 3:
        return False
    for i in range(3):
        if table[i, Col.KIND] != Kind.CONTINUUM.value or table[i, Col.LENGTH_MIN] != table[i, Col.LENGTH_MAX]:
            return False
    return True


@leaf_kernel
def _half_width(r, e):
    """An upper bound of asin(e/r), the polar angles within e of a point at distance r > e
    (asin(x) ≤ (π/3)·x/0.5 below x = 1/2, where asin(x)/x is increasing)."""
    x = e / r
    return 1.0472 * x if x <= 0.5 else math.asin(min(x, 1.0))


@leaf_kernel
def _bins(K, r, g, e):
    """The first and last of K bins of polar angle over [0, π] that a ball of radius e about a
    point at distance r and polar angle g touches (all of them where the ball holds the base)."""
    if r <= e:
        return 0, K - 1
    w = _half_width(r, e)
    return max(0, int((g - w) * K / math.pi)), min(K - 1, int((g + w) * K / math.pi))


@leaf_kernel
def _cover(band, r, z, e):
    """Widen the band by the ball of radius e about a point at distance r from the base and
    height z along its axis: every bin the ball's polar angles touch, by r ± e."""
    k0, k1 = _bins(band.shape[0], r, math.acos(min(1.0, max(-1.0, z / r))) if r > 0.0 else 0.0, e)
    for k in range(k0, k1 + 1):
        band[k, 0] = min(band[k, 0], max(r - e, 0.0))
        band[k, 1] = max(band[k, 1], r + e)


@leaf_kernel
def _cover_row(band, L1, L2, alpha, beta, cos_w, e):
    """Sample the first segment bent by α (in the xz plane), the second by β, in the planes
    ω whose cosines are ``cos_w``: the second's end lies on the circle centre + s(cos ω e1 +
    sin ω ŷ), at distance √(|centre|² + s² + 2 s cos ω centre·e1) and height
    centre_z + s cos ω e1_z (the same for ω and −ω). Each sample widens the band by its ball
    of radius e."""
    c1 = L1 * sinc(0.5 * alpha)
    a = (c1 * math.sin(0.5 * alpha), 0.0, c1 * math.cos(0.5 * alpha))
    t1 = (math.sin(alpha), 0.0, math.cos(alpha))
    e1 = (math.cos(alpha), 0.0, -math.sin(alpha))
    c2 = L2 * sinc(0.5 * beta)
    centre = add(a, mul(c2 * math.cos(0.5 * beta), t1))
    s = c2 * math.sin(0.5 * beta)
    r0, r1, z1 = dot(centre, centre) + s * s, 2.0 * s * dot(centre, e1), s * e1[2]
    for k in range(cos_w.shape[0]):
        _cover(band, math.sqrt(max(r0 + r1 * cos_w[k], 0.0)), centre[2] + z1 * cos_w[k], e)


@entry_kernel
def shell_band(table: np.ndarray) -> np.ndarray:
    """The band (BAND_BINS, 2) of a robot table: for polar angles γ in [kπ/K, (k+1)π/K) from
    the base axis, the least and greatest distance from the base of the first two segments'
    end (base frame; bins they never reach hold (inf, −inf)); (0, 2) where ``shell_applies``
    does not hold.

    The samples: cells of (α, β, ω) in [0, b₁] × [0, b₂] × [0, π], of half-widths h, at
    their centres; a point of a cell lies within (L₁/2 + L₂) h_α + (L₂/2) h_β +
    L₂ sin(β_hi/2) h_ω of its centre's (the first chord moves at most L₁/2 a radian of α
    and turns the second, at most L₂ long, at one radian a radian; the second chord moves at
    most L₂/2 a radian of β; its circle's point at most L₂ sin(β/2) a radian of ω). Each term
    is at most a third of BAND_RADIUS (L₁ + L₂)."""
    if not shell_applies(table):
        return np.empty((0, 2))
    band = np.empty((BAND_BINS, 2))
    band[:, 0] = np.inf
    band[:, 1] = -np.inf
    L1, L2 = table[0, Col.LENGTH_MAX], table[1, Col.LENGTH_MAX]
    b1, b2 = table[0, Col.BEND_LIMIT] + BEND_SLACK, table[1, Col.BEND_LIMIT] + BEND_SLACK
    budget = BAND_RADIUS * (L1 + L2) / 3.0
    # At most about BAND_SAMPLES samples (0.1 s): a coarser band (each term's budget larger)
    # where the robot's proportions would ask for more (a short first segment, long bends).
    mean_sin = 2.0 * (1.0 - math.cos(0.5 * b2)) / b2  # of β/2 over the second bend's range
    count = (0.5 * b1 * (0.5 * L1 + L2)) * (0.5 * b2 * 0.5 * L2) * (0.5 * math.pi * L2 * mean_sin) / budget**3
    budget *= max(1.0, count / BAND_SAMPLES) ** (1.0 / 3.0)
    n_a = int(math.ceil(0.5 * b1 * (0.5 * L1 + L2) / budget))
    n_b = int(math.ceil(0.5 * b2 * 0.5 * L2 / budget))
    h_a, h_b = 0.5 * b1 / n_a, 0.5 * b2 / n_b
    for j in range(n_b):
        beta = (2 * j + 1) * h_b
        k_w = L2 * math.sin(min(beta + h_b, math.pi) / 2.0)
        n_w = max(1, int(math.ceil(0.5 * math.pi * k_w / budget)))
        h_w = 0.5 * math.pi / n_w
        cos_w = np.cos((2.0 * np.arange(n_w) + 1.0) * h_w)
        e = (0.5 * L1 + L2) * h_a + 0.5 * L2 * h_b + k_w * h_w
        for i in range(n_a):
            _cover_row(band, L1, L2, (2 * i + 1) * h_a, beta, cos_w, e)
    return band


@leaf_kernel
def _outside(band, r, g, e):
    """Whether a ball of radius e about a point at distance r and polar angle g misses the
    band; and whether the point itself lies inside its own bin's range (then no smaller
    ball misses it)."""
    K = band.shape[0]
    k0, k1 = _bins(K, r, g, e)
    lo, hi = np.inf, -np.inf
    for k in range(k0, k1 + 1):
        lo, hi = min(lo, band[k, 0]), max(hi, band[k, 1])
    kc = min(K - 1, int(g * K / math.pi))
    return r - e > hi or r + e < lo, band[kc, 0] <= r <= band[kc, 1]


@leaf_kernel
def _wrist(p, d, e1, e2, L3, th, ph):
    """The last segment's base (eq. (3)), bent by θ in the plane at φ about ẑ*: (its distance
    from the base, its polar angle)."""
    u = add(mul(math.cos(0.5 * th), d), mul(math.sin(0.5 * th), add(mul(math.cos(ph), e1), mul(math.sin(ph), e2))))
    b = sub(p, mul(L3 * sinc(0.5 * th), u))
    r = norm(b)
    return r, (math.acos(min(1.0, max(-1.0, b[2] / r))) if r > 0.0 else 0.0)


@leaf_kernel
def _skew(base):
    """‖RᵀR − I‖ (Frobenius) of the base frame's rotation: how far from orthonormal it is."""
    total = 0.0
    for i in range(3):
        for j in range(3):
            v = base[0, i] * base[0, j] + base[1, i] * base[1, j] + base[2, i] * base[2, j] - (1.0 if i == j else 0.0)
            total += v * v
    return math.sqrt(total)


@kernel
def shell_unreachable(pb):
    """Whether the target's direction provably cannot be met where its position is: no base
    of the last segment (``_wrist``, θ₃ ≤ its limit, every plane) lies in the band. A cell of
    (θ₃, φ) whose centre's ball misses the band holds none (the ball's radius: the chord's
    slopes, L₃/2 along θ₃ and L₃ sin(θ_hi/2) across, times the half-widths, plus the
    margin); the others are halved along their wider term, depth first. False where the band
    is empty (``shell_applies``), the target has no direction, a cell's centre lies in the
    band, or the search runs past SHELL_EVALS cells."""
    band = pb.band
    if band.shape[0] == 0 or not pb.tgt.has_dir:
        return False
    base = pb.base
    p = to_local(base, sub(pb.tgt.p, (base[0, 3], base[1, 3], base[2, 3])))  # in the base frame
    d = to_local(base, pb.tgt.z)
    d = mul(1.0 / norm(d), d)
    e1, e2 = across(d)
    L3 = pb.table[2, Col.LENGTH_MAX]
    b3 = pb.table[2, Col.BEND_LIMIT] + BEND_SLACK
    reach = pb.table[0, Col.LENGTH_MAX] + pb.table[1, Col.LENGTH_MAX] + L3
    # A configuration meeting the target within tol and DIRECTION_TOL has its last base
    # within tol + DIRECTION_TOL·L₃ of one for the exact target; its lengths may be 1e-9 off
    # each (``check.verify``); a base rotation R that is orthonormal only to ‖RᵀR − I‖ = s
    # (the robot accepts 1e-6) moves the target seen from the base by less than 4 s (reach +
    # tol); rounding, 1e-12 of the reach.
    margin = pb.opts.tol + DIRECTION_TOL * L3 + 3e-9 + 4.0 * _skew(pb.base) * (reach + pb.opts.tol) + 1e-12 * reach
    cells = np.empty((SHELL_CELLS, 4))
    n = first_cells(cells, b3, SHELL_GRID)
    for _ in range(SHELL_EVALS):
        if n == 0:
            return True
        n -= 1
        lo, hi, a, b = cells[n, 0], cells[n, 1], cells[n, 2], cells[n, 3]
        r, g = _wrist(p, d, e1, e2, L3, 0.5 * (lo + hi), 0.5 * (a + b))
        wt = 0.25 * L3 * (hi - lo)
        wp = 0.5 * L3 * math.sin(min(hi, math.pi) / 2.0) * (b - a)
        missed, inside = _outside(band, r, g, wt + wp + margin)
        if missed:
            continue
        if inside or n + 2 > SHELL_CELLS:
            return False
        halve_cell(cells, n, wt >= wp)
        n += 2
    return False
