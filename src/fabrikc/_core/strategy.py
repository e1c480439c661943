"""``method="fabrikc"``: the paper's iteration with the limits inside it, and the steps
beyond the paper that finish it fast and get it out of the places where it stalls.

The run is a loop of named steps:

- **reach** (Section III): one forward and backward reaching iteration, every bend
  kept inside its cone (``constraints.admissible_normal``, the paper's future work i);
- **warm start** (beyond the paper): a bent start already near the target (a control
  loop's last solution) goes to the finish at once;
- **finish attempt** (beyond): near the target, or when the reaching stalls, damped
  Gauss–Newton from the best chain so far (``finish``); a failed attempt near the target
  is forgotten and reaching goes on;
- **least-squares escape** (beyond): after a stall the finish did not mend, damped least
  squares (the ``dls`` baseline) from the run's start, then the finish;
- **pull-in** (beyond): bends pinned on their limits pulled inwards, then the finish;
- **seeded restart** (beyond): a new run from a deterministic start inside the limits,
  whose own best chain later attempts start from.

``max_iter`` bounds all of it: every step gets only what is left of the budget.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import inlined_kernel, kernel, leaf_kernel
from .arrays import copy2
from .baselines import run_baseline
from .chain import Chain, Kept, cfg_from_params, chain_from_params, chain_in, chain_sizes, keep, kept_in, kept_sizes, load_kept, params_from_cfg, tip_error
from .constraints import reach_of
from .chain import angles_from_chain
from .finish import FinishSpace, finish, finish_space, goal_error
from .layout import DIRECTION_TOL, KernelInfo, MethodCode, SolveOptions, Unreachable
from .problem import Outputs, Records, begin, reach_recorded, straight_only, with_options, write_configuration
from .proofs import pair_unreachable, wrist_unreachable
from .shell import shell_unreachable
from .target import roll_error
from .vec3 import angle, row

__all__ = ["Workspace", "fabrikc_space", "solve_fabrikc", "seed_start", "REACH_WINDOW", "REACH_RHO"]

#: Stall detection: every REACH_WINDOW reaching iterations of one run, the error must have
#: fallen below REACH_RHO times its value at the window's start. (Reaching beyond a few
#: iterations only happens while the error is above the Gauss–Newton switch, i.e. when
#: the phases are caught on the limits: a short window costs nothing else.)
REACH_WINDOW = 4
REACH_RHO = 0.5
#: At most this many Gauss–Newton steps per finish.
FINISH_STEPS = 60
#: A start within the switch distance of the target goes to the finish at once if some
#: segment is bent at least this much (rad): from a straight start the tip's shortening
#: is second order in the bends, invisible to the Jacobian, and reaching does better.
WARM_MIN_BEND = 0.1
#: Restarts that first pull bends pinned on their limits inwards (by 4 %·q·restart).
PULL_RESTARTS = 4
#: The least-squares escape's own iteration bound.
ESCAPE_ITER = 100
#: Reaching iterations towards a target that provably cannot be met (the closest shape): at
#: most CLOSEST_ITER, fewer once two in a row gained less than CLOSEST_SETTLED of the reach
#: each (the best kept is then within 1e-8 mm of the one after all 30 on case 1 and 2).
CLOSEST_ITER = 30
CLOSEST_SETTLED = 1e-10


class Workspace(NamedTuple):
    """The run's chain and the chains it keeps: this run's best, the chain an attempt left
    from, the best of the earlier runs; a 3x3 frame, the run's start configuration; the
    finish's space, and where the least-squares escape writes its answer."""

    ch: Chain
    best: Kept
    keep: Kept
    glob: Kept
    R: np.ndarray
    run_start: np.ndarray  # (n, 3)
    fin: FinishSpace
    esc_cfg: np.ndarray  # (n, 3) where the least-squares escape writes its answer


class Progress(NamedTuple):
    it: int  # all the work so far (max_iter bounds it)
    polish: int  # Gauss–Newton steps among it
    restarts: int
    best_err: float  # the error of ``best``
    rec: Records  # what has been recorded
    proof: int  # an Unreachable code found on the way (NO: none)


