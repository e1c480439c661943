"""Python-callable shims of internal kernels, for the tests of the numerical pieces.

The core's internal kernels have no CPython wrapper (they are only called from other
kernels); each shim here is a small jitted function that calls one of them. Not cached:
numba would key a shim's cache on this file alone and run a stale copy of the kernel.
"""

from __future__ import annotations

from numba import njit

from fabrikc._core import clearance, geometry


@njit
def sinc(x):
    return geometry.sinc(x)


@njit
def one_minus_cos_over(theta):
    return geometry.one_minus_cos_over(theta)


@njit
def link_factor(theta):
    return geometry.link_factor(theta)


@njit
def segment_transform(theta, delta, length, out):
    geometry.segment_transform(theta, delta, length, out)


@njit
def bend_frame(R, ct, st, cd, sd):
    geometry.bend_frame(R, ct, st, cd, sd)


@njit
def bend_of_direction(wx, wy, wz, de_old):
    return geometry.bend_of_direction((wx, wy, wz), de_old)


@njit
def segment_clearance(table, base, cfg, i, body, spheres, cutoff):
    return clearance.segment_clearance(table, geometry.forward_frames(table, base, cfg), cfg, i, body, spheres, cutoff)
