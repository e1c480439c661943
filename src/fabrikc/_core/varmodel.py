"""The least-squares variables, forward kinematics on them (eqs. 1–3) and its Jacobian.

Variables (:class:`Vars`): per continuum segment whose bending is free, the bending
vector b = θ(cos δ, sin δ) (smooth at θ = 0; its limit is a disc |b| ≤ θ_max); then
each extensible length and each variable straight gap, in units of the robot's reach
(so that every Jacobian column has the same size). Used by the finish and the baselines.

Written on the bending vector b = θ(cos δ, sin δ) so that it needs one sin/cos pair
per segment: cos δ = b_x/θ, sin δ = b_y/θ, tan(θ/2) = sin θ/(1 + cos θ). With fewer
free bending vectors than segments (``Vars.nb = m - 1``), the last segment's bend is
the one that turns its base axis onto the target direction z (eqs. 6, 7).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import inlined_kernel, leaf_kernel
from .geometry import FIT_CAP, LINK_CAP, bend_frame, to_local
from .constraints import reach_of
from .target import roll_error
from .vec3 import axpy

__all__ = [
    "FD_STEP",
    "Vars",
    "variables",
    "pack_vars",
    "unpack_vars",
    "TipModel",
    "VarModel",
    "tip_of",
    "tip_values",
    "roll_values",
    "pose_residual",
    "model_values",
    "fd_jacobian",
]


#: Forward-difference step of every Jacobian column (variable units).
FD_STEP = 1e-7


class Vars(NamedTuple):
    """Layout of the variables x (nx,): 2·nb bending components first, then one per
    extensible length (ext_pos[k], -1 if fixed) and per variable gap (var_pos[g])."""

    nb: int
    ext_pos: np.ndarray  # (m,) int
    var_pos: np.ndarray  # (m+1,) int
    nx: int
    scale: float  # the robot's reach: lengths are x·scale
    lo: np.ndarray  # (nx,) lower bounds (-inf for bending components)
    hi: np.ndarray  # (nx,) upper bounds


@inlined_kernel
def variables(nb, lim):
    """The variable layout for nb free bending vectors and the limits' variable lengths."""
    m = lim.Lmin.shape[0]
    pos = np.full(2 * m + 1, -1, dtype=np.int64)
    ext_pos = pos[:m]
    var_pos = pos[m:]
    nx = 2 * nb
    for k in range(m):
        if lim.Lmax[k] > lim.Lmin[k]:
            ext_pos[k] = nx
            nx += 1
    for g in range(m + 1):
        if lim.gmax[g] > lim.gmin[g]:
            var_pos[g] = nx
            nx += 1
    scale = max(reach_of(lim), 1e-300)
    bounds = np.empty((2, nx))
    lo = bounds[0]
    hi = bounds[1]
    for j in range(nx):
        lo[j] = -np.inf
        hi[j] = np.inf
    for k in range(m):
        if ext_pos[k] >= 0:
            lo[ext_pos[k]] = lim.Lmin[k] / scale
            hi[ext_pos[k]] = lim.Lmax[k] / scale
    for g in range(m + 1):
        if var_pos[g] >= 0:
            lo[var_pos[g]] = lim.gmin[g] / scale
            hi[var_pos[g]] = lim.gmax[g] / scale
    return Vars(nb, ext_pos, var_pos, nx, scale, lo, hi)


@leaf_kernel
def pack_vars(var, ch, x):
    """(θ, δ, L, S) of a chain -> variables x."""
    for k in range(var.nb):
        x[2 * k] = ch.th[k] * math.cos(ch.de[k])
        x[2 * k + 1] = ch.th[k] * math.sin(ch.de[k])
    for k in range(ch.L.shape[0]):
        if var.ext_pos[k] >= 0:
            x[var.ext_pos[k]] = ch.L[k] / var.scale
    for g in range(ch.S.shape[0]):
        if var.var_pos[g] >= 0:
            x[var.var_pos[g]] = ch.S[g] / var.scale


@leaf_kernel
def unpack_vars(var, x, ch):
    """Variables x -> (θ, δ, L, S) of the chain; δ is kept where θ = 0."""
    for k in range(var.nb):
        t = math.sqrt(x[2 * k] ** 2 + x[2 * k + 1] ** 2)
        ch.th[k] = t
        if t > 0.0:
            ch.de[k] = math.atan2(x[2 * k + 1], x[2 * k])
    for k in range(ch.L.shape[0]):
        if var.ext_pos[k] >= 0:
            ch.L[k] = x[var.ext_pos[k]] * var.scale
    for g in range(ch.S.shape[0]):
        if var.var_pos[g] >= 0:
            ch.S[g] = x[var.var_pos[g]] * var.scale


class TipModel(NamedTuple):
    """What the tip of variables x depends on besides x."""

    var: Vars
    base: np.ndarray  # (4, 4) base frame
    z: tuple[float, float, float]  # the target direction (the derived last bend's aim)
    L: np.ndarray  # (m,) arc lengths where fixed
    S: np.ndarray  # (m+1,) gaps where fixed
    R: np.ndarray  # (3, 3) work: the frame of the segment being walked (the tip frame after tip_of)


@leaf_kernel
def _length(x, pos, scale, fixed):
    return x[pos] * scale if pos >= 0 else fixed


