"""Element-wise copies and fills for the leaf kernels.

Leaf kernels are compiled without numba's runtime, and a slice assignment (``a[:] = b``)
may allocate a temporary where numba cannot rule out overlap: they copy and fill with these.
"""

from __future__ import annotations

from ._jit import leaf_kernel

__all__ = ["copy1", "copy2", "fill1", "fill2"]


@leaf_kernel
def copy1(dst, src, count):
    """dst[:count] = src[:count] for 1-D arrays."""
    for i in range(count):
        dst[i] = src[i]


@leaf_kernel
def copy2(dst, src):
    """dst[:, :] = src for 2-D arrays of the same shape."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[i, j] = src[i, j]


@leaf_kernel
def fill1(a, value):
    """Every element of the 1-D array a set to value."""
    for i in range(a.shape[0]):
        a[i] = value


@leaf_kernel
def fill2(a, value):
    """Every element of the 2-D array a set to value."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            a[i, j] = value
