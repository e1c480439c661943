"""What a reaching solver kernel is given, what it records as it goes, and its answer.

Shared by the paper's kernel and the FABRIKc strategy: the start of a run (Fig. 2's
initialization), one recorded reaching iteration, the straight-only robot, and the
configuration of a chain at the end (eqs. 6, 7, 13).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._jit import inlined_kernel, leaf_kernel
from .chain import Topology, angles_from_chain, cfg_from_params, chain_from_params, params_from_cfg, start_deltas, tip_error, topology
from .constraints import Limits, clip_gap, limits_of
from .layout import MethodCode, SolveOptions, write_snapshot
from .reaching import backward_phase, forward_phase
from .target import Target
from .vec3 import dot, row, sub

__all__ = ["Problem", "Outputs", "Records", "problem_of", "limited", "begin", "reach_recorded", "straight_only", "write_configuration"]


class Outputs(NamedTuple):
    """Where a method kernel writes: its configuration (n, 3), the history, the trace rows."""

    cfg: np.ndarray
    hist: np.ndarray
    trace: np.ndarray


class Problem(NamedTuple):
    """One solve: the robot (table, topology, limits, base frame), the target, the options,
    and where its configuration and records go (empty history and trace when not wanted)."""

    table: np.ndarray  # (n, N_COLS) robot table (layout.Col)
    topo: Topology
    lim: Limits
    base: np.ndarray  # (4, 4) base frame
    tgt: Target
    opts: SolveOptions
    out: Outputs


class Records(NamedTuple):
    """How much of ``hist`` and ``trace`` has been written."""

    n_hist: int
    n_trace: int


@inlined_kernel
def problem_of(table, base, tgt, opts, out):
    topo = topology(table)
    return Problem(table, topo, limits_of(table, topo), base, tgt, opts, out)


@inlined_kernel
def _note_error(pb, rec, err):
    if rec.n_hist < pb.out.hist.shape[0]:
        pb.out.hist[rec.n_hist] = err
        return Records(rec.n_hist + 1, rec.n_trace)
    return rec


@inlined_kernel
def _note_chain(pb, rec, ch):
    if rec.n_trace < pb.out.trace.shape[0]:
        write_snapshot(pb.out.trace, rec.n_trace, ch)
        return Records(rec.n_hist, rec.n_trace + 1)
    return rec


@inlined_kernel
def limited(pb):
    """Whether the limits are enforced inside the iteration (every method but the paper's)."""
    return pb.opts.method != MethodCode.PAPER.value


@inlined_kernel
def begin(pb, ch, start, R):
    """The chain of a start configuration (eqs. 3, 4) and its error e (eq. 8), recorded.

    With the limits enforced, bends beyond their working limit are brought onto it first.
    Returns (e, records).
    """
    params_from_cfg(pb.table, pb.topo, pb.lim, start, ch)
    if limited(pb):
        for k in range(pb.topo.m):
            ch.th[k] = min(ch.th[k], pb.lim.bmax[k])
    err = tip_error(chain_from_params(pb.base, ch, False, (0.0, 0.0, 0.0), R), pb.tgt.p)
    return err, _note_chain(pb, _note_error(pb, Records(0, 0), err), ch)


@inlined_kernel
def reach_recorded(pb, ch, rec):
    """One reaching iteration (forward, then backward phase), the chain recorded after
    each phase and the error (eq. 8) after both. Returns (e, records)."""
    forward_phase(ch, pb.lim, pb.tgt, pb.base, limited(pb))
    rec = _note_chain(pb, rec, ch)
    p = backward_phase(ch, pb.lim, pb.tgt, pb.base, limited(pb))
    rec = _note_chain(pb, rec, ch)
    err = tip_error(p, pb.tgt.p)
    return err, _note_error(pb, rec, err)


@leaf_kernel
def straight_only(pb, ch):
    """A robot of straight segments only: the tip moves along the base axis."""
    lim = pb.lim
    if lim.gmax[0] > lim.gmin[0]:
        base_p = (pb.base[0, 3], pb.base[1, 3], pb.base[2, 3])
        ch.S[0] = clip_gap(lim, 0, dot(sub(pb.tgt.p, base_p), row(ch.D, 0)))


@leaf_kernel
def write_configuration(pb, start, kept, ch, R, cfg):
    """The (n, 3) configuration of a kept chain into cfg: θ, δ from its directions
    (eqs. 6, 7, 13), δ of the start where a segment is straight; ``ch`` is work space."""
    start_deltas(pb.table, pb.topo, start, ch.de)
    angles_from_chain(pb.base, kept.D, ch.th, ch.de, R)
    cfg_from_params(pb.table, pb.topo, pb.lim, ch.th, ch.de, kept.L, kept.S, cfg)
