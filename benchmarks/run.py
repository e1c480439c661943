"""fabrikc benchmarks: run with ``fabrikc bench`` (or ``python benchmarks/run.py``).

Reproduces the paper's case 1 (Fig. 5) and case 2 (Table IV), measures success
and time on random reachable targets and on the external CRVisToolkit sets,
compares FABRIKc with the compiled Jacobian baselines and scipy, and writes
BENCHMARKS.md and benchmarks/results.json. Every success is verified by an
independent forward kinematics (``_reference.py``). All methods are timed in
the same run, side by side; medians are quoted (the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
import typing
from pathlib import Path

import numpy as np

import fabrikc
from fabrikc import Robot, Segment

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _reference import verified  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
CRVIS = ROOT.parent / "shared" / "benchmarks" / "crvis"
METHODS = typing.get_args(fabrikc.Method)


def machine() -> dict:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba
    import scipy

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "numba_threads": numba.config.NUMBA_NUM_THREADS,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "scipy": scipy.__version__,
        "fabrikc": fabrikc.__version__,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }


def five_segment_arm() -> Robot:
    return Robot(tuple(Segment.continuum(L, 90.0) for L in (60.0, 50.0, 40.0, 30.0, 20.0)), name="five-segment")


def random_family_robot(rng: np.random.Generator) -> Robot:
    """The random-topology family: 2–4 continuum segments (20–60 mm, limits 45–120°),
    rigid links (5–25 mm) after some, and half of them on a prismatic feed (0–50..150 mm)."""
    segs = []
    for _ in range(int(rng.integers(2, 5))):
        segs.append(Segment.continuum(float(rng.uniform(20, 60)), float(rng.uniform(45, 120))))
        if rng.random() < 0.3:
            segs.append(Segment.rigid(float(rng.uniform(5, 25))))
    if rng.random() < 0.5:
        segs.insert(0, Segment.prismatic(0.0, float(rng.uniform(50, 150))))
    return Robot(tuple(segs), name="random")


def stats(values) -> dict:
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return {"median": None, "mean": None, "p99": None, "max": None}
    return {"median": float(np.median(a)), "mean": float(a.mean()), "p99": float(np.percentile(a, 99)), "max": float(a.max())}


#: Per-call timing: the methods take turns in blocks of this many targets.
BLOCK = 20


def per_call(robot, positions, directions, methods, max_iter=1000, rounds=1):
    """Solve one by one with fabrikc.solve, the methods taking turns in blocks of
    BLOCK targets: a noisy spell of the machine falls on all of them alike, and each
    method runs warm, as in a loop of calls (taking turns on every target, a call
    came after another method's, often a long one, and paid for its cold caches:
    case 1, FABRIKc 10.9 µs against 8.5 µs in one run).

    With ``rounds`` > 1 every target is solved that many times, in rounds over the
    whole set, and its time is the median of its rounds (a spell that slows one
    round does not count). Returns {method: (configs, iterations, seconds per call)}.
    """
    n = len(positions)
    out = {m: (np.empty((n, robot.n_segments, 3)), np.empty(n), np.empty((rounds, n))) for m in methods}
    for method in methods:  # warm
        fabrikc.solve(robot, positions[0], None if directions is None else directions[0], method=method)
    for k in range(rounds):
        for start in range(0, n, BLOCK):
            for method in methods:
                cfgs, its, secs = out[method]
                for i in range(start, min(start + BLOCK, n)):
                    d = None if directions is None else directions[i]
                    t0 = time.perf_counter()
                    res = fabrikc.solve(robot, positions[i], d, method=method, max_iter=max_iter)
                    secs[k, i] = time.perf_counter() - t0
                    cfgs[i] = res.configuration.as_array()
                    its[i] = res.iterations
    return {m: (cfgs, its, np.median(secs, axis=0)) for m, (cfgs, its, secs) in out.items()}


def scipy_solve(robot, positions, directions):
    """scipy.optimize.least_squares on the same model, limits and pose residual (what a user would write)."""
    from scipy.optimize import least_squares

    segs = robot.segments
    cont = [i for i, s in enumerate(segs) if s.type is fabrikc.SegmentType.CONTINUUM]
    var = [i for i, s in enumerate(segs) if not s.fixed_length]
    lo, hi = [], []
    for i in cont:
        b = math.radians(segs[i].max_bend_deg)
        lo += [-b, -b]
        hi += [b, b]
    for i in var:
        lo.append(segs[i].length_min)
        hi.append(segs[i].length_max)
    scale = robot.reach
    straight = robot.straight().as_array()

    def to_cfg(x):
        cfg = straight.copy()
        for q, i in enumerate(cont):
            bx, by = x[2 * q], x[2 * q + 1]
            cfg[i, 0] = math.hypot(bx, by)
            cfg[i, 1] = math.atan2(by, bx)
        for q, i in enumerate(var):
            cfg[i, 2] = x[2 * len(cont) + q]
        return cfg

    out = np.empty((len(positions), robot.n_segments, 3))
    secs = np.empty(len(positions))
    x0 = np.array([1e-3, 0.0] * len(cont) + [straight[i, 2] for i in var])
    for j, p in enumerate(positions):
        z = None if directions is None else directions[j]

        def residual(x, p=p, z=z):
            fk = fabrikc.forward(robot, to_cfg(x))
            r = fk.tip_position - p
            return r if z is None else np.concatenate([r, scale * (fk.tip_direction - z)])

        t0 = time.perf_counter()
        sol = least_squares(residual, x0, bounds=(lo, hi), xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=2000)
        secs[j] = time.perf_counter() - t0
        cfg = to_cfg(sol.x)
        for i in cont:  # the disc limit: clip θ (the box is looser)
            cfg[i, 0] = min(cfg[i, 0], math.radians(segs[i].max_bend_deg))
        out[j] = cfg
    return out, secs


def success_table(robot, positions, directions, methods=("fabrikc", "paper"), runs=5):
    """Batch-solve every target per method; verified success, iterations, wall time per solve.

    The methods take turns, ``runs`` rounds, and the median wall time is kept: a batch
    of 10,000 takes tens of ms, and a noisy spell of the machine can double one run.
    """
    walls = {m: [] for m in methods}
    last = {}
    for method in methods:  # warm
        fabrikc.solve_batch(robot, positions[:4], None if directions is None else directions[:4], method=method)
    for _ in range(runs):
        for method in methods:
            t0 = time.perf_counter()
            last[method] = fabrikc.solve_batch(robot, positions, directions, method=method)
            walls[method].append(time.perf_counter() - t0)
    rows = {}
    for method in methods:
        b = last[method]
        ok = verified(robot, b.configurations, positions, directions)
        rows[method] = {
            "success": float(ok.mean()),
            "claimed_but_unverified": int((b.converged & ~ok).sum()),
            "iterations": stats(b.iterations),
            "batch_us_per_solve": 1e6 * statistics.median(walls[method]) / len(positions),
        }
    return rows


def reachable(robot, n, rng):
    return fabrikc.random_targets(robot, n, rng)


def bench_random(n, n_timed, rng, report):
    robots = {
        "case1": fabrikc.load_robot(EXAMPLES / "case1.toml"),
        "case2": fabrikc.load_robot(EXAMPLES / "case2.toml"),
        "five-segment": five_segment_arm(),
    }
    out = {}
    for name, robot in robots.items():
        P, Z = reachable(robot, n, rng)
        for with_dir in (True, False):
            D = Z if with_dir else None
            key = f"{name}/{'pose' if with_dir else 'position'}"
            entry = {"targets": n, "methods": success_table(robot, P, D, methods=("fabrikc", "paper", "dls"))}
            # single-call timing of every method on the same subset, side by side
            timed = {}
            calls = per_call(robot, P[:n_timed], None if D is None else D[:n_timed], METHODS, rounds=3)
            for method in METHODS:
                cfgs, its, secs = calls[method]
                ok = verified(robot, cfgs, P[:n_timed], None if D is None else D[:n_timed])
                timed[method] = {"success": float(ok.mean()), "us": stats(1e6 * secs), "iterations": stats(its)}
            entry["per_call"] = {"targets": n_timed, **timed}
            out[key] = entry
            report(f"{key}: fabrikc {entry['methods']['fabrikc']['success']:.4f}, paper {entry['methods']['paper']['success']:.4f}; "
                   f"median us/call fabrikc {timed['fabrikc']['us']['median']:.1f} dls {timed['dls']['us']['median']:.1f}")
    # the random-topology family: one robot per target
    fam = {"fabrikc": [], "paper": []}
    fam_it = {"fabrikc": [], "paper": []}
    fam_t = {"fabrikc": [], "paper": []}
    for with_dir in (True, False):
        key = f"random-topologies/{'pose' if with_dir else 'position'}"
        for m in fam:
            fam[m], fam_it[m], fam_t[m] = [], [], []
        for _ in range(n):
            robot = random_family_robot(rng)
            cfg = fabrikc.random_configuration(robot, rng)
            fk = fabrikc.forward(robot, cfg)
            p, z = fk.tip_position.copy(), fk.tip_direction.copy()
            for m in fam:
                t0 = time.perf_counter()
                res = fabrikc.solve(robot, p, z if with_dir else None, method=m)
                fam_t[m].append(time.perf_counter() - t0)
                ok = verified(robot, res.configuration.as_array()[None], p[None], z[None] if with_dir else None)[0]
                fam[m].append(bool(ok))
                fam_it[m].append(res.iterations)
        out[key] = {
            "targets": n,
            "methods": {m: {"success": float(np.mean(fam[m])), "iterations": stats(fam_it[m]), "per_call_us": stats(1e6 * np.array(fam_t[m]))} for m in fam},
        }
        report(f"{key}: fabrikc {out[key]['methods']['fabrikc']['success']:.4f}, paper {out[key]['methods']['paper']['success']:.4f}")
    return out


def bench_scipy(n, rng, report):
    robot = fabrikc.load_robot(EXAMPLES / "case1.toml")
    P, Z = reachable(robot, n, rng)
    cfgs, secs = scipy_solve(robot, P, Z)
    ok = verified(robot, cfgs, P, Z)
    fcfg, fits, fsecs = per_call(robot, P, Z, ("fabrikc",))["fabrikc"]
    fok = verified(robot, fcfg, P, Z)
    out = {
        "targets": n,
        "scipy_least_squares": {"success": float(ok.mean()), "us": stats(1e6 * secs)},
        "fabrikc": {"success": float(fok.mean()), "us": stats(1e6 * fsecs)},
    }
    out["ratio_median"] = out["scipy_least_squares"]["us"]["median"] / out["fabrikc"]["us"]["median"]
    report(f"scipy least_squares on case 1: {out['scipy_least_squares']['us']['median']:.0f} us median, ratio {out['ratio_median']:.0f}x")
    return out


def bench_fig5(report):
    """Case 1 from two initial configurations: error against iteration (Fig. 5c, d)."""
    robot = fabrikc.load_robot(EXAMPLES / "case1.toml")
    target_cfg = np.array([[math.radians(30), 0.0, 50], [math.radians(45), math.radians(90), 40], [math.radians(60), math.radians(-45), 30]])
    fk = fabrikc.forward(robot, target_cfg)
    p, z = fk.tip_position.copy(), fk.tip_direction.copy()
    starts = {
        "straight": robot.straight().as_array(),
        "bent": np.array([[math.radians(40), math.radians(180), 50], [math.radians(40), math.radians(-60), 40], [math.radians(40), math.radians(60), 30]]),
    }
    out = {"target": {"position": p.tolist(), "direction": z.tolist(), "configuration": target_cfg.tolist()}}
    for sname, start in starts.items():
        for method in ("paper", "fabrikc", "jacobian", "dls"):
            res = fabrikc.solve(robot, p, z, initial=start, method=method, history=True, max_iter=2000)
            h = res.history
            reach = next((i for i, e in enumerate(h) if e < 1e-3), None)
            out[f"{sname}/{method}"] = {
                "converged": res.converged,
                "iterations": res.iterations,
                "error_after_first": float(h[1]) if len(h) > 1 else None,
                "history": h.tolist()[:200],
                "first_iteration_below_tol": reach,
            }
        report(f"fig5 {sname}: paper {out[f'{sname}/paper']['iterations']} it, fabrikc {out[f'{sname}/fabrikc']['iterations']} it")
    return out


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


def bench_table4(report):
    robot = fabrikc.load_robot(EXAMPLES / "case2.toml")
    P, Z = inspection_targets()
    out = {"targets": len(P), "center": [0.0, 0.0, 200.0], "viewing_distance": 30.0}
    calls = per_call(robot, P, Z, METHODS, max_iter=2000)
    for method in METHODS:
        cfgs, its, secs = calls[method]
        ok = verified(robot, cfgs, P, Z)
        out[method] = {
            "success": float(ok.mean()),
            "solved": int(ok.sum()),
            "average_iterations": float(its[ok].mean()) if ok.any() else None,
            "max_iterations": int(its[ok].max()) if ok.any() else None,
            "average_time_s": float(secs[ok].mean()) if ok.any() else None,
            "max_time_s": float(secs[ok].max()) if ok.any() else None,
        }
        report(f"table4 {method}: {out[method]['solved']}/{len(P)} solved, avg it {out[method]['average_iterations']}")
    return out, (P, Z)


def bench_crvis(n, report):
    out = {}
    if not CRVIS.is_dir():
        report(f"CRVisToolkit sets not found at {CRVIS}: skipped")
        return out
    for stem in ("crvis_3seg_40mm", "crvis_2seg_40mm"):
        robot = fabrikc.load_robot(CRVIS / f"{stem}.toml")
        data = np.loadtxt(CRVIS / f"{stem}.csv", delimiter=",", skiprows=1)[:n]
        P, Z = data[:, :3], data[:, 3:]
        entry = {"targets": len(P), "methods": success_table(robot, P, Z)}
        cfgs, its, secs = per_call(robot, P[:1000], Z[:1000], ("fabrikc",))["fabrikc"]
        entry["per_call_fabrikc_us"] = stats(1e6 * secs)
        out[stem] = entry
        report(f"{stem}: fabrikc {entry['methods']['fabrikc']['success']:.4f}, paper {entry['methods']['paper']['success']:.4f}")
    data = np.loadtxt(CRVIS / "crvis_3seg_40-60mm_per_case.csv", delimiter=",", skiprows=1)[:n]
    res = {"fabrikc": [], "paper": []}
    for row in data:
        robot = Robot(tuple(Segment.continuum(float(L), 90.0) for L in row[:3]))
        p, z = row[3:6], row[6:9]
        for m in res:
            r = fabrikc.solve(robot, p, z, method=m)
            res[m].append(bool(verified(robot, r.configuration.as_array()[None], p[None], z[None])[0]))
    out["crvis_3seg_40-60mm_per_case"] = {"targets": len(data), "methods": {m: {"success": float(np.mean(v))} for m, v in res.items()}}
    report(f"crvis per-case lengths: fabrikc {np.mean(res['fabrikc']):.4f}, paper {np.mean(res['paper']):.4f}")
    return out


def bench_batch(n, report):
    robot = fabrikc.load_robot(EXAMPLES / "case1.toml")
    P, Z = fabrikc.random_targets(robot, n, np.random.default_rng(7))
    fabrikc.solve_batch(robot, P[:8], Z[:8])
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        b = fabrikc.solve_batch(robot, P, Z)
        runs.append(time.perf_counter() - t0)
    rate = n / statistics.median(runs)
    ok = verified(robot, b.configurations, P, Z)
    report(f"batch: {rate:,.0f} case-1 solves/s, success {ok.mean():.4f}")
    return {"targets": n, "solves_per_second": rate, "success": float(ok.mean()), "runs_s": runs}


def tracking_path(robot, n_waypoints, steps, rng):
    """Tip poses along a smooth path: random configurations joined by straight lines in
    (bending vector θ(cos δ, sin δ), length), ``steps`` poses between two, by forward kinematics."""
    cont = np.array([s.type is fabrikc.SegmentType.CONTINUUM for s in robot.segments])
    ways = [fabrikc.random_configuration(robot, rng).as_array() for _ in range(n_waypoints)]
    P, Z = [], []
    for a, b in zip(ways[:-1], ways[1:]):
        va = a[:, 0:1] * np.stack([np.cos(a[:, 1]), np.sin(a[:, 1])], 1)
        vb = b[:, 0:1] * np.stack([np.cos(b[:, 1]), np.sin(b[:, 1])], 1)
        for s in np.arange(steps) / steps:
            v = (1 - s) * va + s * vb
            cfg = np.stack([np.where(cont, np.hypot(v[:, 0], v[:, 1]), 0.0), np.arctan2(v[:, 1], v[:, 0]), (1 - s) * a[:, 2] + s * b[:, 2]], 1)
            fk = fabrikc.forward(robot, cfg)
            P.append(fk.tip_position)
            Z.append(fk.tip_direction)
    return np.array(P), np.array(Z)


def bench_tracking(n_waypoints, report, rounds=3):
    """A control loop: every solve starts from the method's own previous solution
    (as a caller passes ``initial``), along a path whose poses are about 1 % of the
    configuration ranges apart; the methods take turns in blocks of BLOCK targets.
    The path is run ``rounds`` times (the solves are deterministic, so every round
    solves the same problems); a pose's time is the median of its rounds."""
    out = {}
    rng = np.random.default_rng(17)
    for name in ("case1", "case2"):
        robot = fabrikc.load_robot(EXAMPLES / f"{name}.toml")
        P, Z = tracking_path(robot, n_waypoints, 100, rng)
        n = len(P)
        cfgs = {m: np.empty((n, robot.n_segments, 3)) for m in METHODS}
        its = {m: np.empty(n) for m in METHODS}
        secs = {m: np.empty((rounds, n)) for m in METHODS}
        for k in range(rounds):
            cur = {m: fabrikc.solve(robot, P[0], Z[0], method=m).configuration for m in METHODS}
            for start in range(0, n, BLOCK):
                for m in METHODS:
                    for i in range(start, min(start + BLOCK, n)):
                        t0 = time.perf_counter()
                        res = fabrikc.solve(robot, P[i], Z[i], initial=cur[m], method=m)
                        secs[m][k, i] = time.perf_counter() - t0
                        cfgs[m][i] = res.configuration.as_array()
                        its[m][i] = res.iterations
                        if res.converged:
                            cur[m] = res.configuration
        entry = {"targets": n}
        for m in METHODS:
            ok = verified(robot, cfgs[m], P, Z)
            entry[m] = {"success": float(ok.mean()), "us": stats(1e6 * np.median(secs[m], axis=0)), "iterations": stats(its[m])}
        out[name] = entry
        report(f"tracking {name}: median us/call fabrikc {entry['fabrikc']['us']['median']:.1f} dls {entry['dls']['us']['median']:.1f}")
    return out


