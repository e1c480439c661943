"""Suites of scale: ``solve_batch`` through a Dask cluster against the local run, and
workspace maps (issue 16)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import fabrikc
from _reference import tip_poses
from common import EXAMPLES

#: Targets per block: the cluster and the local run take turns block by block (bounded memory).
BLOCK_TARGETS = 1_000_000


@dataclass(frozen=True)
class ClusterRow:
    workers: int
    solves_per_second: float
    ratio_to_local: float
    identical: bool


@dataclass(frozen=True)
class ClusterRun:
    targets: int
    local_solves_per_second: float
    clusters: list[ClusterRow]


def _same(a, b) -> bool:
    return all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("converged", "iterations", "position_error", "configurations"))


def bench_dask(n, report) -> ClusterRun | None:
    """``n`` case-1 targets solved locally and through local clusters of one and two worker
    processes (one thread each), block by block, taking turns; results compared bit for bit."""
    try:
        import distributed
    except ImportError:
        report("dask: not measured (the dask extra is not installed)")
        return None
    robot = fabrikc.load_robot(EXAMPLES / "case1.toml")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as c1, \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as c2, \
            distributed.Client(c1) as one, distributed.Client(c2) as two:
        clients = {1: one, 2: two}
        P, Z = fabrikc.random_targets(robot, 64, np.random.default_rng(0))
        for c in clients.values():
            fabrikc.solve_batch(robot, P, Z, client=c)  # workers warm
        secs = {"local": 0.0, 1: 0.0, 2: 0.0}
        same = {1: True, 2: True}
        rng = np.random.default_rng(23)
        for start in range(0, n, BLOCK_TARGETS):
            P, Z = fabrikc.random_targets(robot, min(BLOCK_TARGETS, n - start), rng)
            t0 = time.perf_counter()
            local = fabrikc.solve_batch(robot, P, Z)
            secs["local"] += time.perf_counter() - t0
            for w, c in clients.items():
                t0 = time.perf_counter()
                got = fabrikc.solve_batch(robot, P, Z, client=c)
                secs[w] += time.perf_counter() - t0
                same[w] &= _same(got, local)
    local_rate = n / secs["local"]
    rows = [ClusterRow(w, n / secs[w], (n / secs[w]) / local_rate, same[w]) for w in (1, 2)]
    report(f"dask ({n:,} targets): local {local_rate:,.0f}/s, " + ", ".join(
        f"{r.workers} worker(s) {r.solves_per_second:,.0f}/s ({r.ratio_to_local:.0%}, identical {r.identical})" for r in rows))
    return ClusterRun(n, local_rate, rows)


@dataclass(frozen=True)
class WorkspaceRun:
    voxels: int
    directions: int
    nominal_queries: int
    seconds: float
    reachable_voxels: int
    fk_interior_voxels: int
    fk_interior_marked_reachable: int
    fk_band_voxels: int


def bench_workspace(voxel_count, directions, report) -> WorkspaceRun:
    """The case-1 map at ``voxel_count``³ voxels × ``directions``, its wall time, and its check
    against forward-kinematics sampling (2,000,000 random configurations binned into the
    voxels: a voxel all of whose 26 neighbours are hit too must be marked reachable; the others
    hit are the boundary band)."""
    robot = fabrikc.load_robot(EXAMPLES / "case1.toml")
    voxel = 2.0 * robot.reach / voxel_count
    fabrikc.workspace(robot, voxel=robot.reach, directions=2)  # kernels loaded
    t0 = time.perf_counter()
    wmap = fabrikc.workspace(robot, voxel=voxel, directions=directions)
    seconds = time.perf_counter() - t0
    tips, _ = tip_poses(robot, fabrikc.random_configurations(robot, 2_000_000, np.random.default_rng(31)))
    idx = np.round((tips - wmap.origin) / wmap.voxel).astype(int)
    hit = np.zeros(wmap.shape, dtype=bool)
    hit[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    n = wmap.shape[0]
    padded = np.pad(hit, 1)
    interior = hit.copy()
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                interior &= padded[1 + dx : n + 1 + dx, 1 + dy : n + 1 + dy, 1 + dz : n + 1 + dz]
    run = WorkspaceRun(int(np.prod(wmap.shape)), directions, int(np.prod(wmap.shape)) * directions, seconds, int(wmap.reachable.sum()),
                       int(interior.sum()), int((interior & wmap.reachable).sum()), int((hit & ~interior).sum()))
    report(f"workspace: {run.voxels:,} voxels x {directions} in {seconds:.1f} s; FK interior {run.fk_interior_marked_reachable}/"
           f"{run.fk_interior_voxels} marked reachable, band {run.fk_band_voxels}")
    return run
