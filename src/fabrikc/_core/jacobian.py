"""Exact first derivatives of the forward kinematics (eqs. 1–2) with respect to a segment's
bending vector b = θ(cos δ, sin δ) and its length: the clearing's Jacobian (beyond the paper).

In b the segment's transform is smooth through the straight shape. Its rotation is
exp([ω]×) with ω = (b_y, b_x, 0) (eq. 2: a turn by θ about (sin δ, cos δ, 0)), and its end

    p = L·(b_x F, −b_y F, G),   F = (1 − cos θ)/θ²,  G = sin θ/θ   (eq. 1).

So ∂p/∂b_x = L·(F + b_x² F₁, −b_x b_y F₁, b_x G₁) (and likewise for b_y), with F₁ = F′/θ and
G₁ = G′/θ. A change dω turns every frame after the segment's base with angular velocity
J(ω) dω, where J(ω) = I + F [ω]× + H [ω]×² and H = (θ − sin θ)/θ³ (the left Jacobian of SO(3)).
F₁, G₁ and H cancel near θ = 0: their Taylor series below SERIES_BELOW.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ._jit import leaf_kernel
from .vec3 import add, cross, mul

__all__ = ["SegmentRates", "segment_rates", "bend_factors", "SERIES_BELOW"]

#: Below this bend the series branches are used (their first omitted terms are below 3e-14
#: of the value there); above it the closed forms lose at most about 12·eps/θ² to cancellation.
SERIES_BELOW = 0.1


class SegmentRates(NamedTuple):
    """A continuum segment's end position and turn rates, in its base frame: ∂p/∂b_x, ∂p/∂b_y,
    ∂p/∂L, and the angular velocities of its end frame per unit b_x and b_y (per unit L: none)."""

    dp_bx: tuple[float, float, float]
    dp_by: tuple[float, float, float]
    dp_len: tuple[float, float, float]
    turn_bx: tuple[float, float, float]
    turn_by: tuple[float, float, float]


@leaf_kernel
def bend_factors(theta):
    """(F, G, H, F₁, G₁) of the module docstring at bend θ ≥ 0."""
    t2 = theta * theta
    if theta < SERIES_BELOW:
        f = 0.5 - t2 * (1.0 / 24.0 - t2 * (1.0 / 720.0 - t2 / 40320.0))
        g = 1.0 - t2 * (1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 / 5040.0))
        h = 1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 * (1.0 / 5040.0 - t2 / 362880.0))
        f1 = -1.0 / 12.0 + t2 * (1.0 / 180.0 - t2 * (1.0 / 6720.0 - t2 / 453600.0))
        g1 = -1.0 / 3.0 + t2 * (1.0 / 30.0 - t2 * (1.0 / 840.0 - t2 / 45360.0))
        return f, g, h, f1, g1
    s, c = math.sin(theta), math.cos(theta)
    v = 2.0 * math.sin(0.5 * theta) ** 2  # 1 - cos θ without its cancellation
    f = v / t2
    g = s / theta
    h = (theta - s) / (t2 * theta)
    f1 = (theta * s - 2.0 * v) / (t2 * t2)
    g1 = (theta * c - s) / (t2 * theta)
    return f, g, h, f1, g1


@leaf_kernel
def _turn(omega, u, f, h):
    """J(ω) u = u + F ω×u + H ω×(ω×u)."""
    wu = cross(omega, u)
    return add(add(u, mul(f, wu)), mul(h, cross(omega, wu)))


@leaf_kernel
def segment_rates(bx, by, length):
    """The SegmentRates of a continuum segment of bending vector (bx, by) and length L."""
    f, g, h, f1, g1 = bend_factors(math.sqrt(bx * bx + by * by))
    omega = (by, bx, 0.0)
    dp_bx = (length * (f + bx * bx * f1), -length * bx * by * f1, length * bx * g1)
    dp_by = (length * bx * by * f1, -length * (f + by * by * f1), length * by * g1)
    return SegmentRates(dp_bx, dp_by, (bx * f, -by * f, g), _turn(omega, (0.0, 1.0, 0.0), f, h), _turn(omega, (1.0, 0.0, 0.0), f, h))
