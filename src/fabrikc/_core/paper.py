"""``method="paper"``: the FABRIKc algorithm of Section III as published (Fig. 2).

Limits are not enforced inside the iteration (the paper checks them afterwards; the
solution check here does the same). Read beside Fig. 2: initialize the joints and
links from the current pose by (3), (4); while e > ε and k < k_max, a forward and a
backward reaching phase; then θ, δ of every segment by (6), (7), (13).
"""

from __future__ import annotations

import numpy as np

from ._jit import inlined_kernel, leaf_kernel
from .chain import chain_in, chain_sizes
from .layout import KernelInfo, Unreachable
from .problem import begin, reach_recorded, straight_only, write_configuration

__all__ = ["paper_space", "solve_paper"]


@inlined_kernel
def paper_space(pb):
    """A chain and a 3x3 frame for the paper's iteration."""
    nf, nr = chain_sizes(pb.topo.m)
    rows = np.zeros((nr + 3, 3))
    ch, _f, r = chain_in(np.zeros(nf), 0, rows, 0, pb.topo.m)
    return ch, rows[r : r + 3]


@leaf_kernel
def solve_paper(pb, space, start):
    """Solve the problem by Section III from ``start`` (n, 3), the current pose [θ, δ, L],
    into pb.out. ``space``: :func:`paper_space`. Returns the KernelInfo."""
    ch, R = space
    return _section_iii(pb, ch, start, R)


@inlined_kernel
def _section_iii(pb, ch, start, R):
    e, rec = begin(pb, ch, start, R)  # p_tj and l_t by (3), (4); e by (8)
    k = 0
    if pb.topo.m == 0:
        straight_only(pb, ch)
    else:
        while e > pb.opts.tol and k < pb.opts.max_iter:
            e, rec = reach_recorded(pb, ch, rec, R)  # the forward, then the backward phase
            k += 1
    write_configuration(pb, start, ch, ch, R, pb.out.cfg)  # θ, δ by (6), (7), (13)
    return KernelInfo(k, 0, 0, rec.n_hist, rec.n_trace, Unreachable.NO.value)
