"""Compiled entry points: one target (``solve_packed``, ``trace_one``) and many in parallel (``solve_many``).

Both verify the returned configuration by independent forward kinematics
(``forward_frames``, eqs. 1–2, not the solver's joint chain) before reporting.
Arguments are packed into few arrays, since each argument costs time in the
call from Python.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._baselines import METHOD_DLS, METHOD_JACOBIAN, baseline_kernel
from ._kernels import KIND_CONTINUUM, forward_frames
from ._reaching import solve_kernel

# params: [has_dir, tol, max_iter, method, switch_frac, default_start]
P_HAS_DIR = 0
P_TOL = 1
P_MAX_ITER = 2
P_METHOD = 3
P_SWITCH = 4
P_DEFAULT_START = 5  # 1: init_cfg is the robot's straight start, to be fitted to the target
N_PARAMS = 6

# info: what a solve reports
I_ITER = 0
I_RESTARTS = 1
I_POLISH = 2
I_NHIST = 3
I_POS_ERR = 4
I_DIR_ERR = 5
I_LIMITS_OK = 6
I_TIP = 7  # 7..9 tip position, 10..12 tip direction
N_INFO = 13

#: Fraction of the robot's reach below which the Gauss–Newton finish is tried early.
SWITCH_FRACTION = 0.1


def pack_params(has_dir: bool, tol: float, max_iter: int, method: int, default_start: bool) -> np.ndarray:
    """The params array of ``solve_many`` / ``trace_one`` (layout: the P_* indices)."""
    params = np.empty(N_PARAMS)
    params[P_HAS_DIR] = 1.0 if has_dir else 0.0
    params[P_TOL] = tol
    params[P_MAX_ITER] = max_iter
    params[P_METHOD] = method
    params[P_SWITCH] = SWITCH_FRACTION
    params[P_DEFAULT_START] = 1.0 if default_start else 0.0
    return params


@njit(cache=True, error_model="numpy")
def verify(table, base, cfg, target, has_dir, info):
    """Fill info[I_POS_ERR:] from the forward kinematics of cfg."""
    frames = forward_frames(table, base, cfg)
    n = table.shape[0]
    tip = frames[n]
    ex = tip[0, 3] - target[0]
    ey = tip[1, 3] - target[1]
    ez = tip[2, 3] - target[2]
    info[I_POS_ERR] = math.sqrt(ex * ex + ey * ey + ez * ez)
    if has_dir:
        zx = target[3]
        zy = target[4]
        zz = target[5]
        zn = math.sqrt(zx * zx + zy * zy + zz * zz)
        cx = tip[1, 2] * zz - tip[2, 2] * zy
        cy = tip[2, 2] * zx - tip[0, 2] * zz
        cz = tip[0, 2] * zy - tip[1, 2] * zx
        dot = tip[0, 2] * zx + tip[1, 2] * zy + tip[2, 2] * zz
        info[I_DIR_ERR] = math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz) / zn, dot / zn)
    else:
        info[I_DIR_ERR] = 0.0
    ok = True
    for i in range(n):
        ln = cfg[i, 2]
        if ln < table[i, 1] - 1e-9 or ln > table[i, 2] + 1e-9:
            ok = False
        if table[i, 0] == KIND_CONTINUUM and (cfg[i, 0] < -1e-9 or cfg[i, 0] > table[i, 4] + 1e-9):
            ok = False
    info[I_LIMITS_OK] = 1.0 if ok else 0.0
    for r in range(3):
        info[I_TIP + r] = tip[r, 3]
        info[I_TIP + 3 + r] = tip[r, 2]


@njit(cache=True, error_model="numpy")
def default_start(table, base, straight, target):
    """The default start: straight, every variable length (feed, extensible segment,
    straight range) at one common fraction of its range, chosen so that the straight
    robot is as long as the target is far from the base origin (clipped to the ranges).

    A start much longer than the target is far drives the limited reaching phases
    into a wrong basin (the feed runs out to its end with the bends pinned on their
    limits): on case 2 the mid-range start stalled on 2 % of position targets.
    """
    n = table.shape[0]
    start = straight.copy()
    lo = 0.0
    span = 0.0
    for i in range(n):
        lo += table[i, 1]
        span += table[i, 2] - table[i, 1]
    if span > 0.0:
        dx = target[0] - base[0, 3]
        dy = target[1] - base[1, 3]
        dz = target[2] - base[2, 3]
        frac = min(max((math.sqrt(dx * dx + dy * dy + dz * dz) - lo) / span, 0.0), 1.0)
        for i in range(n):
            start[i, 2] = table[i, 1] + frac * (table[i, 2] - table[i, 1])
    return start


@njit(cache=True, error_model="numpy")
def _solve_into(table, base, target, init_cfg, params, hist, cfg_out, info, trace):
    has_dir = params[P_HAS_DIR] != 0.0
    method = int(params[P_METHOD])
    if params[P_DEFAULT_START] != 0.0:
        init_cfg = default_start(table, base, init_cfg, target)
    if method == METHOD_JACOBIAN or method == METHOD_DLS:
        cfg, raw = baseline_kernel(
            table, base, target[:3], target[3:], has_dir, init_cfg, params[P_TOL], int(params[P_MAX_ITER]), method, hist
        )
    else:
        cfg, raw = solve_kernel(
            table,
            base,
            target[:3],
            target[3:],
            has_dir,
            init_cfg,
            params[P_TOL],
            int(params[P_MAX_ITER]),
            method,
            hist,
            params[P_SWITCH],
            trace,
        )
    cfg_out[:, :] = cfg
    info[I_ITER] = raw[0]
    info[I_RESTARTS] = raw[2]
    info[I_POLISH] = raw[3]
    info[I_NHIST] = raw[4]
    verify(table, base, cfg_out, target, has_dir, info)


@njit(cache=True, error_model="numpy")
def checked_target(inputs, target):
    """Copy inputs[:6] to target, the direction normalized; return 0 or a fault code.

    The input checks live here, not in Python, so the call stays cheap:
    -1 position not finite, -2 direction not finite, -3 direction zero.
    """
    for i in range(6):
        target[i] = inputs[i]
    for i in range(3):
        if not math.isfinite(target[i]):
            return -1
    if inputs[6 + P_HAS_DIR] != 0.0:
        for i in range(3, 6):
            if not math.isfinite(target[i]):
                return -2
        norm = math.sqrt(target[3] ** 2 + target[4] ** 2 + target[5] ** 2)
        if not norm > 1e-12:
            return -3
        for i in range(3, 6):
            target[i] /= norm
    return 0


@njit(cache=True, error_model="numpy")
def solve_packed(blob, init_cfg, out, x, y, z, zx, zy, zz, has_dir, tol, max_iter, method, default):
    """The per-call entry: scalars rather than a packed input array, and nothing
    returned but a status, since building, passing and above all returning arrays
    is what a call from Python costs.

    blob: (n+4, 5) = the 4x4 base frame (rows 0–3, columns 0–3) over the robot table;
    (x, y, z), (zx, zy, zz): target position and direction (floats); has_dir, max_iter,
    method, default (1: init_cfg is the straight start, see ``default_start``): ints;
    tol: float. The history is recorded as far as ``out`` has room.
    out: (N_INFO + 3n [+ max_iter + 1]) receives [info | cfg (n, 3) row-major | history].
    Returns 0, a fault code of ``checked_target``, or -4: init_cfg not finite (checked
    here, not in Python, where it cost more than a microsecond).
    """
    n = blob.shape[0] - 4
    base = np.empty((4, 4))
    table = np.empty((n, 5))
    for r in range(4):
        for c in range(4):
            base[r, c] = blob[r, c]
    for i in range(n):
        for c in range(5):
            table[i, c] = blob[4 + i, c]
    info = out[:N_INFO]
    cfg = out[N_INFO : N_INFO + 3 * n].reshape((n, 3))
    hist = out[N_INFO + 3 * n :]
    info[:] = 0.0
    for i in range(n):
        for c in range(3):
            if not math.isfinite(init_cfg[i, c]):
                info[I_ITER] = -4
                return -4
    inputs = np.empty(6 + N_PARAMS)
    inputs[0] = x
    inputs[1] = y
    inputs[2] = z
    inputs[3] = zx
    inputs[4] = zy
    inputs[5] = zz
    inputs[6 + P_HAS_DIR] = has_dir
    inputs[6 + P_TOL] = tol
    inputs[6 + P_MAX_ITER] = max_iter
    inputs[6 + P_METHOD] = method
    inputs[6 + P_SWITCH] = SWITCH_FRACTION
    inputs[6 + P_DEFAULT_START] = default
    target = np.empty(6)
    fault = checked_target(inputs, target)
    if fault != 0:
        info[I_ITER] = fault
        return fault
    _solve_into(table, base, target, init_cfg, inputs[6:], hist, cfg, info, np.empty((0, 1)))
    return 0


@njit(cache=True, error_model="numpy")
def trace_one(table, base, inputs, init_cfg, hist, trace):
    """As ``solve_packed`` (inputs likewise), also recording the joint chain after every phase into ``trace``."""
    cfg = np.zeros((table.shape[0], 3))
    info = np.zeros(N_INFO)
    target = np.empty(6)
    fault = checked_target(inputs, target)
    if fault != 0:
        info[I_ITER] = fault
        return cfg, info
    _solve_into(table, base, target, init_cfg, inputs[6 : 6 + N_PARAMS], hist, cfg, info, trace)
    return cfg, info


@njit(cache=True, parallel=True, error_model="numpy")
def solve_many(table, base, targets, init_cfg, params, cfg_out, info_out):
    """Solve targets (N, 6) in parallel over all threads into cfg_out (N, n, 3), info_out (N, N_INFO)."""
    hist = np.empty(0)
    trace = np.empty((0, 1))
    for j in prange(targets.shape[0]):
        _solve_into(table, base, targets[j], init_cfg, params, hist, cfg_out[j], info_out[j], trace)
