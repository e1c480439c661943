"""The body's clearance to spheres, compiled: the least over every segment's backbone of the
distance to each sphere's surface, minus the segment's body radius (``docs/conventions.md``).

Closed form per backbone and sphere: on an arc, the nearest point of the arc's circle to the
sphere's centre when it lies within the arc's angle range, else the nearer end; on a straight
backbone, the clamped projection. One pose in microseconds: the restarts among obstacles test
every solution they find.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import entry_kernel, leaf_kernel
from .geometry import forward_frames
from .layout import Col, Kind
from .vec3 import axpy, dot, mul, norm, row, sub

__all__ = ["segment_clearance", "sphere_clearance", "many_clearances", "STRAIGHT_BELOW"]

#: Below this bend a backbone is taken as its base tangent line, off the arc by at most L·θ/2
#: (5e-13·L here; at θ = 0 the arc's circle has no finite radius). The arc's own formula
#: (``_to_sphere``) forms no terms of size (L/θ)² and holds down to it.
STRAIGHT_BELOW = 1e-12


@leaf_kernel
def _column(frames, i, c):
    """Column c of frame i's upper rows: an axis (c < 3) or the origin (c = 3)."""
    return (frames[i, 0, c], frames[i, 1, c], frames[i, 2, c])


@leaf_kernel
def _bend_direction(frames, i, delta):
    """The unit vector from segment i's base toward its arc's centre of curvature: (cos δ,
    -sin δ, 0) in its base frame (eq. 1), exact at any bend."""
    c, s = math.cos(delta), -math.sin(delta)
    return (c * frames[i, 0, 0] + s * frames[i, 0, 1], c * frames[i, 1, 0] + s * frames[i, 1, 1], c * frames[i, 2, 0] + s * frames[i, 2, 1])


@leaf_kernel
def _to_sphere(origin, tangent, end, bend, theta, length, center, radius):
    """(signed distance from the backbone to the sphere's surface, arc length where it occurs).

    On an arc, in its plane's coordinates from the base (w_t along the tangent, w_n toward the
    centre of curvature, at ρ = L/θ): the nearest point of the circle lies at angle
    φ = atan2(w_t, ρ − w_n), and the distance to the circle's plane and the radial gap
    hypot(ρ − w_n, w_t) − ρ = (w_n² + w_t² − 2ρ w_n)/(hypot + ρ) are formed without terms of
    size ρ² (at θ = 1e-6 on a 30 mm segment, ρ² = 9e14 mm²: its rounding alone is 0.1 mm²).
    """
    if theta < STRAIGHT_BELOW or length == 0.0:
        rel = sub(center, origin)
        s = min(max(dot(rel, tangent), 0.0), length)
        return norm(axpy(rel, -s, tangent)) - radius, s
    rho = length / theta
    w = sub(center, origin)
    wt = dot(w, tangent)
    wn = dot(w, bend)
    off = axpy(axpy(w, -wt, tangent), -wn, bend)  # off the arc's plane
    a = rho - wn
    phi = math.atan2(wt, a)
    if 0.0 <= phi <= theta:
        radial = (wn * wn + wt * wt - 2.0 * rho * wn) / (math.hypot(a, wt) + rho)
        return math.sqrt(dot(off, off) + radial * radial) - radius, rho * phi
    to_base = norm(sub(center, origin))
    to_end = norm(sub(center, end))
    if to_end < to_base:
        return to_end - radius, length
    return to_base - radius, 0.0


@leaf_kernel
def segment_clearance(table, frames, cfg, i, body, spheres, cutoff):
    """(clearance, arc length s, sphere index) of segment i's body to the nearest sphere:
    its backbone's distance to each sphere's surface less its radius ``body`` ((inf, 0, -1)
    without spheres). ``frames``: ``geometry.forward_frames`` of ``cfg``.

    Spheres whose clearance provably exceeds ``cutoff`` are passed over: every point of a
    backbone of length L lies within L/2 of its chord's midpoint (|q - o| ≤ s and
    |q - e| ≤ L - s along it). So a result above ``cutoff`` only says "more than cutoff".
    """
    origin, tangent, end = _column(frames, i, 3), _column(frames, i, 2), _column(frames, i + 1, 3)
    theta = cfg[i, 0] if table[i, Col.KIND] == Kind.CONTINUUM.value else 0.0
    bend = _bend_direction(frames, i, cfg[i, 1]) if theta >= STRAIGHT_BELOW else tangent  # unused on a line
    mid = mul(0.5, (origin[0] + end[0], origin[1] + end[1], origin[2] + end[2]))
    reach = 0.5 * cfg[i, 2] + body + cutoff
    best, at, which = np.inf, 0.0, -1
    for j in range(spheres.shape[0]):
        if norm(sub(row(spheres, j), mid)) - spheres[j, 3] > reach:
            continue
        d, s = _to_sphere(origin, tangent, end, bend, theta, cfg[i, 2], row(spheres, j), spheres[j, 3])
        if d - body < best:
            best, at, which = d - body, s, j
    return best, at, which


@entry_kernel
def sphere_clearance(table: np.ndarray, base: np.ndarray, cfg: np.ndarray, body: np.ndarray, spheres: np.ndarray, out: np.ndarray) -> None:
    """The least clearance of the body in configuration ``cfg`` (n, 3) to the spheres
    (``spheres`` (m, 4): rows [x, y, z, radius]); ``body`` (n,): each segment's radius. Writes
    ``out`` (4,) = [distance, segment, s, sphere] ([inf, -1, 0, -1] without spheres)."""
    frames = forward_frames(table, base, cfg)
    out[0], out[1], out[2], out[3] = np.inf, -1.0, 0.0, -1.0
    for i in range(table.shape[0]):
        d, s, j = segment_clearance(table, frames, cfg, i, body[i], spheres, np.inf)
        if d < out[0]:
            out[0], out[1], out[2], out[3] = d, float(i), s, float(j)


@entry_kernel
def many_clearances(table: np.ndarray, base: np.ndarray, cfgs: np.ndarray, body: np.ndarray, spheres: np.ndarray, out: np.ndarray) -> None:
    """:func:`sphere_clearance` of every configuration of ``cfgs`` (N, n, 3), written to the
    rows of ``out`` (N, 4)."""
    for k in range(cfgs.shape[0]):
        sphere_clearance(table, base, cfgs[k], body, spheres, out[k])
