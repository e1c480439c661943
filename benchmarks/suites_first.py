"""Suites of a user's first contact: how fast an unreachable target is answered, the command
line's output formats against ``solve_batch``, and the random-target sampler."""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
import tempfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import fabrikc
from common import EXAMPLES
from harness import Stats, interleave, stats, take_turns

#: The goal for the mean cost of an unreachable target (issue 12), µs.
UNREACHABLE_GOAL_US = 100.0


@dataclass(frozen=True)
class UnreachableGroup:
    targets: int
    us: Stats
    reasons: dict[str, int]


@dataclass(frozen=True)
class UnreachableSet:
    beyond_reach: UnreachableGroup
    impossible_direction: UnreachableGroup
    mean_us: float
    drawn_for_directions: int


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def unreachable_targets(robot, n, rng):
    """``n`` targets beyond the robot's reach (1.05–3 reaches from its base, random directions),
    and ``n`` reachable positions with random directions that neither FABRIKc nor DLS reaches
    (kept from a larger draw: an impossible direction as far as two solvers can tell)."""
    base = np.asarray(robot.base_position, dtype=float)
    far = base + _unit(rng, n) * (robot.reach * rng.uniform(1.05, 3.0, n))[:, None]
    far_dirs = _unit(rng, n)
    kept_p, kept_z, drawn = [], [], 0
    for _ in range(50):  # bounded: a robot whose every direction is reachable gives fewer
        P, _z = fabrikc.random_targets(robot, 4 * n, rng)
        Z = _unit(rng, 4 * n)
        drawn += 4 * n
        bad = ~fabrikc.solve_batch(robot, P, Z).converged
        bad &= ~fabrikc.solve_batch(robot, P, Z, method="dls").converged
        kept_p.append(P[bad])
        kept_z.append(Z[bad])
        if sum(len(p) for p in kept_p) >= n:
            break
    return (far, far_dirs), (np.vstack(kept_p)[:n], np.vstack(kept_z)[:n]), drawn


def _group(robot, P, Z) -> UnreachableGroup:
    def call(i):
        return fabrikc.solve, (robot, P[i], Z[i]), {}

    calls = take_turns({"fabrikc": call}, len(P), rounds=3)["fabrikc"]
    if any(r.converged for r in calls.results):
        raise RuntimeError("an 'unreachable' target was solved: the set is wrong")
    return UnreachableGroup(len(P), stats(1e6 * calls.seconds), dict(Counter(r.reason for r in calls.results)))


def bench_unreachable(n, report) -> dict[str, UnreachableSet]:
    """Mean cost of a "no": half beyond reach, half within reach with impossible directions."""
    out = {}
    rng = np.random.default_rng(29)
    for name in ("case1", "case2"):
        robot = fabrikc.load_robot(EXAMPLES / f"{name}.toml")
        (fp, fz), (dp, dz), drawn = unreachable_targets(robot, n, rng)
        beyond, direction = _group(robot, fp, fz), _group(robot, dp, dz)
        mean = (beyond.us.mean * beyond.targets + direction.us.mean * direction.targets) / (beyond.targets + direction.targets)
        out[name] = UnreachableSet(beyond, direction, mean, drawn)
        report(f"unreachable {name}: mean {mean:.0f} us (beyond reach {beyond.us.mean:.1f}, directions {direction.us.mean:.0f}; "
               f"{direction.reasons})")
    return out


@dataclass(frozen=True)
class FormatRow:
    rows_per_second: float
    ratio_to_batch: float
    runs_s: list[float]
    peak_rss_mb: float | None


@dataclass(frozen=True)
class Formats:
    targets: int
    batch_solves_per_second: float
    batch_runs_s: list[float]
    csv: FormatRow
    jsonl: FormatRow


def _cli(argv: list[str]) -> None:
    with contextlib.redirect_stderr(io.StringIO()):
        code = fabrikc.cli.main(argv)
    if code != 0:
        raise RuntimeError(f"fabrikc {' '.join(argv)}: exit {code}")


def _peak_rss_mb(argv: list[str]) -> float | None:
    """Peak resident memory of ``fabrikc ARGV`` in a fresh process (Linux: ru_maxrss in kB)."""
    exe = Path(sys.executable).with_name("fabrikc")
    if not exe.exists():
        return None
    probe = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, capture_output=True); "
             "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    proc = subprocess.run([sys.executable, "-c", probe, str(exe), *argv], capture_output=True, text=True, check=False)
    return int(proc.stdout) / 1024 if proc.returncode == 0 else None


def bench_formats(n, report) -> Formats:
    """``fabrikc solve --targets`` (parse, solve, write) against ``solve_batch`` on the same
    targets already in memory, taking turns in one process; memory in fresh processes."""
    import fabrikc.cli  # noqa: F401  (the CLI's main, run in this process)

    robot_file = str(EXAMPLES / "case1.toml")
    robot = fabrikc.load_robot(robot_file)
    P, Z = fabrikc.random_targets(robot, n, np.random.default_rng(41))
    with tempfile.TemporaryDirectory() as tmp:
        targets = Path(tmp) / "targets.csv"
        np.savetxt(targets, np.hstack([P, Z]), delimiter=",", header="x,y,z,dx,dy,dz", comments="", fmt="%.17g")
        argv = {fmt: ["solve", robot_file, "--targets", str(targets), "--format", fmt, "--out", str(Path(tmp) / f"out.{fmt}")]
                for fmt in ("csv", "jsonl")}
        runs = interleave({"batch": lambda: fabrikc.solve_batch(robot, P, Z),
                           "csv": lambda: _cli(argv["csv"]), "jsonl": lambda: _cli(argv["jsonl"])}, rounds=3,
                          warm=lambda _m: fabrikc.solve_batch(robot, P[:8], Z[:8]))
        rss = {fmt: _peak_rss_mb(a) for fmt, a in argv.items()}
    batch = n / runs["batch"].median_s
    rows = {fmt: FormatRow(n / runs[fmt].median_s, (n / runs[fmt].median_s) / batch, runs[fmt].runs_s, rss[fmt]) for fmt in ("csv", "jsonl")}
    report(f"formats ({n:,} rows): batch {batch:,.0f}/s, csv {rows['csv'].rows_per_second:,.0f}/s ({rows['csv'].ratio_to_batch:.0%}), "
           f"jsonl {rows['jsonl'].rows_per_second:,.0f}/s ({rows['jsonl'].ratio_to_batch:.0%}); peak RSS {rss}")
    return Formats(n, batch, runs["batch"].runs_s, rows["csv"], rows["jsonl"])


@dataclass(frozen=True)
class Sampling:
    targets: int
    targets_per_second: dict[str, float]


def bench_sampling(n, report) -> Sampling:
    """``fabrikc.random_targets``: random configurations and their forward kinematics."""
    rates = {}
    for name in ("case1", "case2"):
        robot = fabrikc.load_robot(EXAMPLES / f"{name}.toml")
        run = interleave({name: lambda r=robot: fabrikc.random_targets(r, n, np.random.default_rng(5))}, rounds=5,
                         warm=lambda _m, r=robot: fabrikc.random_targets(r, 8, np.random.default_rng(5)))[name]
        rates[name] = n / run.median_s
    report("random_targets: " + ", ".join(f"{k} {v:,.0f}/s" for k, v in rates.items()))
    return Sampling(n, rates)
