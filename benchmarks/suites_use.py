"""Suites of how the solver is used: batch throughput, the iteration budget, tracking a path
in a control loop, the command line's start-up time, and the first call's compile time."""

from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import fabrikc
from common import EXAMPLES, METHODS, verified
from harness import Stats, interleave, stats, take_turns


@dataclass(frozen=True)
class BatchThroughput:
    targets: int
    solves_per_second: float
    success: float
    runs_s: list[float]


def bench_batch(n, report) -> BatchThroughput:
    robot = fabrikc.load_robot(EXAMPLES / "case1.toml")
    P, Z = fabrikc.random_targets(robot, n, np.random.default_rng(7))
    run = interleave({"fabrikc": lambda: fabrikc.solve_batch(robot, P, Z)}, rounds=3, warm=lambda _m: fabrikc.solve_batch(robot, P[:8], Z[:8]))["fabrikc"]
    ok = verified(robot, run.result.configurations, P, Z)
    rate = n / run.median_s
    report(f"batch: {rate:,.0f} case-1 solves/s, success {ok.mean():.4f}")
    return BatchThroughput(n, rate, float(ok.mean()), run.runs_s)


BUDGETS = (5, 10, 20, 50, 1000)


@dataclass(frozen=True)
class BudgetRow:
    success: float
    max_iterations: int


def bench_budget(n, report) -> dict[str, dict[str, BudgetRow]]:
    """Success against the iteration bound max_iter (all the work of a solve), targets with direction."""
    out = {}
    rng = np.random.default_rng(3)
    for name in ("case1", "case2"):
        robot = fabrikc.load_robot(EXAMPLES / f"{name}.toml")
        P, Z = fabrikc.random_targets(robot, n, rng)
        rows = {}
        for budget in BUDGETS:
            b = fabrikc.solve_batch(robot, P, Z, max_iter=budget)
            rows[str(budget)] = BudgetRow(float(verified(robot, b.configurations, P, Z).mean()), int(b.iterations.max()))
        out[name] = rows
        report(f"budget {name}: " + ", ".join(f"{k}: {v.success:.4f}" for k, v in rows.items()))
    return out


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


@dataclass(frozen=True)
class TrackRow:
    success: float
    us: Stats
    iterations: Stats


def bench_tracking(n_waypoints, report, rounds=3) -> dict[str, dict[str, TrackRow]]:
    """A control loop: every solve starts from the method's own previous solution (as a caller
    passes ``initial``), along a path whose poses are about 1 % of the configuration ranges
    apart, the methods taking turns (harness.take_turns). The solves are deterministic, so
    every round solves the same problems; a pose's time is the median of its rounds."""
    out = {}
    rng = np.random.default_rng(17)
    for name in ("case1", "case2"):
        robot = fabrikc.load_robot(EXAMPLES / f"{name}.toml")
        P, Z = tracking_path(robot, n_waypoints, 100, rng)
        rows = _track(robot, P, Z, rounds)
        out[name] = {"targets": len(P), **rows}
        report(f"tracking {name}: median us/call fabrikc {rows['fabrikc'].us.median:.1f} dls {rows['dls'].us.median:.1f}")
    return out


def _track(robot, P, Z, rounds) -> dict[str, TrackRow]:
    """Every method along the path, each from its own previous solution (a round starts afresh)."""
    first = {m: fabrikc.solve(robot, P[0], Z[0], method=m).configuration for m in METHODS}
    cur = dict(first)

    def make(m):
        def call(i):
            if i == 0:
                cur[m] = first[m]
            return fabrikc.solve, (robot, P[i], Z[i]), {"initial": cur[m], "method": m}
        return call

    def after(m, _i, res):
        if res.converged:
            cur[m] = res.configuration

    calls = take_turns({m: make(m) for m in METHODS}, len(P), rounds=rounds, after=after)
    rows = {}
    for m, c in calls.items():
        ok = verified(robot, np.array([r.configuration.as_array() for r in c.results]), P, Z)
        rows[m] = TrackRow(float(ok.mean()), stats(1e6 * c.seconds), stats([r.iterations for r in c.results]))
    return rows


@dataclass(frozen=True)
class CliStart:
    median_s: float
    runs_s: list[float]
    exit_code: int


def bench_cli(report) -> CliStart:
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
    return CliStart(statistics.median(walls), walls, proc.returncode)


@dataclass(frozen=True)
class FirstCall:
    solve_s: list[float]
    batch_s: list[float]
    median_solve_s: float
    median_batch_s: float


#: The first call, timed inside a fresh process: case 1's README target by ``solve``, or one
#: row of it by ``solve_batch``.
_FIRST_CALL = """
import sys, time
import fabrikc
robot = fabrikc.load_robot(sys.argv[2])
t0 = time.perf_counter()
if sys.argv[1] == "solve":
    ok = fabrikc.solve(robot, [51.9241, -25.2981, 95.2654], [0.9236, 0.0795, 0.375]).converged
else:
    ok = bool(fabrikc.solve_batch(robot, [[51.9241, -25.2981, 95.2654]], [[0.9236, 0.0795, 0.375]]).converged[0])
print(time.perf_counter() - t0, ok)
"""


def _first_call(what: str) -> float:
    """Seconds of the first ``what`` ("solve" or "batch") in a fresh install: a copy of the
    package without any compiled cache, in its own process with its own numba cache folder."""
    with tempfile.TemporaryDirectory(prefix="fabrikc-first-") as tmp:
        shutil.copytree(Path(fabrikc.__file__).parent, Path(tmp) / "fabrikc", ignore=shutil.ignore_patterns("__pycache__"))
        env = dict(os.environ, PYTHONPATH=tmp, NUMBA_CACHE_DIR=str(Path(tmp) / "numba-cache"))
        proc = subprocess.run([sys.executable, "-c", _FIRST_CALL, what, str(EXAMPLES / "case1.toml")], env=env, capture_output=True, text=True, check=True)
    seconds, converged = proc.stdout.split()
    if converged != "True":
        raise RuntimeError(f"the first {what} did not converge")
    return float(seconds)


def bench_first_call(runs, report) -> FirstCall:
    """The first solve and the first batch in a fresh install, taking turns (issue 11: ≤ 30 s)."""
    solve_s, batch_s = [], []
    for _ in range(runs):
        solve_s.append(_first_call("solve"))
        batch_s.append(_first_call("batch"))
    report(f"first call: solve median {statistics.median(solve_s):.1f} s, batch {statistics.median(batch_s):.1f} s")
    return FirstCall(solve_s, batch_s, statistics.median(solve_s), statistics.median(batch_s))