@inlined_kernel
def fabrikc_space(pb):
    """The Workspace of a solve (few allocations: they cost more than the arithmetic)."""
    m = pb.topo.m
    n = pb.table.shape[0]
    cf, cr = chain_sizes(m)
    kf, kr = kept_sizes(m)
    flat = np.zeros(cf + 3 * kf)
    rows = np.zeros((cr + 3 * kr + 3 + 2 * n, 3))
    ch, f, r = chain_in(flat, 0, rows, 0, m)
    best, f, r = kept_in(flat, f, rows, r, m)
    kept, f, r = kept_in(flat, f, rows, r, m)
    glob, f, r = kept_in(flat, f, rows, r, m)
    return Workspace(ch, best, kept, glob, rows[r : r + 3], rows[r + 3 : r + 3 + n], finish_space(pb.lim, pb.tgt.has_dir, pb.tgt.has_roll), rows[r + 3 + n : r + 3 + 2 * n])


@leaf_kernel
def solve_fabrikc(pb, ws, start):
    """Solve the problem by the FABRIKc strategy from ``start`` (n, 3) into pb.out.
    ``ws``: :func:`fabrikc_space`. Returns the KernelInfo."""
    copy2(ws.run_start, start)
    err, rec = begin(pb, ws.ch, start, ws.R)
    keep(ws.ch, ws.best)
    pr = Progress(0, 0, 0, err, rec, Unreachable.NO.value)
    if pb.topo.m == 0:
        straight_only(pb, ws.ch)
        keep(ws.ch, ws.best)
    elif pb.unreachable != Unreachable.NO.value:
        pr = _closest(pb, ws, pr, err)
    else:
        pr = _run(pb, ws, pr, err)
    write_configuration(pb, start, ws.best, ws.ch, ws.R, pb.out.cfg)
    return KernelInfo(pr.it, pr.restarts, pr.polish, pr.rec.n_hist, pr.rec.n_trace, pr.proof)


@inlined_kernel
def _reach(pb, ws, pr):
    """One reaching iteration (Section III), recorded; returns (error (``finish.goal_error``),
    position error, progress)."""
    pos, rec = reach_recorded(pb, ws.ch, pr.rec, ws.R)
    return _goal(pb, ws, pos), pos, Progress(pr.it + 1, pr.polish, pr.restarts, pr.best_err, rec, pr.proof)


@leaf_kernel
def _goal(pb, ws, pos):
    """The chain's error (``finish.goal_error``) for its position error pos: with a full-pose
    target, its roll too (the phases meet the position and ẑ*, not the roll: the finish does)."""
    if not pb.tgt.has_roll:
        return pos
    angles_from_chain(pb.base, ws.ch.D, ws.ch.th, ws.ch.de, ws.R)  # R: the tip frame
    return goal_error(pos, roll_error(ws.R, pb.tgt.x, pb.tgt.y), pb.tgt, pb.opts.tol)


@leaf_kernel
def _turned(pb, ws):
    """Whether the chain, built from a configuration (a start), has its tip turned from ẑ* by
    more than DIRECTION_TOL (a reaching iteration or the finish puts it on ẑ*)."""
    return pb.tgt.has_dir and angle(row(ws.ch.D, pb.topo.m), pb.tgt.z) > DIRECTION_TOL


