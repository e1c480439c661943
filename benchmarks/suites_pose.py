"""Suites of full-pose targets and of every solution (issue 13): random reachable full poses
solved beside the same robots' position+direction solves, and ``solve_all`` against an
exhaustive search written independently of the solver (scipy least squares from Sobol starts
on this file's own forward kinematics, ``_reference``), deduplicated the same way."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import fabrikc
from _reference import rotation_angles, tip_frames, verified_poses
from common import robots
from harness import Stats, stats, take_turns


@dataclass(frozen=True)
class PoseRow:
    targets: int
    batch_success: float
    claimed_but_unverified: int
    per_call_targets: int
    per_call_success: float
    pose_us: Stats
    direction_us: Stats
    ratio_of_medians: float
    pose_iterations: Stats


def _random_poses(robot, count, rng):
    cfgs = fabrikc.random_configurations(robot, count, rng)
    p, R = tip_frames(robot, cfgs)
    return p, R


def bench_poses(n, n_timed, rng, report) -> dict[str, PoseRow]:
    """Random reachable full poses (forward kinematics of random configurations inside the
    limits) of case 1, case 2 and the five-segment robot: verified success in batch, and one
    ``solve`` per target with ``orientation=`` beside one with the same position and direction
    (taking turns, medians)."""
    out = {}
    for name, robot in robots().items():
        p, R = _random_poses(robot, n, rng)
        batch = fabrikc.solve_batch(robot, p, orientations=R)
        ok = verified_poses(robot, np.asarray(batch.configurations), p, R)
        k = min(n_timed, n)

        def pose(i, robot=robot, p=p, R=R):
            return fabrikc.solve, (robot, p[i]), {"orientation": R[i]}

        def direction(i, robot=robot, p=p, R=R):
            return fabrikc.solve, (robot, p[i], R[i, :, 2]), {}

        calls = take_turns({"pose": pose, "direction": direction}, k)
        cfgs = np.array([r.configuration.as_array() for r in calls["pose"].results])
        call_ok = verified_poses(robot, cfgs, p[:k], R[:k])
        pose_us, dir_us = stats(1e6 * calls["pose"].seconds), stats(1e6 * calls["direction"].seconds)
        out[name] = PoseRow(n, float(ok.mean()), int((batch.converged & ~ok).sum()), k, float(call_ok.mean()), pose_us, dir_us,
                            pose_us.median / dir_us.median, stats([r.iterations for r in calls["pose"].results]))
        report(f"poses {name}: batch {ok.mean():.4%} per call {call_ok.mean():.4%}, median {pose_us.median:.1f} us "
               f"vs {dir_us.median:.1f} us with a direction ({pose_us.median / dir_us.median:.2f}x)")
    return out


@dataclass(frozen=True)
class AllRow:
    poses: int
    reference_starts: int
    reference_solutions: int
    found: int
    recall: float
    extra_verified: int
    solve_all_ms: Stats
    reference_s_per_pose: float
    counts: dict[str, int]


def _pose_residuals(robot, lengths, x, position, rotation, reach):
    """(N, 6) residuals [p - p*, reach·vee(Rᵀ R* - R*ᵀ R)/2] of (θ, δ) variables x (N, 2m)."""
    cfg = np.stack([x[:, 0::2], x[:, 1::2], np.broadcast_to(lengths, (x.shape[0], lengths.size))], axis=2)
    p, R = tip_frames(robot, cfg)
    E = np.einsum("nji,jk->nik", R, rotation)
    rot = 0.5 * np.stack([E[:, 2, 1] - E[:, 1, 2], E[:, 0, 2] - E[:, 2, 0], E[:, 1, 0] - E[:, 0, 1]], axis=1)
    # the skew part vanishes at a half turn too: the trace term tells R = R* from R = R* Rot(π)
    return np.concatenate([p - position, reach * rot, reach * (np.trace(E, axis1=1, axis2=2) - 3.0)[:, None]], axis=1)


def _reference_solutions(robot, position, rotation, starts, max_bend, iterations=200):
    """Every solution the exhaustive search finds: Levenberg–Marquardt on (θ, δ) per segment
    (θ projected onto [0, its limit]) from ``starts`` scrambled Sobol points, all at once
    (numpy, on ``_reference``'s forward kinematics: no code shared with the solver); the
    results verified (position 1e-6, rotation 1e-9 rad) and deduplicated by
    ``fabrikc.step_sizes`` > DISTINCT_TOL."""
    from scipy.stats import qmc

    m = len(robot.segments)
    lengths = np.array([s.length_min for s in robot.segments])
    reach = float(lengths.sum())
    u = qmc.Sobol(2 * m, scramble=True, seed=7).random_base2(int(np.ceil(np.log2(starts))))[:starts]
    x = np.empty((starts, 2 * m))
    x[:, 0::2] = max_bend * np.sqrt(u[:, 0::2])
    x[:, 1::2] = 2 * np.pi * u[:, 1::2] - np.pi
    lam = np.full(starts, 1e-3)
    r = _pose_residuals(robot, lengths, x, position, rotation, reach)
    h = 1e-7
    for _ in range(iterations):
        J = np.empty((starts, r.shape[1], 2 * m))
        for j in range(2 * m):
            xj = x.copy()
            xj[:, j] += h
            J[:, :, j] = (_pose_residuals(robot, lengths, xj, position, rotation, reach) - r) / h
        A = np.einsum("nij,nik->njk", J, J)
        g = np.einsum("nij,ni->nj", J, r)
        A += (lam * np.trace(A, axis1=1, axis2=2) / (2 * m) + 1e-12)[:, None, None] * np.eye(2 * m)
        step = np.linalg.solve(A, -g[:, :, None])[:, :, 0]
        trial = x + step
        trial[:, 0::2] = np.clip(trial[:, 0::2], 0.0, max_bend)
        rt = _pose_residuals(robot, lengths, trial, position, rotation, reach)
        better = (rt * rt).sum(axis=1) < (r * r).sum(axis=1)
        x[better], r[better] = trial[better], rt[better]
        lam = np.where(better, np.maximum(lam * 0.3, 1e-12), np.minimum(lam * 10.0, 1e8))
    cfg = np.stack([x[:, 0::2], np.mod(x[:, 1::2] + np.pi, 2 * np.pi) - np.pi, np.broadcast_to(lengths, (starts, m))], axis=2)
    p, R = tip_frames(robot, cfg)
    ok = (np.linalg.norm(p - position, axis=1) <= 1e-6) & (rotation_angles(R, np.broadcast_to(rotation, R.shape)) <= 1e-9)
    found = []
    for c in cfg[ok]:
        if found and fabrikc.step_sizes(robot, np.array(found), c).min() <= fabrikc.DISTINCT_TOL:
            continue
        found.append(c)
    return np.array(found).reshape(-1, m, 3)


def bench_solve_all(n_poses, starts, report) -> AllRow:
    """``solve_all`` on random full poses of a three-segment robot with fixed lengths (six
    variables: finitely many solutions), against the exhaustive search; recall of the
    reference's distinct solutions, and the median time per pose over three back-to-back
    rounds of calls (as a planner calls it), apart from the reference's runs."""
    robot = robots()["case1"]
    max_bend = robot.segments[0].max_bend
    rng = np.random.default_rng(13)
    p, R = _random_poses(robot, n_poses, rng)
    fabrikc.solve_all(robot, p[0], orientation=R[0])  # machine code loaded
    secs = np.empty((3, n_poses))
    for k in range(3):
        for i in range(n_poses):
            t0 = time.perf_counter()
            fabrikc.solve_all(robot, p[i], orientation=R[i])
            secs[k, i] = time.perf_counter() - t0
    total = found = extra = 0
    ref_s = 0.0
    counts: dict[str, int] = {}
    for i in range(n_poses):
        sols = fabrikc.solve_all(robot, p[i], orientation=R[i])
        t0 = time.perf_counter()
        ref = _reference_solutions(robot, p[i], R[i], starts, max_bend)
        ref_s += time.perf_counter() - t0
        mine = np.asarray(sols.configurations)
        ok = verified_poses(robot, mine, np.repeat(p[i][None], len(mine), 0), np.repeat(R[i][None], len(mine), 0))
        if not ok.all():
            raise AssertionError(f"pose {i}: solve_all returned an unverified solution")
        matched = sum(1 for c in ref if len(mine) and fabrikc.step_sizes(robot, mine, c).min() <= 1e-2)
        if matched < len(ref):
            report(f"solve_all pose {i}: {matched} of the reference's {len(ref)} solutions found")
        total += len(ref)
        found += matched
        extra += sum(1 for c in mine if not len(ref) or fabrikc.step_sizes(robot, ref, c).min() > 1e-2)
        counts[str(len(ref))] = counts.get(str(len(ref)), 0) + 1
    row = AllRow(n_poses, starts, total, found, found / max(total, 1), extra, stats(1e3 * np.median(secs, axis=0)), ref_s / n_poses, counts)
    report(f"solve_all case1: recall {row.recall:.2%} ({found}/{total}), {extra} found beyond the reference, "
           f"median {row.solve_all_ms.median:.2f} ms per pose; reference {row.reference_s_per_pose:.1f} s per pose")
    return row


@dataclass(frozen=True)
class DemoRow:
    count: int
    all_within_180: bool
    reference_solutions: int
    thetas_deg: list[list[float]]


def bench_micsolver_demo(report) -> DemoRow:
    """micsolver's demo (main_demo.m): three segments of length 1, position (-0.4, 1.1, 0.8),
    orientation (w, x, y, z) = (0.0980171403, 0.4776886688, 0.1723710510, -0.8558588649);
    micsolver finds 4 solutions, 2 with every θ ≤ 180°."""
    robot = fabrikc.Robot(tuple(fabrikc.Segment.continuum(1.0, 180.0) for _ in range(3)), name="micsolver demo", units="m")
    q = (0.0980171403, 0.4776886688, 0.1723710510, -0.8558588649)
    position = np.array([-0.4, 1.1, 0.8])
    sols = fabrikc.solve_all(robot, position, orientation=q)
    from fabrikc._orientation import rotation_of

    rotation = np.array(rotation_of(q)).reshape(3, 3)
    ref = _reference_solutions(robot, position, rotation, 2000, np.pi)
    thetas = [np.degrees(c[:, 0]).round(3).tolist() for c in np.asarray(sols.configurations)]
    row = DemoRow(len(sols), bool(all(max(t) <= 180.0 for t in thetas)), len(ref), thetas)
    report(f"micsolver demo: {row.count} solutions (thetas {thetas}); the exhaustive search finds {row.reference_solutions}")
    return row


@dataclass(frozen=True)
class CoverRow:
    targets: int
    members: int
    samples_per_target: int
    cover_median: Stats
    cover_max: float
    solve_all_ms: Stats


def bench_family_cover(n_targets, n_samples, report) -> CoverRow:
    """A continuous family: position+direction targets of case 1 (six variables, five fixed: a
    one-dimensional self-motion). The family sampled densely by ``fabrikc.solve`` from random
    starts (each sample verified by ``_reference``); cover: the largest ``step_sizes`` distance
    from a sample to the nearest of ``solve_all``'s 32 members."""
    from _reference import verified

    robot = robots()["case1"]
    rng = np.random.default_rng(31)
    p, R = _random_poses(robot, n_targets, rng)
    fabrikc.solve_all(robot, p[0], R[0, :, 2])
    covers, worst, times = [], 0.0, []
    for i in range(n_targets):
        t0 = time.perf_counter()
        sols = fabrikc.solve_all(robot, p[i], R[i, :, 2], max_solutions=32)
        times.append(1e3 * (time.perf_counter() - t0))
        members = np.asarray(sols.configurations)
        starts = fabrikc.random_configurations(robot, n_samples, rng)
        samples = np.array([fabrikc.solve(robot, p[i], R[i, :, 2], initial=s, max_iter=60).configuration.as_array() for s in starts])
        ok = verified(robot, samples, np.repeat(p[i][None], n_samples, 0), np.repeat(R[i, :, 2][None], n_samples, 0), angle_tol_deg=1e-4)
        d = np.array([fabrikc.step_sizes(robot, members, c).min() for c in samples[ok]])
        covers.append(float(np.median(d)))
        worst = max(worst, float(d.max()))
    row = CoverRow(n_targets, 32, n_samples, stats(covers), worst, stats(times))
    report(f"family cover case1 (position+direction): every sampled member within {worst:.3f} of one of 32 members "
           f"(median per target {row.cover_median.median:.3f}); solve_all median {row.solve_all_ms.median:.2f} ms")
    return row
