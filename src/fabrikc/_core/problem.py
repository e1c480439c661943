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
from .geometry import bend_frame, bend_of_direction, to_local
from .constraints import Limits, clip_gap, limits_of
from .proofs import unreachable
from .layout import MethodCode, SolveOptions, read_band, read_blob, write_snapshot
from .reaching import backward_phase, forward_phase
from .target import Target, aim_of
from .vec3 import dot, row, sub

__all__ = ["RobotView", "view_of", "Problem", "Outputs", "Records", "problem_of", "with_options", "limited", "note_step", "begin", "reach_recorded", "straight_only", "write_configuration"]


class Outputs(NamedTuple):
    """Where a method kernel writes: its configuration, and its records (empty when not wanted)."""

    cfg: np.ndarray  # (n, 3) the returned configuration
    hist: np.ndarray  # (≥ 0,) the position error at the start and after every iteration
    trace: np.ndarray  # (rows ≥ 0, layout.trace_width(m)) the chain at the start and after every phase
    steps: np.ndarray  # (rows ≥ 0, n, 3) the configuration at the start and after every iteration


class RobotView(NamedTuple):
    """A robot as a solve reads it from its blob (``layout.pack_blob``)."""

    base: np.ndarray  # (4, 4) base frame
    table: np.ndarray  # (n, N_COLS) robot table (layout.Col)
    band: np.ndarray  # (K, 2) the shell band (shell.shell_band; K = 0 where it does not apply)


@inlined_kernel
def view_of(blob):
    """The RobotView of a robot blob (base and table copied, the band a view)."""
    base, table = read_blob(blob)
    return RobotView(base, table, read_band(blob))


class Problem(NamedTuple):
    """One solve: the robot (table, topology, limits, base frame, shell band), the target, the
    options, and where its configuration and records go (empty history and trace when not wanted)."""

    table: np.ndarray  # (n, N_COLS) robot table (layout.Col)
    topo: Topology
    lim: Limits
    base: np.ndarray  # (4, 4) base frame
    band: np.ndarray  # (K, 2) the shell band (RobotView.band)
    tgt: Target
    opts: SolveOptions
    out: Outputs
    unreachable: int  # a layout.Unreachable code: NO, or why no configuration can meet the target


class Records(NamedTuple):
    """How much of ``hist`` (and ``steps``, written with it) and ``trace`` has been written."""

    n_hist: int
    n_trace: int


@inlined_kernel
def with_options(pb, opts, out):
    """The same problem solved by other options into other outputs (a baseline's run inside
    a solve), the proof already made kept."""
    return Problem(pb.table, pb.topo, pb.lim, pb.base, pb.band, pb.tgt, opts, out, pb.unreachable)


@inlined_kernel
def problem_of(robot, tgt, opts, out):
    """The Problem of a robot (RobotView) and a target."""
    table, base = robot.table, robot.base
    topo = topology(table)
    lim = limits_of(table, topo)
    return Problem(table, topo, lim, base, robot.band, tgt, opts, out, unreachable(table, base, tgt, opts.tol, lim))


@inlined_kernel
def note_step(pb, rec, err, ch, R):
    """Record an iteration (or the start): its error, and the configuration of the placed
    chain ``ch`` where ``steps`` has room. R: 3x3 work."""
    k = rec.n_hist
    if k >= pb.out.hist.shape[0]:
        return rec
    pb.out.hist[k] = err
    if k < pb.out.steps.shape[0]:
        _chain_configuration(pb, ch, R, pb.out.steps[k])
    return Records(k + 1, rec.n_trace)


@leaf_kernel
def _chain_configuration(pb, ch, R, cfg):
    """The (n, 3) configuration of the placed chain (θ, δ from its directions, eqs. 6, 7, 13;
    δ kept where θ = 0) into cfg, the chain itself untouched."""
    cfg_from_params(pb.table, pb.topo, pb.lim, ch.th, ch.de, ch.L, ch.S, cfg)
    base = pb.base
    for r in range(3):
        for c in range(3):
            R[r, c] = base[r, c]
    for k in range(pb.topo.m):
        th, de, ct, st, cd, sd = bend_of_direction(to_local(R, row(ch.D, k + 1)), ch.de[k])
        bend_frame(R, ct, st, cd, sd)
        cfg[pb.topo.cidx[k], 0] = th
        cfg[pb.topo.cidx[k], 1] = de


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
    return err, _note_chain(pb, note_step(pb, Records(0, 0), err, ch, R), ch)


@inlined_kernel
def reach_recorded(pb, ch, rec, R):
    """One reaching iteration (forward, then backward phase), the chain recorded after
    each phase and the error (eq. 8) after both. Returns (e, records)."""
    aim = aim_of(pb.tgt)
    forward_phase(ch, pb.lim, aim, pb.base, limited(pb))
    rec = _note_chain(pb, rec, ch)
    p = backward_phase(ch, pb.lim, aim, pb.base, limited(pb))
    rec = _note_chain(pb, rec, ch)
    err = tip_error(p, pb.tgt.p)
    return err, note_step(pb, rec, err, ch, R)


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
