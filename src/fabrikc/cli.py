"""The ``fabrikc`` command line: a thin layer over the Python API.

Exit codes: 0 solved (batch: every row processed), 1 a single target that did
not converge (its JSON is still printed), 2 bad input (one line on stderr).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn, TextIO

from ._batch import solve_batch
from ._errors import FabrikcError
from ._io import count_targets, iter_target_chunks, load_configuration, load_robot
from ._model import Robot
from ._options import DEFAULT_MAX_ITER, DEFAULT_TOL, METHODS
from ._solver import forward, solve

__all__ = ["build_parser", "main"]

EXIT_OK = 0
EXIT_NOT_CONVERGED = 1
EXIT_BAD_INPUT = 2


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit code 2 via ``main``."""

    def error(self, message: str) -> NoReturn:
        raise _UsageError(f"{self.prog}: {message}")


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def _positive_float(text: str) -> float:
    value = _finite_float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def _add_target_options(p: argparse.ArgumentParser, targets_help: str, max_iter: int, methods: tuple[str, ...]) -> None:
    """The robot, target and solver options shared by ``solve`` and ``plot``."""
    p.add_argument("robot", help="robot file (TOML)")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--target", nargs=3, type=_finite_float, metavar=("X", "Y", "Z"), help="tip position")
    group.add_argument("--targets", metavar="FILE.csv", help=targets_help)
    p.add_argument("--direction", nargs=3, type=_finite_float, metavar=("DX", "DY", "DZ"), help="tip direction (omit: free)")
    p.add_argument("--initial", metavar="CONFIG.json", help="start configuration (default: straight, its variable lengths fitted to the target's distance)")
    p.add_argument("--tol", type=_positive_float, default=DEFAULT_TOL, help=f"position tolerance (default {DEFAULT_TOL})")
    p.add_argument("--max-iter", type=_count, default=max_iter, help=f"iteration bound (default {max_iter})")
    p.add_argument("--method", choices=methods, default="fabrikc", help="solver (default fabrikc)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``fabrikc``."""
    parser = _Parser(prog="fabrikc", description="Inverse kinematics of continuum robots (FABRIKc).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p_solve = sub.add_parser("solve", help="solve one target or a CSV of targets; prints JSON")
    _add_target_options(p_solve, "CSV with header x,y,z,dx,dy,dz or x,y,z; prints JSON Lines",
                        DEFAULT_MAX_ITER, METHODS)
    p_solve.add_argument("--history", action="store_true", help="include the per-iteration error history")

    p_plot = sub.add_parser("plot", help="solve and draw: .png/.svg (shape + convergence), .gif (the phases), .html (3D view)")
    _add_target_options(p_plot, "many targets, solutions overlaid (.png, .svg or .html)", 200, ("fabrikc", "paper"))
    p_plot.add_argument("--out", required=True, metavar="FILE", help="output: .png, .svg, .gif or .html")

    p_bench = sub.add_parser("bench", help="run the benchmarks (benchmarks/ in a source checkout); writes results.json and BENCHMARKS.md")
    p_bench.add_argument("--quick", action="store_true", help="small sets: a smoke run of a few minutes")
    p_bench.add_argument("--out", metavar="DIR", help="folder for results.json and BENCHMARKS.md (default: a new folder here, named in the output)")
    p_bench.add_argument("--update-checkout", action="store_true", help="write the checkout's own BENCHMARKS.md and benchmarks/results.json")
    p_bench.add_argument("--only", metavar="SUITE[,SUITE]", help="run these suites only")
    p_bench.add_argument("--report", metavar="RESULTS.json", help="render BENCHMARKS.md from a results file, measuring nothing")

    p_fk = sub.add_parser("fk", help="forward kinematics of a configuration; prints JSON")
    p_fk.add_argument("robot", help="robot file (TOML)")
    p_fk.add_argument("config", metavar="CONFIG.json", help="configuration list (as in a solution's 'configuration')")
    return parser


def _dump(obj: Any, out: TextIO) -> None:
    try:
        text = json.dumps(obj, allow_nan=False)
    except ValueError:  # a NaN or infinity would be a bug; never print one
        raise FabrikcError("internal error: a non-finite number in the output (please report it)") from None
    out.write(text)
    out.write("\n")


def _cmd_solve(args: argparse.Namespace, out: TextIO) -> int:
    robot = load_robot(args.robot)
    initial = load_configuration(robot, args.initial) if args.initial else None
    options = dict(initial=initial, tol=args.tol, max_iter=args.max_iter, method=args.method)
    if args.targets is not None:
        if args.direction is not None:
            raise _UsageError("fabrikc solve: --direction goes with --target; a CSV carries its own directions")
        return _solve_file(robot, args.targets, options, args.history, out)
    result = solve(robot, args.target, args.direction, history=args.history, **options)
    _dump(_solution(result, args.history), out)
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


def _solution(result: Any, with_history: bool) -> dict[str, Any]:
    obj: dict[str, Any] = result.to_dict()
    if with_history and result.history is not None:
        obj["history"] = result.history.tolist()
    return obj


def _solve_file(robot: Robot, path: str, options: dict[str, Any], with_history: bool, out: TextIO) -> int:
    total = count_targets(path)  # validate every row before printing anything (bounded memory)
    progress = _Progress(total) if sys.stderr.isatty() else None
    row = 0
    for positions, directions in iter_target_chunks(path):
        if with_history:  # histories come from the one-target solver
            objs = [
                _solution(solve(robot, positions[i], None if directions is None else directions[i], history=True, **options), True)
                for i in range(positions.shape[0])
            ]
        else:
            batch = solve_batch(robot, positions, directions, **options)
            objs = [batch.to_dict(i) for i in range(len(batch))]
        for obj in objs:
            row += 1
            obj["row"] = row
            _dump(obj, out)
        if progress is not None:
            progress.update(row)
    if progress is not None:
        progress.close()
    return EXIT_OK


class _Progress:
    """A one-line progress bar on stderr (only when stderr is a terminal)."""

    def __init__(self, total: int) -> None:
        self.total = max(total, 1)

    def update(self, done: int) -> None:
        frac = done / self.total
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\rfabrikc: [{bar:<30}] {done}/{self.total} targets")
        sys.stderr.flush()

    def close(self) -> None:
        sys.stderr.write("\n")


def _cmd_fk(args: argparse.Namespace, out: TextIO) -> int:
    robot = load_robot(args.robot)
    config = load_configuration(robot, args.config)
    frames = forward(robot, config).frames
    tip = frames[-1]
    _dump(
        {
            "tip": {"position": tip[:3, 3].tolist(), "direction": tip[:3, 2].tolist(), "rotation": tip[:3, :3].tolist()},
            "frames": [
                {"segment": i, "type": seg.type.value, "position": f[:3, 3].tolist(), "rotation": f[:3, :3].tolist()}
                for i, (seg, f) in enumerate(zip(robot.segments, frames[1:]))
            ],
        },
        out,
    )
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace, out: TextIO) -> int:
    from . import plotting
    from ._trace import trace

    robot = load_robot(args.robot)
    initial = load_configuration(robot, args.initial) if args.initial else None
    ext = Path(args.out).suffix.lower()
    if args.targets is not None:
        if args.direction is not None:
            raise _UsageError("fabrikc plot: --direction goes with --target; a CSV carries its own directions")
        if ext not in (".png", ".svg", ".html"):
            raise _UsageError(f"fabrikc plot: --targets draws .png, .svg or .html, got {Path(args.out).name!r}")
        count_targets(args.targets)
        results, targets = [], []
        for positions, directions in iter_target_chunks(args.targets):
            for i in range(positions.shape[0]):
                d = None if directions is None else directions[i]
                results.append(solve(robot, positions[i], d, initial=initial, tol=args.tol, max_iter=args.max_iter, method=args.method))
                targets.append((positions[i], d))
        plotting.plot_many(robot, results, targets, args.out)
        _dump({"out": args.out, "targets": len(results), "converged": sum(r.converged for r in results)}, out)
        return EXIT_OK
    if ext not in (".png", ".svg", ".gif", ".html"):
        raise _UsageError(f"fabrikc plot: --out must end in .png, .svg, .gif or .html, got {Path(args.out).name!r}")
    rec = trace(robot, args.target, args.direction, initial=initial, tol=args.tol, max_iter=args.max_iter, method=args.method)
    if ext == ".gif":
        plotting.animate_phases(rec, args.out)
    elif ext == ".html":
        plotting.write_html(robot, [rec.result.configuration], args.out, targets=[(rec.target_position, rec.target_direction)])
    else:
        plotting.plot_solution(rec, args.out)
    obj = _solution(rec.result, False)
    obj["out"] = args.out
    _dump(obj, out)
    return EXIT_OK if rec.result.converged else EXIT_NOT_CONVERGED


def _cmd_bench(args: argparse.Namespace) -> int:
    import importlib.util

    script = Path(__file__).resolve().parents[2] / "benchmarks" / "run.py"
    if not script.is_file():
        raise _UsageError(f"fabrikc bench: {script} not found: run it from a source checkout (pip install -e .)")
    spec = importlib.util.spec_from_file_location("fabrikc_benchmarks_run", script)
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    argv = (["--quick"] if args.quick else []) + (["--update-checkout"] if args.update_checkout else [])
    for flag, value in (("--out", args.out), ("--only", args.only), ("--report", args.report)):
        if value:
            argv += [flag, value]
    return int(module.main(argv))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 not converged, 2 bad input)."""
    out = sys.stdout
    try:
        args = build_parser().parse_args(argv)
        if args.command == "solve":
            return _cmd_solve(args, out)
        if args.command == "bench":
            return _cmd_bench(args)
        if args.command == "plot":
            return _cmd_plot(args, out)
        return _cmd_fk(args, out)
    except _UsageError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_BAD_INPUT
    except FabrikcError as exc:
        print(f"fabrikc: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # e.g. `fabrikc solve ... | head`
        return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
