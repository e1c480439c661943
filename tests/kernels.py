"""Python-callable shims of internal kernels, for the tests of the numerical pieces.

The core's internal kernels have no CPython wrapper (they are only called from other
kernels); each shim here is a small jitted function that calls one of them.
"""

from __future__ import annotations

from numba import njit

from fabrikc._core import geometry


@njit(cache=True)
def sinc(x):
    return geometry.sinc(x)


@njit(cache=True)
def one_minus_cos_over(theta):
    return geometry.one_minus_cos_over(theta)


@njit(cache=True)
def link_factor(theta):
    return geometry.link_factor(theta)


@njit(cache=True)
def segment_transform(theta, delta, length, out):
    geometry.segment_transform(theta, delta, length, out)


@njit(cache=True)
def bend_frame(R, ct, st, cd, sd):
    geometry.bend_frame(R, ct, st, cd, sd)


@njit(cache=True)
def bend_of_direction(wx, wy, wz, de_old):
    return geometry.bend_of_direction((wx, wy, wz), de_old)