BUDGETS = (5, 10, 20, 50, 1000)


def bench_budget(n, report):
    """Success against the iteration bound max_iter (all the work of a solve), targets with direction."""
    out = {}
    rng = np.random.default_rng(3)
    for name in ("case1", "case2"):
        robot = fabrikc.load_robot(EXAMPLES / f"{name}.toml")
        P, Z = fabrikc.random_targets(robot, n, rng)
        rows = {}
        for budget in BUDGETS:
            b = fabrikc.solve_batch(robot, P, Z, max_iter=budget)
            ok = verified(robot, b.configurations, P, Z)
            rows[str(budget)] = {"success": float(ok.mean()), "max_iterations": int(b.iterations.max())}
        out[name] = {"targets": n, "max_iter": rows}
        report(f"budget {name}: " + ", ".join(f"{k}: {v['success']:.4f}" for k, v in rows.items()))
    return out


def bench_cli(report):
    exe = Path(sys.executable).with_name("fabrikc")
    cmd = [str(exe) if exe.exists() else "fabrikc", "solve", str(EXAMPLES / "case1.toml"),
           "--target", "51.9241", "-25.2981", "95.2654", "--direction", "0.9236", "0.0795", "0.375"]
    subprocess.run(cmd, capture_output=True, check=False)  # warm the compile cache
    walls = []
    for _ in range(5):
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, check=False)
        walls.append(time.perf_counter() - t0)
    report(f"cli: median {statistics.median(walls):.2f} s wall (exit {proc.returncode})")
    return {"median_s": statistics.median(walls), "runs_s": walls, "exit_code": proc.returncode}