@inlined_kernel
def _run(pb, ws, pr, err):
    """The loop of steps until the chain is within tol or the budget is spent."""
    opts = pb.opts
    switch = opts.switch * reach_of(pb.lim)
    pos = err  # the position error (err: the goal error, with the roll of a full pose)
    err = _goal(pb, ws, pos)
    if err <= opts.tol and _turned(pb, ws):
        err = np.inf  # a start on p* turned from ẑ*, not a solution: solved, not returned as it is
    pr = Progress(pr.it, pr.polish, pr.restarts, err, pr.rec, pr.proof)
    window_err = err
    run_it = 0
    polished = False
    glob_err = np.inf
    warm = err > opts.tol and pos < switch and _max_bend(ws.ch) >= WARM_MIN_BEND
    while err > opts.tol and pr.it < opts.max_iter:
        stalled = False
        if warm:
            warm = False
        else:
            err, pos, pr = _reach(pb, ws, pr)
            run_it += 1
            if err < pr.best_err:
                pr = _kept_best(ws, pr, err)
            if err <= opts.tol:
                continue
            if run_it % REACH_WINDOW == 0:
                stalled = err > REACH_RHO * window_err
                window_err = err
            if not (stalled or (pos < switch and not polished)):
                continue
        # Close to the target (or stalled): finish the best shape so far with damped
        # Gauss–Newton, which converges faster than the linear tail of the reaching.
        if not stalled:
            keep(ws.ch, ws.keep)
        load_kept(pb.base, ws.best, ws.ch, ws.R)
        e2, pr = _finish_step(pb, ws, pr)
        if e2 <= opts.tol or (stalled and e2 < pr.best_err):
            pr = _kept_best(ws, pr, e2)
        if e2 <= opts.tol:
            err = e2
            break
        if not stalled:
            # Not there yet: forget the attempt, go on reaching from the same chain (after
            # an attempt from the start itself, another may follow when near).
            polished = run_it > 0
            load_kept(pb.base, ws.keep, ws.ch, ws.R)
            chain_from_params(pb.base, ws.ch, False, pb.tgt.z, ws.R)
            continue
        # Stalled and not finished: the reaching phases have run into a limit-made local
        # minimum (bends pinned on their limits, often a feed at its end), or no solution
        # exists. Where that is provable (``proofs``), the search ends here.
        pr = Progress(pr.it, pr.polish, pr.restarts + 1, pr.best_err, pr.rec, pr.proof)
        if pr.restarts == 1 and _proved_unreachable(pb):
            pr = Progress(pr.it, pr.polish, pr.restarts, pr.best_err, pr.rec, Unreachable.OUTSIDE_BENDING_LIMITS.value)
            break
        e2, pr = _escape(pb, ws, pr)
        if e2 > opts.tol:
            e2, pr = _pull_in(pb, ws, pr)
        if e2 <= opts.tol:
            err = e2
            break
        if pr.best_err < glob_err:
            glob_err = pr.best_err
            keep(ws.best, ws.glob)
        err, pos, pr = _restart(pb, ws, pr)
        window_err = err
        run_it = 0
        polished = False
    if glob_err < pr.best_err:
        pr = Progress(pr.it, pr.polish, pr.restarts, glob_err, pr.rec, pr.proof)
        keep(ws.glob, ws.best)
    return pr


@leaf_kernel
def _proved_unreachable(pb):
    """Whether the target's direction provably cannot be met where its position is (``proofs``)."""
    return wrist_unreachable(pb) or pair_unreachable(pb.table, pb.topo, pb.lim, pb.base, pb.tgt, pb.opts.tol) or shell_unreachable(pb)


@inlined_kernel
def _closest(pb, ws, pr, err):
    """A target no configuration meets (provably, ``proofs.unreachable``): no finish, no
    escape, no restart, only up to CLOSEST_ITER reaching iterations towards it until they
    settle, the best kept (none for a target so far that the phases' arithmetic would overflow)."""
    reach = reach_of(pb.lim)
    pos = err  # the position error alone: the roll does not matter where the position cannot be met
    settled = 0
    while pr.it < min(CLOSEST_ITER, pb.opts.max_iter) and pos < 1e6 * max(reach, 1e-300) and settled < 2:
        last = pos
        _err, pos, pr = _reach(pb, ws, pr)
        settled = settled + 1 if last - pos <= CLOSEST_SETTLED * reach else 0
        if pos < pr.best_err:
            pr = _kept_best(ws, pr, pos)
    return pr


@inlined_kernel
def _max_bend(ch):
    bent = 0.0
    for k in range(ch.th.shape[0]):
        bent = max(bent, ch.th[k])
    return bent


@inlined_kernel
def _kept_best(ws, pr, err):
    """The chain (error err) becomes the run's best."""
    keep(ws.ch, ws.best)
    return Progress(pr.it, pr.polish, pr.restarts, err, pr.rec, pr.proof)


@inlined_kernel
def _finish_step(pb, ws, pr):
    """Gauss–Newton from the chain's parameters within what is left of the budget.
    Returns (its error, progress)."""
    e2, steps, rec = finish(ws.fin, ws.ch, pb, min(FINISH_STEPS, pb.opts.max_iter - pr.it), ws.R, pr.rec)
    return e2, Progress(pr.it + steps, pr.polish + steps, pr.restarts, pr.best_err, rec, pr.proof)


@inlined_kernel
def _finish_kept(pb, ws, pr):
    """The finish, its result kept as the run's best if it is better. Returns (e, progress)."""
    e2, pr = _finish_step(pb, ws, pr)
    if e2 < pr.best_err:
        pr = _kept_best(ws, pr, e2)
    return e2, pr


