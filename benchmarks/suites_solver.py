"""Suites of the solver itself: the paper's Fig. 5 and Table IV, random reachable targets,
the CRVisToolkit sets, scipy's least squares, batch throughput, the iteration budget and
tracking a path. Each returns a typed record (the harness's ``as_json`` writes it)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

import fabrikc
from common import DATA, EXAMPLES, METHODS, random_family_robot, robots, solve_call, verified
from harness import Stats, interleave, stats, take_turns


@dataclass(frozen=True)
class BatchRow:
    success: float
    claimed_but_unverified: int
    iterations: Stats
    batch_us_per_solve: float


@dataclass(frozen=True)
class CallRow:
    success: float
    us: Stats
    iterations: Stats


@dataclass(frozen=True)
class RandomSet:
    targets: int
    batch: dict[str, BatchRow]
    per_call_targets: int
    per_call: dict[str, CallRow]


def batch_table(robot, positions, directions, methods, rounds=5) -> dict[str, BatchRow]:
    """Batch-solve every target per method, taking turns; verified success, iterations, µs per solve."""
    runs = interleave({m: (lambda m=m: fabrikc.solve_batch(robot, positions, directions, method=m)) for m in methods}, rounds=rounds,
                      warm=lambda m: fabrikc.solve_batch(robot, positions[:4], None if directions is None else directions[:4], method=m))
    out = {}
    for m, run in runs.items():
        b = run.result
        ok = verified(robot, b.configurations, positions, directions)
        out[m] = BatchRow(float(ok.mean()), int((b.converged & ~ok).sum()), stats(b.iterations), 1e6 * run.median_s / len(positions))
    return out


def call_table(robot, positions, directions, methods=METHODS, rounds=3, max_iter=1000) -> dict[str, CallRow]:
    """One ``fabrikc.solve`` per target for every method, taking turns (harness.take_turns)."""
    calls = take_turns({m: solve_call(robot, positions, directions, m, max_iter=max_iter) for m in methods}, len(positions), rounds=rounds)
    out = {}
    for m, c in calls.items():
        cfgs = np.array([r.configuration.as_array() for r in c.results])
        ok = verified(robot, cfgs, positions, directions)
        out[m] = CallRow(float(ok.mean()), stats(1e6 * c.seconds), stats([r.iterations for r in c.results]))
    return out


def bench_random(n, n_timed, rng, report) -> dict[str, RandomSet]:
    out = {}
    for name, robot in robots().items():
        P, Z = fabrikc.random_targets(robot, n, rng)
        for with_dir in (True, False):
            D = Z if with_dir else None
            key = f"{name}/{'pose' if with_dir else 'position'}"
            batch = batch_table(robot, P, D, ("fabrikc", "paper", "dls"))
            calls = call_table(robot, P[:n_timed], None if D is None else D[:n_timed])
            out[key] = RandomSet(n, batch, n_timed, calls)
            report(f"{key}: fabrikc {batch['fabrikc'].success:.4f}, paper {batch['paper'].success:.4f}; "
                   f"median us/call fabrikc {calls['fabrikc'].us.median:.1f} dls {calls['dls'].us.median:.1f}")
    return out


@dataclass(frozen=True)
class FamilySet:
    targets: int
    success: dict[str, float]
    iterations: dict[str, Stats]
    per_call_us: dict[str, Stats]


def bench_family(n, rng, report) -> dict[str, FamilySet]:
    """The random-topology family: one robot per target, one call per target and method."""
    out = {}
    for with_dir in (True, False):
        key = f"random-topologies/{'pose' if with_dir else 'position'}"
        items = []
        for _ in range(n):
            robot = random_family_robot(rng)
            fk = fabrikc.forward(robot, fabrikc.random_configuration(robot, rng))
            items.append((robot, fk.tip_position.copy(), fk.tip_direction.copy()))
        calls = take_turns({m: _family_call(items, with_dir, m) for m in ("fabrikc", "paper")}, n, rounds=1)
        succ, its, us = {}, {}, {}
        for m, c in calls.items():
            ok = [bool(verified(r, res.configuration.as_array()[None], p[None], z[None] if with_dir else None)[0])
                  for (r, p, z), res in zip(items, c.results)]
            succ[m], its[m], us[m] = float(np.mean(ok)), stats([res.iterations for res in c.results]), stats(1e6 * c.seconds)
        out[key] = FamilySet(n, succ, its, us)
        report(f"{key}: fabrikc {succ['fabrikc']:.4f}, paper {succ['paper']:.4f}")
    return out


def _family_call(items, with_dir, method):
    return lambda i: (fabrikc.solve, (items[i][0], items[i][1], items[i][2] if with_dir else None), {"method": method})


@dataclass(frozen=True)
class ScipyRow:
    targets: int
    scipy_success: float
    scipy_us: Stats
    fabrikc_success: float
    fabrikc_us: Stats
    ratio_median: float


def _scipy_solver(robot):
    """scipy.optimize.least_squares on the same model, box limits and pose residual (what a user would write)."""
    from scipy.optimize import least_squares

    segs = robot.segments
    cont = [i for i, s in enumerate(segs) if s.type is fabrikc.SegmentType.CONTINUUM]
    var = [i for i, s in enumerate(segs) if not s.fixed_length]
    lo = [-math.radians(segs[i].max_bend_deg) for i in cont for _ in (0, 1)] + [segs[i].length_min for i in var]
    hi = [math.radians(segs[i].max_bend_deg) for i in cont for _ in (0, 1)] + [segs[i].length_max for i in var]
    straight = robot.straight().as_array()
    x0 = np.array([1e-3, 0.0] * len(cont) + [straight[i, 2] for i in var])

    def to_cfg(x):
        cfg = straight.copy()
        for q, i in enumerate(cont):
            cfg[i, 0] = math.hypot(x[2 * q], x[2 * q + 1])
            cfg[i, 1] = math.atan2(x[2 * q + 1], x[2 * q])
        for q, i in enumerate(var):
            cfg[i, 2] = x[2 * len(cont) + q]
        return cfg

    def solve(p, z):
        def residual(x):
            fk = fabrikc.forward(robot, to_cfg(x))
            return np.concatenate([fk.tip_position - p, robot.reach * (fk.tip_direction - z)])
        cfg = to_cfg(least_squares(residual, x0, bounds=(lo, hi), xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=2000).x)
        for i in cont:  # the disc limit: clip θ (the box is looser)
            cfg[i, 0] = min(cfg[i, 0], math.radians(segs[i].max_bend_deg))
        return cfg
    return solve


def bench_scipy(n, rng, report) -> ScipyRow | None:
    try:
        import scipy  # noqa: F401
    except ImportError:
        report("scipy is not installed: its least_squares comparison is skipped (pip install scipy)")
        return None
    robot = fabrikc.load_robot(EXAMPLES / "case1.toml")
    P, Z = fabrikc.random_targets(robot, n, rng)
    scipy_solve = _scipy_solver(robot)
    calls = take_turns({"scipy": lambda i: (scipy_solve, (P[i], Z[i]), {}), "fabrikc": solve_call(robot, P, Z, "fabrikc")}, n, rounds=1)
    ok_s = verified(robot, np.array(calls["scipy"].results), P, Z)
    ok_f = verified(robot, np.array([r.configuration.as_array() for r in calls["fabrikc"].results]), P, Z)
    s_us, f_us = stats(1e6 * calls["scipy"].seconds), stats(1e6 * calls["fabrikc"].seconds)
    row = ScipyRow(n, float(ok_s.mean()), s_us, float(ok_f.mean()), f_us, s_us.median / f_us.median)
    report(f"scipy least_squares on case 1: {s_us.median:.0f} us median, ratio {row.ratio_median:.0f}x")
    return row


@dataclass(frozen=True)
class Fig5Run:
    converged: bool
    iterations: int
    error_after_first: float | None
    first_iteration_below_tol: int | None
    history: list[float]


def bench_fig5(report) -> dict[str, Any]:
    """Case 1 from two initial configurations: error against iteration (Fig. 5c, d)."""
    robot = fabrikc.load_robot(EXAMPLES / "case1.toml")
    target_cfg = np.array([[math.radians(30), 0.0, 50], [math.radians(45), math.radians(90), 40], [math.radians(60), math.radians(-45), 30]])
    fk = fabrikc.forward(robot, target_cfg)
    p, z = fk.tip_position.copy(), fk.tip_direction.copy()
    starts = {
        "straight": robot.straight().as_array(),
        "bent": np.array([[math.radians(40), math.radians(180), 50], [math.radians(40), math.radians(-60), 40], [math.radians(40), math.radians(60), 30]]),
    }
    runs: dict[str, Fig5Run] = {}
    for sname, start in starts.items():
        for method in ("paper", "fabrikc", "jacobian", "dls"):
            res = fabrikc.solve(robot, p, z, initial=start, method=method, history=True, max_iter=2000)
            h = res.history
            below = next((i for i, e in enumerate(h) if e < 1e-3), None)
            runs[f"{sname}/{method}"] = Fig5Run(res.converged, res.iterations, float(h[1]) if len(h) > 1 else None, below, h.tolist()[:200])
        report(f"fig5 {sname}: paper {runs[f'{sname}/paper'].iterations} it, fabrikc {runs[f'{sname}/fabrikc'].iterations} it")
    return {"target": {"position": p.tolist(), "direction": z.tolist(), "configuration": target_cfg.tolist()}, "runs": runs}


@dataclass(frozen=True)
class Table4Row:
    success: float
    solved: int
    average_iterations: float | None
    max_iterations: int | None
    average_time_s: float | None
    max_time_s: float | None


def inspection_targets(center=(0.0, 0.0, 200.0), distance=30.0):
    """Tip positions on a sphere of radius ``distance`` around ``center``, tip pointing at it:
    viewing directions within 40° of +z (12 azimuths × 4 polar angles, and straight up)."""
    c = np.array(center)
    dirs = [np.array([0.0, 0.0, 1.0])]
    for pol in np.radians([10, 20, 30, 40]):
        for az in np.radians(np.arange(0, 360, 30)):
            dirs.append(np.array([math.sin(pol) * math.cos(az), math.sin(pol) * math.sin(az), math.cos(pol)]))
    Z = np.array(dirs)
    return c - distance * Z, Z


def bench_table4(report) -> dict[str, Any]:
    robot = fabrikc.load_robot(EXAMPLES / "case2.toml")
    P, Z = inspection_targets()
    calls = take_turns({m: solve_call(robot, P, Z, m, max_iter=2000) for m in METHODS}, len(P), rounds=1)
    rows = {}
    for m, c in calls.items():
        ok = verified(robot, np.array([r.configuration.as_array() for r in c.results]), P, Z)
        its = np.array([r.iterations for r in c.results])
        rows[m] = Table4Row(float(ok.mean()), int(ok.sum()), float(its[ok].mean()) if ok.any() else None, int(its[ok].max()) if ok.any() else None,
                            float(c.seconds[ok].mean()) if ok.any() else None, float(c.seconds[ok].max()) if ok.any() else None)
        report(f"table4 {m}: {rows[m].solved}/{len(P)} solved, avg it {rows[m].average_iterations}")
    return {"targets": len(P), "center": [0.0, 0.0, 200.0], "viewing_distance": 30.0, "methods": rows}


@dataclass(frozen=True)
class CrvisSet:
    targets: int
    success: dict[str, float]
    per_call_fabrikc_us: Stats | None


def bench_crvis(n, report) -> dict[str, CrvisSet]:
    crvis = DATA / "crvis"
    out = {}
    for stem in ("crvis_3seg_40mm", "crvis_2seg_40mm"):
        robot = fabrikc.load_robot(crvis / f"{stem}.toml")
        data = np.loadtxt(crvis / f"{stem}.csv", delimiter=",", skiprows=1)[:n]
        P, Z = data[:, :3], data[:, 3:]
        batch = batch_table(robot, P, Z, ("fabrikc", "paper"))
        calls = call_table(robot, P[:1000], Z[:1000], ("fabrikc",), rounds=1)
        out[stem] = CrvisSet(len(P), {m: r.success for m, r in batch.items()}, calls["fabrikc"].us)
        report(f"{stem}: fabrikc {batch['fabrikc'].success:.4f}, paper {batch['paper'].success:.4f}")
    data = np.loadtxt(crvis / "crvis_3seg_40-60mm_per_case.csv", delimiter=",", skiprows=1)[:n]
    res: dict[str, list[bool]] = {"fabrikc": [], "paper": []}
    for row in data:
        robot = fabrikc.Robot(tuple(fabrikc.Segment.continuum(float(L), 90.0) for L in row[:3]))
        p, z = row[3:6], row[6:9]
        for m in res:
            r = fabrikc.solve(robot, p, z, method=m)
            res[m].append(bool(verified(robot, r.configuration.as_array()[None], p[None], z[None])[0]))
    out["crvis_3seg_40-60mm_per_case"] = CrvisSet(len(data), {m: float(np.mean(v)) for m, v in res.items()}, None)
    report(f"crvis per-case lengths: fabrikc {np.mean(res['fabrikc']):.4f}, paper {np.mean(res['paper']):.4f}")
    return out
