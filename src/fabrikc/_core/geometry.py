"""The paper's single-segment geometry (Section II, eqs. 1–7), NaN-safe at θ → 0.

A continuum segment bends by θ in the plane δ over its arc length L. Its end
position is eq. (1), its end rotation eq. (2), the virtual link eq. (3), and θ, δ
follow back from an end direction by eqs. (6), (7). Straight segments translate
along their base z axis. Robot tables: ``layout.Col``.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import entry_kernel, leaf_kernel
from .layout import Col, Kind
from .vec3 import cross, dot, norm

__all__ = [
    "LINK_CAP",
    "FIT_CAP",
    "SMALL",
    "sinc",
    "one_minus_cos_over",
    "link_factor",
    "link_slope",
    "segment_transform",
    "forward_frames",
    "frames_after_base",
    "bend_frame",
    "to_local",
    "bend_of_direction",
    "bend_between",
]

#: Below this |x| the series branches are used (their truncation error is < 1e-16).
SMALL = 1e-4

#: The solver never evaluates the virtual link (eq. 3) beyond this bend: l = L/θ·tan(θ/2)
#: grows without bound at π. Robot tables cap their working limit here (``Col.BEND_WORK``).
LINK_CAP = math.radians(179.0)
#: The least-squares steps (the finish, the baselines) work on θ itself, not on virtual links,
#: and keep the robot's own limit up to this bend: a chain rebuilt from their answer then has
#: links of at most L·tan(FIT_CAP/2)/FIT_CAP ≈ 640 L (finite, to rounding of 1e-13 L).
FIT_CAP = math.pi - 1e-3


@leaf_kernel
def sinc(x):
    """sin(x)/x, with its Taylor series near 0 (no 0/0)."""
    if abs(x) < SMALL:
        return 1.0 - x * x / 6.0
    return math.sin(x) / x


@leaf_kernel
def one_minus_cos_over(theta):
    """(1 - cos θ)/θ = sin(θ/2)·sinc(θ/2): exact for θ → 0 (no cancellation)."""
    h = 0.5 * theta
    return math.sin(h) * sinc(h)


@leaf_kernel
def link_factor(theta):
    """Virtual link length per unit segment length, tan(θ/2)/θ (eq. 3); 1/2 at θ = 0."""
    h = 0.5 * theta
    if abs(h) < SMALL:
        return 0.5 * (1.0 + h * h / 3.0)
    return 0.5 * math.tan(h) / h


@leaf_kernel
def link_slope(theta):
    """d/dθ of :func:`link_factor`, (h/cos²h − tan h)/θ² with h = θ/2 (θ ≥ 0), increasing in θ;
    its series θ/12 + θ³/60 + 17θ⁵/6720 below 0.01, where the formula would cancel."""
    if theta < 0.01:
        t2 = theta * theta
        return theta * (1.0 / 12.0 + t2 * (1.0 / 60.0 + t2 * 17.0 / 6720.0))
    h = 0.5 * theta
    c = math.cos(h)
    return (h / (c * c) - math.tan(h)) / (theta * theta)


@leaf_kernel
def segment_transform(theta, delta, length, out):
    """Write the 4x4 transform from a continuum segment's base to its end frame into ``out``.

    Position eq. (1): L/θ·[cos δ (1-cos θ), sin δ (cos θ-1), sin θ]; rotation eq. (2):
    R_t1 Rz(θ) R_t1ᵀ, a rotation by θ about the base-frame axis (sin δ, cos δ, 0)
    (Rodrigues' formula, written out).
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


@entry_kernel
def forward_frames(table: np.ndarray, base: np.ndarray, cfg: np.ndarray) -> np.ndarray:
    """Frames of the base (index 0) and of every segment end (index i+1), (n+1, 4, 4).

    ``cfg`` (n, 3): rows [θ, δ, L]. Each segment's base frame is the previous
    segment's end frame; straight segments translate along their base z axis.
    """
    n = table.shape[0]
    frames = np.empty((n + 1, 4, 4))
    for r in range(4):
        for c in range(4):
            frames[0, r, c] = base[r, c]
    frames_after_base(table, cfg, frames, np.empty((4, 4)))
    return frames


@leaf_kernel
def frames_after_base(table, cfg, frames, local):
    """frames[1:] of :func:`forward_frames` in place, from frames[0] (the base) and cfg;
    ``local`` (4, 4): work space."""
    for i in range(table.shape[0]):
        prev = frames[i]
        cur = frames[i + 1]
        if table[i, Col.KIND] == Kind.CONTINUUM.value:
            segment_transform(cfg[i, 0], cfg[i, 1], cfg[i, 2], local)
            for r in range(4):
                for c in range(4):
                    acc = 0.0
                    for q in range(4):
                        acc += prev[r, q] * local[q, c]
                    cur[r, c] = acc
        else:
            ln = cfg[i, 2]
            for r in range(4):
                for c in range(4):
                    cur[r, c] = prev[r, c]
            for r in range(3):
                cur[r, 3] = prev[r, 3] + ln * prev[r, 2]


@leaf_kernel
def bend_frame(R, ct, st, cd, sd):
    """R <- R · (eq. 2's rotation for cos θ, sin θ, cos δ, sin δ), in place (R: axes as columns)."""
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


@leaf_kernel
def to_local(R, w):
    """Rᵀ w: a world direction in the frame R (3x3, axes as columns)."""
    return (
        R[0, 0] * w[0] + R[1, 0] * w[1] + R[2, 0] * w[2],
        R[0, 1] * w[0] + R[1, 1] * w[1] + R[2, 1] * w[2],
        R[0, 2] * w[0] + R[1, 2] * w[1] + R[2, 2] * w[2],
    )


@leaf_kernel
def bend_of_direction(w, de_old):
    """The bend (θ, δ, cos θ, sin θ, cos δ, sin δ) that turns a segment's base axis onto
    the direction w given in its base frame (eqs. 6, 7): the cosines and sines come from w
    itself, without a round trip through the angles. δ is free where θ = 0 (or π): de_old
    is kept there.
    """
    wx, wy, wz = w
    sxy = math.sqrt(wx * wx + wy * wy)
    nrm = math.sqrt(sxy * sxy + wz * wz)
    t = math.atan2(sxy, wz)
    if nrm > 0.0:
        ct = wz / nrm
        st = sxy / nrm
    else:  # not a direction: no bend
        ct = 1.0
        st = 0.0
    if sxy > 1e-15:
        return t, math.atan2(-wy, wx), ct, st, wx / sxy, -wy / sxy
    return t, de_old, ct, st, math.cos(de_old), math.sin(de_old)


@leaf_kernel
def bend_between(a, b):
    """(θ, tan(θ/2)/θ) between unit vectors a and b: eqs. (7) and (3) without tan.

    θ = atan2(|a×b|, a·b) (accurate near 0 and π); tan(θ/2) = |a×b|/(1 + a·b).
    Above LINK_CAP the link factor is taken at the cap (it grows without bound at π).
    """
    s = norm(cross(a, b))
    c = dot(a, b)
    t = math.atan2(s, c)
    if t > LINK_CAP:
        return t, link_factor(LINK_CAP)
    if t < 2.0 * SMALL:
        return t, 0.5 + t * t / 24.0
    return t, s / ((1.0 + c) * t)