def fmt(x, digits=1):
    return "–" if x is None else f"{x:.{digits}f}"


def write_markdown(res: dict, path: Path) -> None:
    m = res["machine"]
    L = []
    L.append("# Benchmarks\n")
    L.append(f"Written by `fabrikc bench` on {m['date']}: {m['cpu']}, {m['cores']} cores, {m['platform']}; "
             f"Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}, scipy {m['scipy']}, fabrikc {m['fabrikc']}. "
             f"All methods were measured side by side in one run, taking turns in blocks of {BLOCK} targets (per call); times are wall-clock per call of the Python API "
             "(`fabrikc.solve`) unless marked batch. The machine is shared and noisy: read medians. "
             "Success is verified by an independent numpy forward kinematics written from eqs. (1)–(2): "
             "tip within 1e-3 robot units, direction within 0.01°, every θ and length inside its limits.\n")
    L.append("## Random reachable targets (forward kinematics of random configurations inside the limits)\n")
    L.append("Batch columns: wall time of `solve_batch` over all the set's targets on both cores (methods taking turns, median of 5 runs), per target (a mean, "
             "tails included); the DLS column is the same batch with `method=\"dls\"` and, in brackets, its ratio to FABRIKc: "
             "the two kernels compared without the Python call around them.\n")
    L.append("| set | targets | FABRIKc success | paper success | DLS success | FABRIKc it mean / p99 | paper it mean / p99 "
             "| batch µs/solve FABRIKc | batch µs/solve DLS (ratio) |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    for key, e in res["random"].items():
        f, p = e["methods"]["fabrikc"], e["methods"]["paper"]
        d = e["methods"].get("dls")
        if "batch_us_per_solve" in f:
            batch = fmt(f["batch_us_per_solve"], 2)
            batch_dls = f"{fmt(d['batch_us_per_solve'], 2)} ({d['batch_us_per_solve'] / f['batch_us_per_solve']:.2f}×)"
        else:
            batch = f"– (one robot per target; per call: median {fmt(f['per_call_us']['median'])}, p99 {fmt(f['per_call_us']['p99'])})"
            batch_dls = "–"
        dls_success = f"{d['success']:.4f}" if d else "–"
        L.append(f"| {key} | {e['targets']} | {f['success']:.4f} | {p['success']:.4f} | {dls_success} | "
                 f"{f['iterations']['mean']:.1f} / {f['iterations']['p99']:.0f} | "
                 f"{p['iterations']['mean']:.1f} / {p['iterations']['p99']:.0f} | {batch} | {batch_dls} |")
    L.append("\n### One call at a time, every method on the same targets\n")
    L.append(f"Every method solves every target, one `fabrikc.solve` call each, the methods taking turns in blocks of {BLOCK} "
             "targets (each runs warm, as in a loop of calls), in three rounds over the set; a target's time is the "
             "median of its three rounds, and the table gives the median, mean and p99 of those over the targets.\n")
    L.append("| set | method | success | median µs | mean µs | p99 µs | median it | ratio of medians to FABRIKc |")
    L.append("|---|---|---|---|---|---|---|---|")
    for key, e in res["random"].items():
        if "per_call" not in e:
            continue
        base = e["per_call"]["fabrikc"]["us"]["median"]
        for method in METHODS:
            t = e["per_call"][method]
            L.append(f"| {key} ({e['per_call']['targets']}) | {method} | {t['success']:.4f} | {t['us']['median']:.1f} | {t['us']['mean']:.1f} | "
                     f"{t['us']['p99']:.1f} | {t['iterations']['median']:.0f} | {t['us']['median'] / base:.2f} |")
    s = res["scipy"]
    L.append(f"\n`scipy.optimize.least_squares` on the same model, box limits and pose residual (case 1, {s['targets']} targets): "
             f"success {s['scipy_least_squares']['success']:.3f}, median {s['scipy_least_squares']['us']['median']:.0f} µs; "
             f"FABRIKc on the same targets: success {s['fabrikc']['success']:.3f}, median {s['fabrikc']['us']['median']:.1f} µs — "
             f"**{s['ratio_median']:.0f}×**.\n")
    b = res["batch"]
    L.append(f"Batch (`solve_batch`, {m['numba_threads']} threads): **{b['solves_per_second']:,.0f} case-1 solves/s** "
             f"on {b['targets']:,} targets (success {b['success']:.4f}).\n")
    if "budget" in res:
        L.append("### Iteration budget\n")
        L.append("`max_iter` bounds all the work of a solve (reaching iterations, Gauss–Newton steps, escape iterations): "
                 "success on random targets with direction, by budget (the largest `iterations` used in brackets).\n")
        L.append("| set | targets | " + " | ".join(f"max_iter {k}" for k in BUDGETS) + " |")
        L.append("|---|---|" + "---|" * len(BUDGETS))
        for key, e in res["budget"].items():
            cells = " | ".join(f"{e['max_iter'][str(k)]['success']:.4f} ({e['max_iter'][str(k)]['max_iterations']})" for k in BUDGETS)
            L.append(f"| {key}/pose | {e['targets']} | {cells} |")
        L.append("")
    if "tracking" in res:
        L.append("### Tracking a path: every solve starts from the previous solution\n")
        L.append("A control loop passes the last solution as `initial`: the poses of a smooth path through random configurations "
                 "(bending vectors and lengths interpolated, about 1 % of their ranges apart), each method starting from its own "
                 f"previous solution, taking turns in blocks of {BLOCK} targets, in three rounds over the path (a pose's time is the "
                 "median of its rounds). With direction.\n")
        L.append("| robot | method | success | median µs | p99 µs | mean it | max it | ratio of medians to FABRIKc |")
        L.append("|---|---|---|---|---|---|---|---|")
        for key, e in res["tracking"].items():
            base = e["fabrikc"]["us"]["median"]
            for method in METHODS:
                t = e[method]
                L.append(f"| {key} ({e['targets']}) | {method} | {t['success']:.4f} | {t['us']['median']:.1f} | {t['us']['p99']:.1f} | "
                         f"{t['iterations']['mean']:.2f} | {t['iterations']['max']:.0f} | {t['us']['median'] / base:.2f} |")
        L.append("")
    c = res["cli"]
    L.append(f"CLI: `fabrikc solve` on one target, fresh process, warm compile cache: median **{c['median_s']:.2f} s** wall.\n")
    L.append("## Case 1 (Fig. 5): error against iteration\n")
    L.append("| start | method | converged | iterations | error after iteration 1 (mm) |")
    L.append("|---|---|---|---|---|")
    for key, e in res["fig5"].items():
        if key == "target":
            continue
        start, method = key.split("/")
        L.append(f"| {start} | {method} | {e['converged']} | {e['iterations']} | {fmt(e['error_after_first'], 4)} |")
    t4 = res["table4"]
    L.append(f"\n## Case 2 (Table IV): inspection workload\n\n{t4['targets']} views of the point {t4['center']} at {t4['viewing_distance']} mm, "
             "the tip pointing at it (viewing directions within 40° of +z; steeper views are out of this robot's reach). "
             "Averages over the solved views.\n")
    L.append("| method | solved | average iterations | max iterations | average time (s) | max time (s) |")
    L.append("|---|---|---|---|---|---|")
    L.append("| paper, MATLAB (Table IV) FABRIKc | – | 44.56 | 112 | 0.0222 | 0.0826 |")
    L.append("| paper, MATLAB (Table IV) Jacobian | – | 1604.8 | 1722 | 0.1926 | 0.2177 |")
    for method in METHODS:
        e = t4[method]
        L.append(f"| {method} | {e['solved']}/{t4['targets']} | {fmt(e['average_iterations'])} | {e['max_iterations']} | "
                 f"{fmt(e['average_time_s'], 7)} | {fmt(e['max_time_s'], 7)} |")
    if res["crvis"]:
        L.append("\n## External set: CRVisToolkit (`shared/benchmarks/crvis`)\n")
        L.append("Their own figures (README there, first 100 cases × 6 starts, 0.1 mm / 1 mrad): their FABRIKc 86 % at "
                 "0.9 ms median solver loop, their Newton–Raphson about 1 % at 54 ms. Ours, 1e-3 mm / 0.01°, one straight start:\n")
        L.append("| set | targets | FABRIKc success | paper success | FABRIKc median µs/call |")
        L.append("|---|---|---|---|---|")
        for key, e in res["crvis"].items():
            per = e.get("per_call_fabrikc_us")
            L.append(f"| {key} | {e['targets']} | {e['methods']['fabrikc']['success']:.4f} | {e['methods']['paper']['success']:.4f} | "
                     f"{fmt(per['median']) if per else '–'} |")
    L.append("\nRaw figures: `benchmarks/results.json`.\n")
    path.write_text("\n".join(L))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="fabrikc bench", description="Run the fabrikc benchmarks.")
    parser.add_argument("--quick", action="store_true", help="small sets (a smoke run, about a minute)")
    parser.add_argument("--out", help="folder for BENCHMARKS.md and results.json (default: the checkout's root and benchmarks/)")
    args = parser.parse_args(argv)
    md = Path(args.out) / "BENCHMARKS.md" if args.out else ROOT / "BENCHMARKS.md"
    js = Path(args.out) / "results.json" if args.out else Path(__file__).resolve().parent / "results.json"
    try:  # before a minute of measuring, not after
        md.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"fabrikc bench: --out {args.out}: cannot make the folder: {exc.strerror or exc}", file=sys.stderr)
        return 2
    n, n_timed, n_scipy, n_batch = (500, 200, 20, 20000) if args.quick else (10000, 2000, 200, 200000)
    rng = np.random.default_rng(20261212)
    say = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
    results = {"machine": machine(), "quick": args.quick}
    results["fig5"] = bench_fig5(say)
    results["table4"], _ = bench_table4(say)
    results["random"] = bench_random(n, n_timed, rng, say)
    results["crvis"] = bench_crvis(n, say)
    results["scipy"] = bench_scipy(n_scipy, rng, say)
    results["batch"] = bench_batch(n_batch, say)
    results["budget"] = bench_budget(n, say)
    results["tracking"] = bench_tracking(3 if args.quick else 21, say)
    results["cli"] = bench_cli(say)
    js.write_text(json.dumps(results, indent=1))
    write_markdown(results, md)
    say(f"wrote {md} and {js}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