@leaf_kernel
def tip_of(model, x):
    """Tip position and the last segment's bend θ for variables x: (p, θ_last)."""
    var = model.var
    base = model.base
    R = model.R
    for r in range(3):
        for c in range(3):
            R[r, c] = base[r, c]
    p = axpy((base[0, 3], base[1, 3], base[2, 3]), _length(x, var.var_pos[0], var.scale, model.S[0]), (R[0, 2], R[1, 2], R[2, 2]))
    t = 0.0
    for k in range(model.L.shape[0]):
        if k < var.nb:
            bx = x[2 * k]
            by = x[2 * k + 1]
            t = math.sqrt(bx * bx + by * by)
            if t > 1e-300:
                cd = bx / t
                sd = by / t
            else:
                cd = 1.0
                sd = 0.0
            st = math.sin(t)
            ct = math.cos(t)
        else:  # derived from ẑ*: w = Rᵀ ẑ* is the end direction in the segment's base frame
            wx, wy, wz = to_local(R, model.z)
            st = math.sqrt(wx * wx + wy * wy)
            ct = wz
            t = math.atan2(st, ct)
            if st > 1e-15:
                cd = wx / st
                sd = -wy / st
            else:
                cd = 1.0
                sd = 0.0
        if t > LINK_CAP:  # tan(θ/2)/θ, not sin/(1 + cos): 1 + cos θ cancels near π
            tc = min(t, FIT_CAP)
            g = math.tan(0.5 * tc) / tc
        elif t < 2e-4:
            g = 0.5 + t * t / 24.0
        else:
            g = st / ((1.0 + ct) * t)
        lk = _length(x, var.ext_pos[k], var.scale, model.L[k]) * g
        p = axpy(p, lk, (R[0, 2], R[1, 2], R[2, 2]))
        bend_frame(R, ct, st, cd, sd)
        p = axpy(p, lk + _length(x, var.var_pos[k + 1], var.scale, model.S[k + 1]), (R[0, 2], R[1, 2], R[2, 2]))
    return p, t


@leaf_kernel
def tip_values(model, x, out):
    """The value function of the finish: out[:4] = [tip position, θ_last]."""
    p, t = tip_of(model, x)
    out[0] = p[0]
    out[1] = p[1]
    out[2] = p[2]
    out[3] = t


@leaf_kernel
def roll_values(model, x, out, tx, ty):
    """The finish's values with a full pose: out[:5] = [tip position, ψ, θ_last], ψ the roll
    about ẑ* from the target's x̂* = tx (``target.roll_error``; ty: ŷ*)."""
    p, t = tip_of(model, x)
    out[0] = p[0]
    out[1] = p[1]
    out[2] = p[2]
    out[3] = roll_error(model.R, tx, ty)
    out[4] = t


class VarModel(NamedTuple):
    """A value function of the variables: the tip model, the target, and which values."""

    tip: TipModel
    tp: tuple[float, float, float]
    tz: tuple[float, float, float]
    has_dir: bool
    pose: bool  # True: the pose residual (the baselines); False: [tip position, (ψ,) θ_last] (the finish)
    roll: bool  # the finish's values include the roll ψ (``roll_values``)
    tx: tuple[float, float, float]  # the target's x̂* (with roll)
    ty: tuple[float, float, float]  # the target's ŷ* (with roll)


@leaf_kernel
def pose_residual(model, x, e):
    """e = [p - p*, w (ẑ - ẑ*)] (w: the reach, direction in length units), or the position
    part alone without a direction; returns (position error, direction error (rad))."""
    p, _t = tip_of(model.tip, x)
    tp = model.tp
    e[0] = p[0] - tp[0]
    e[1] = p[1] - tp[1]
    e[2] = p[2] - tp[2]
    pos = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    ang = 0.0
    if model.has_dir:
        R = model.tip.R
        tz = model.tz
        scale = model.tip.var.scale
        e[3] = scale * (R[0, 2] - tz[0])
        e[4] = scale * (R[1, 2] - tz[1])
        e[5] = scale * (R[2, 2] - tz[2])
        cx = R[1, 2] * tz[2] - R[2, 2] * tz[1]
        cy = R[2, 2] * tz[0] - R[0, 2] * tz[2]
        cz = R[0, 2] * tz[1] - R[1, 2] * tz[0]
        dot = R[0, 2] * tz[0] + R[1, 2] * tz[1] + R[2, 2] * tz[2]
        ang = math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), dot)
    return pos, ang


@leaf_kernel
def model_values(model, x, out):
    """The model's value function of x into out: the pose residual, or [tip, θ_last]."""
    if model.pose:
        pose_residual(model, x, out)
    else:
        if model.roll:
            roll_values(model.tip, x, out, model.tx, model.ty)
        else:
            tip_values(model.tip, x, out)


@leaf_kernel
def fd_jacobian(model, x, v, rows, jac, xt, vt):
    """jac[:rows] = ∂values/∂x at x by forward differences (v: values at x; xt, vt: work),
    of the model's value function (:func:`model_values`)."""
    for j in range(x.shape[0]):
        for i in range(x.shape[0]):
            xt[i] = x[i]
        xt[j] += FD_STEP
        model_values(model, xt, vt)
        for i in range(rows):
            jac[i, j] = (vt[i] - v[i]) / FD_STEP
