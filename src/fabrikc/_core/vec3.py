"""3-vectors as tuples of three floats inside the kernels (registers: no allocation).

Each helper keeps the order of operations of the written-out x/y/z form, so a
kernel written with them computes bit for bit what the unrolled lines did.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import leaf_kernel

__all__ = ["row", "put", "add", "sub", "mul", "axpy", "dot", "cross", "norm", "scaled_norm", "unit_or", "across", "angle"]


@leaf_kernel
def row(a, k):
    """Row k of an (n, 3) array as a 3-vector."""
    return (a[k, 0], a[k, 1], a[k, 2])


@leaf_kernel
def put(a, k, v):
    """Write the 3-vector v into row k of an (n, 3) array."""
    a[k, 0] = v[0]
    a[k, 1] = v[1]
    a[k, 2] = v[2]


@leaf_kernel
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@leaf_kernel
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@leaf_kernel
def mul(s, a):
    """s·a for a scalar s."""
    return (s * a[0], s * a[1], s * a[2])


@leaf_kernel
def axpy(a, s, b):
    """a + s·b."""
    return (a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2])


@leaf_kernel
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@leaf_kernel
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@leaf_kernel
def norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@leaf_kernel
def scaled_norm(v):
    """|v| of a 3-vector, finite for huge components too: the plain formula where its squares
    stay finite (as everywhere else in the core), rescaled where they would overflow."""
    plain = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if plain < np.inf:
        return plain
    m = max(abs(v[0]), abs(v[1]), abs(v[2]))
    if m == np.inf:
        return m
    return m * math.sqrt((v[0] / m) ** 2 + (v[1] / m) ** 2 + (v[2] / m) ** 2)


@leaf_kernel
def unit_or(a, fallback):
    """a / |a|, or ``fallback`` where |a| ≤ 1e-300 (no direction to speak of)."""
    n = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    if n > 1e-300:
        return (a[0] / n, a[1] / n, a[2] / n)
    return fallback


@leaf_kernel
def across(z):
    """Two unit vectors e1, e2 = z × e1 across the unit vector z (e1 = (1, 0, 0) for z = 0)."""
    e1 = unit_or(cross(z, (1.0, 0.0, 0.0) if abs(z[0]) < 0.9 else (0.0, 1.0, 0.0)), (1.0, 0.0, 0.0))
    return e1, cross(z, e1)


@leaf_kernel
def angle(a, b):
    """Angle between unit vectors, eq. (7) as atan2(|a×b|, a·b) (accurate near 0 and π)."""
    c = cross(a, b)
    return math.atan2(norm(c), dot(a, b))
