"""Tendon length changes of many configurations (``fabrikc.actuation`` on a batch).

The map is linear in the bend vector (u, v) = θ (cos δ, sin δ) (``fabrikc._actuation``):
Δl_t = Σ_j u_j C[j, t] + v_j S[j, t] + (L⁰_j − L_j) R[j, t], one cos and one sin per segment.
"""

from __future__ import annotations

import math

from numba import prange

import numpy as np

from ._jit import parallel_kernel

Array = np.ndarray  # the entry's annotations, for type checkers (numba types its arguments itself)

__all__ = ["tendon_batch"]


@parallel_kernel
def tendon_batch(cos_map: Array, sin_map: Array, route: Array, rest: Array, cfgs: Array, out: Array) -> None:
    """out (N, T) = the tendon length changes of configurations cfgs (N, n, 3), in parallel;
    cos_map, sin_map, route: (n, T); rest: (n,) the rest lengths L⁰."""
    n, n_t = route.shape
    for i in prange(cfgs.shape[0]):
        for t in range(n_t):
            out[i, t] = 0.0
        for j in range(n):
            th = cfgs[i, j, 0]
            u = th * math.cos(cfgs[i, j, 1])
            v = th * math.sin(cfgs[i, j, 1])
            e = rest[j] - cfgs[i, j, 2]
            for t in range(n_t):
                out[i, t] += u * cos_map[j, t] + v * sin_map[j, t] + e * route[j, t]
