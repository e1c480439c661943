"""The independent check of every solver's answer: the errors of a configuration's tip, by
forward kinematics (``geometry.forward_frames``, eqs. 1–2, not the solver's joint chain), and
whether it keeps the limits."""

from __future__ import annotations

import math

from ._jit import kernel, leaf_kernel
from .geometry import forward_frames
from .layout import TargetKind, Col, Info, Kind
from .vec3 import cross, dot, scaled_norm

__all__ = ["verify"]


@kernel
def verify(table, base, cfg, target, kind, info):
    """Fill info's POS_ERR, DIR_ERR, ORI_ERR, LIMITS_OK, TIP, TIP_DIR and TIP_X from the forward
    kinematics of cfg, for a target row (TARGET_WIDTH,) of the TargetKind value ``kind``."""
    frames = forward_frames(table, base, cfg)
    n = table.shape[0]
    tip = frames[n]
    info[Info.POS_ERR] = scaled_norm((tip[0, 3] - target[0], tip[1, 3] - target[1], tip[2, 3] - target[2]))  # finite for huge targets
    info[Info.DIR_ERR] = _direction_error(tip, target) if kind != TargetKind.POSITION.value else 0.0
    info[Info.ORI_ERR] = _rotation_angle(tip, target) if kind == TargetKind.POSE.value else 0.0
    ok = True
    for i in range(n):
        ln = cfg[i, 2]
        if ln < table[i, Col.LENGTH_MIN] - 1e-9 or ln > table[i, Col.LENGTH_MAX] + 1e-9:
            ok = False
        if table[i, Col.KIND] == Kind.CONTINUUM.value and (cfg[i, 0] < -1e-9 or cfg[i, 0] > table[i, Col.BEND_LIMIT] + 1e-9):
            ok = False
    info[Info.LIMITS_OK] = 1.0 if ok else 0.0
    for r in range(3):
        info[Info.TIP + r] = tip[r, 3]
        info[Info.TIP_DIR + r] = tip[r, 2]
        info[Info.TIP_X + r] = tip[r, 0]


@leaf_kernel
def _direction_error(tip, target):
    """The angle (rad) between the tip's z axis and the target direction target[3:6]."""
    zx = target[3]
    zy = target[4]
    zz = target[5]
    zn = math.sqrt(zx * zx + zy * zy + zz * zz)
    cx = tip[1, 2] * zz - tip[2, 2] * zy
    cy = tip[2, 2] * zx - tip[0, 2] * zz
    cz = tip[0, 2] * zy - tip[1, 2] * zx
    dot = tip[0, 2] * zx + tip[1, 2] * zy + tip[2, 2] * zz
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz) / zn, dot / zn)


@leaf_kernel
def _rotation_angle(tip, target):
    """The angle (rad) of M = R_tipᵀ R*, R* = [x̂*, ẑ* × x̂*, ẑ*] (target[6:9] = x̂*, target[3:6]
    = ẑ*, orthonormal): atan2(|vee(M - Mᵀ)|/2, (tr M - 1)/2), accurate near 0 and near π."""
    z = (target[3], target[4], target[5])
    x = (target[6], target[7], target[8])
    y = cross(z, x)
    tx = (tip[0, 0], tip[1, 0], tip[2, 0])
    ty = (tip[0, 1], tip[1, 1], tip[2, 1])
    tz = (tip[0, 2], tip[1, 2], tip[2, 2])
    sx = 0.5 * (dot(tz, y) - dot(ty, z))  # (M - Mᵀ)/2 with M[a, c] = (tip axis a)·(target axis c)
    sy = 0.5 * (dot(tx, z) - dot(tz, x))
    sz = 0.5 * (dot(ty, x) - dot(tx, y))
    trace = dot(tx, x) + dot(ty, y) + dot(tz, z)
    return math.atan2(math.sqrt(sx * sx + sy * sy + sz * sz), 0.5 * (trace - 1.0))
