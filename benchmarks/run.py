"""fabrikc benchmarks: run with ``fabrikc bench`` (or ``python benchmarks/run.py``).

Reproduces the paper's case 1 (Fig. 5) and case 2 (Table IV), measures success and time
on random reachable targets and on the CRVisToolkit sets (``benchmarks/data``), compares
FABRIKc with the compiled Jacobian baselines and scipy, and writes results.json and the
BENCHMARKS.md rendered from it (``report.py``) into a new folder of the current directory
(or ``--out DIR``). The checkout's own BENCHMARKS.md and benchmarks/results.json are
written only with ``--update-checkout``. Every success is verified by an independent
forward kinematics (``_reference.py``); methods are timed side by side (``harness.py``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import ROOT, machine  # noqa: E402
from harness import BLOCK, as_json  # noqa: E402
from report import render  # noqa: E402

import suites_clear as clear  # noqa: E402
import suites_drive as drive  # noqa: E402
import suites_first as first  # noqa: E402
import suites_scale as scale  # noqa: E402
import suites_pose as pose  # noqa: E402
import suites_solver as solver  # noqa: E402
import suites_use as use  # noqa: E402


def suites(quick: bool) -> dict[str, Callable[[Callable[[str], None]], Any]]:
    """Every suite by its results key, sized for a full or a quick run."""
    n, n_timed, n_scipy, n_batch = (500, 200, 20, 20000) if quick else (10000, 2000, 200, 200000)
    n_unreachable, n_rows = (100, 20000) if quick else (1000, 1000000)
    rng = np.random.default_rng(20261212)
    return {
        "fig5": solver.bench_fig5,
        "table4": solver.bench_table4,
        "random": lambda say: solver.bench_random(n, n_timed, rng, say),
        "family": lambda say: solver.bench_family(n, rng, say),
        "crvis": lambda say: solver.bench_crvis(n, say),
        "scipy": lambda say: solver.bench_scipy(n_scipy, rng, say),
        "batch": lambda say: use.bench_batch(n_batch, say),
        "budget": lambda say: use.bench_budget(n, say),
        "tracking": lambda say: use.bench_tracking(3 if quick else 21, say),
        "cli": use.bench_cli,
        "first_call": lambda say: use.bench_first_call(1 if quick else 3, say),
        "unreachable": lambda say: first.bench_unreachable(n_unreachable, say),
        "formats": lambda say: first.bench_formats(n_rows, say),
        "sampling": lambda say: first.bench_sampling(n_rows, say),
        "actuation": lambda say: drive.bench_actuation(n_rows, say),
        "path": lambda say: drive.bench_path(3 if quick else 21, say),
        "path_spread": lambda say: drive.bench_path_spread(3 if quick else 21, 4 if quick else 12, say),
        "dask": lambda say: scale.bench_dask(200_000 if quick else 10_000_000, say),
        "workspace": lambda say: scale.bench_workspace(16 if quick else 40, 32, say),
        "obstacles": lambda say: clear.bench_obstacles(10 if quick else 200, say),
        "obstacle_poses": lambda say: clear.bench_obstacle_poses(10 if quick else 200, say),
        "poses": lambda say: pose.bench_poses(n // 2, n_timed, rng, say),
        "solve_all": lambda say: pose.bench_solve_all(5 if quick else 50, 512 if quick else 2048, say),
        "micsolver_demo": pose.bench_micsolver_demo,
        "family_cover": lambda say: pose.bench_family_cover(5 if quick else 20, 100 if quick else 500, say),
    }


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fabrikc bench", description="Run the fabrikc benchmarks.")
    p.add_argument("--quick", action="store_true", help="small sets (a smoke run, a few minutes)")
    p.add_argument("--out", metavar="DIR", help="folder for results.json and BENCHMARKS.md (default: a new folder here)")
    p.add_argument("--update-checkout", action="store_true", help="write the checkout's BENCHMARKS.md and benchmarks/results.json")
    p.add_argument("--only", metavar="SUITE[,SUITE]", help=f"run these suites only (of {', '.join(suites(True))})")
    p.add_argument("--report", metavar="RESULTS.json", help="render BENCHMARKS.md from a results file, measuring nothing")
    return p


def _outputs(args: argparse.Namespace) -> tuple[Path, Path]:
    if args.update_checkout:
        if args.out:
            raise ValueError("--out and --update-checkout name two places: give one")
        return ROOT / "benchmarks" / "results.json", ROOT / "BENCHMARKS.md"
    folder = Path(args.out) if args.out else Path.cwd() / time.strftime("fabrikc-bench-%Y%m%d-%H%M%S")
    return folder / "results.json", folder / "BENCHMARKS.md"


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    say = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
    try:
        js, md = _outputs(args)
    except ValueError as exc:
        print(f"fabrikc bench: {exc}", file=sys.stderr)
        return 2
    try:
        md.parent.mkdir(parents=True, exist_ok=True)  # before minutes of measuring, not after
    except OSError as exc:
        print(f"fabrikc bench: --out {md.parent}: cannot make the folder: {exc.strerror or exc}", file=sys.stderr)
        return 2
    if args.report:
        try:
            data = json.loads(Path(args.report).read_text())
        except (OSError, ValueError) as exc:
            print(f"fabrikc bench: --report {args.report}: {getattr(exc, 'strerror', None) or exc}", file=sys.stderr)
            return 2
        md.write_text(render(data))
        say(f"wrote {md}")
        return 0
    available = suites(args.quick)
    chosen = args.only.split(",") if args.only else list(available)
    unknown = [name for name in chosen if name not in available]
    if unknown:
        print(f"fabrikc bench: --only: unknown suite {unknown[0]!r} (one of {', '.join(available)})", file=sys.stderr)
        return 2
    results: dict[str, Any] = {"machine": machine(), "quick": args.quick, "block": BLOCK}
    for name in chosen:
        results[name] = available[name](say)
    data = as_json(results)
    js.write_text(json.dumps(data, indent=1))
    md.write_text(render(data))
    say(f"wrote {md} and {js}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