@inlined_kernel
def _escape(pb, ws, pr):
    """The least-squares escape: damped least squares on the full pose from this run's start
    (shapes with several bends close to their limits, and position targets near a feed's
    base, defeat the reaching phases), then the finish (exact direction) from its answer."""
    if pr.it >= pb.opts.max_iter:
        return np.inf, pr
    opts = SolveOptions(pb.opts.tol, min(ESCAPE_ITER, pb.opts.max_iter - pr.it), MethodCode.DLS.value, pb.opts.switch)
    out = Outputs(ws.esc_cfg, pb.out.hist, pb.out.trace, pb.out.steps)  # its answer here, its iterations recorded with the rest
    info, rec = run_baseline(with_options(pb, opts, out), ws.run_start, pr.rec)
    pr = Progress(pr.it + info.iterations, pr.polish, pr.restarts, pr.best_err, rec, pr.proof)
    params_from_cfg(pb.table, pb.topo, pb.lim, ws.esc_cfg, ws.ch)
    for k in range(pb.topo.m):
        ws.ch.th[k] = min(ws.ch.th[k], pb.lim.bmax[k])
    return _finish_kept(pb, ws, pr)


@inlined_kernel
def _pull_in(pb, ws, pr):
    """A solution often lies just inside the limits: pull the pinned bends of the best chain
    inwards (further at every try and restart) and let Gauss–Newton look from there."""
    e2 = np.inf
    for q in range(4 if pr.restarts <= PULL_RESTARTS else 0):
        if pr.it >= pb.opts.max_iter:
            break
        load_kept(pb.base, ws.best, ws.ch, ws.R)
        pinned = False
        for k in range(pb.topo.m):
            if ws.ch.th[k] >= pb.lim.bmax[k] * (1.0 - 1e-6):
                pinned = True
                ws.ch.th[k] = pb.lim.bmax[k] * (1.0 - 0.04 * (q + 1) * pr.restarts)
        if not pinned:
            break
        e2, pr = _finish_kept(pb, ws, pr)
        if e2 <= pb.opts.tol:
            break
    return e2, pr


@inlined_kernel
def _restart(pb, ws, pr):
    """A new run from the seeded start of this restart; returns (its error, position error, progress)."""
    seed_start(pr.restarts, pb.lim, ws.ch)
    cfg_from_params(pb.table, pb.topo, pb.lim, ws.ch.th, ws.ch.de, ws.ch.L, ws.ch.S, ws.run_start)
    pos = tip_error(chain_from_params(pb.base, ws.ch, False, pb.tgt.z, ws.R), pb.tgt.p)
    err = _goal(pb, ws, pos)
    return err, pos, _kept_best(ws, pr, err)


@kernel
def _lcg(state):
    """One step of a 64-bit LCG (wrapping int64); returns (state, uniform in [0, 1))."""
    state = state * 6364136223846793005 + 1442695040888963407
    return state, ((state >> 11) & 0x1FFFFFFFFFFFFF) / 9007199254740992.0


@leaf_kernel
def seed_start(restart, lim, ch):
    """A deterministic, diverse start inside the limits for restart number ``restart``:
    θ = θ_max·√u, δ and the lengths from successive draws of one linear congruential generator.

    Its successive draws are not independent over the restarts (the second segment's δ is
    nearly the same at every restart); a splitmix64 draw per variable spreads them evenly,
    but solved the hardest targets with more restarts (100,000 case-2 targets: 34 → 55
    restarts, the longest solve 210 → 427 iterations), so these seeds stay.
    """
    state = np.int64(0x5DEECE66D) + np.int64(restart) * np.int64(0x9E3779B97F4A7C15 >> 1)
    for _ in range(3):
        state, _u = _lcg(state)
    for k in range(ch.th.shape[0]):
        state, u = _lcg(state)
        ch.th[k] = lim.bmax[k] * math.sqrt(u)
        state, u = _lcg(state)
        ch.de[k] = 2.0 * math.pi * u - math.pi
        state, u = _lcg(state)
        ch.L[k] = lim.Lmin[k] + u * (lim.Lmax[k] - lim.Lmin[k])
    for g in range(ch.S.shape[0]):
        state, u = _lcg(state)
        ch.S[g] = lim.gmin[g] + u * (lim.gmax[g] - lim.gmin[g])
