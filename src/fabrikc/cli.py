"""The ``fabrikc`` command line: a thin layer over the Python API.

Exit codes: 0 solved (batch: every row processed), 1 a single target that did not
converge (its JSON is still printed), 2 bad input (one line on stderr). ``-`` for a
file reads standard input.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import NoReturn, TextIO

from ._errors import FabrikcError
from ._options import DEFAULT_MAX_ITER, DEFAULT_TOL, METHODS, PREFER, RANKS

__all__ = ["build_parser", "main", "EXIT_OK", "EXIT_NOT_CONVERGED", "EXIT_BAD_INPUT"]

EXIT_OK = 0
EXIT_NOT_CONVERGED = 1
EXIT_BAD_INPUT = 2


class UsageError(Exception):
    """A command line that does not make sense: one line on stderr, exit code 2."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and exit code 2 via ``main``."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message}")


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


def _positive_int(text: str) -> int:
    value = _count(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text}")
    return value


def _add_target_options(p: argparse.ArgumentParser, targets_help: str, methods: Sequence[str], path_help: str | None = None) -> None:
    """The robot, target and solver options shared by ``solve``, ``plot`` and ``track``."""
    p.add_argument("robot", help="robot file (TOML; - reads standard input)")
    group = p.add_mutually_exclusive_group(required=True)
    if path_help is None or targets_help:
        group.add_argument("--target", nargs=3, type=_finite_float, metavar=("X", "Y", "Z"), help="tip position")
        group.add_argument("--targets", metavar="FILE.csv", help=targets_help)
    if path_help is not None:
        group.add_argument("--path", metavar="FILE.csv", help=path_help)
    if targets_help:
        p.add_argument("--direction", nargs=3, type=_finite_float, metavar=("DX", "DY", "DZ"), help="tip direction (omit: free)")
        p.add_argument("--orientation", nargs=4, type=_finite_float, metavar=("QW", "QX", "QY", "QZ"),
                       help="tip frame as a quaternion, scalar first (a full pose; method fabrikc)")
    p.add_argument("--initial", metavar="CONFIG.json",
                   help="start configuration (default: straight, its variable lengths fitted to the target's distance)")
    p.add_argument("--tol", type=_positive_float, default=None,
                   help=f"position tolerance, robot units (default {DEFAULT_TOL:g} mm in the robot's units)")
    p.add_argument("--max-iter", type=_count, default=DEFAULT_MAX_ITER, help=f"iteration bound (default {DEFAULT_MAX_ITER})")
    p.add_argument("--method", choices=methods, default="fabrikc", help="solver (default fabrikc)")


def _add_scene_options(p: argparse.ArgumentParser, scene_help: str) -> None:
    p.add_argument("--scene", metavar="SCENE.toml", help=scene_help + " (- reads standard input)")
    p.add_argument("--margin", type=_finite_float, default=0.0, help="with --scene: the clearance required, robot units (default 0)")


def _add_prefer_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--prefer", choices=PREFER, default="start",
                   help="with --scene: the first clear solution (default), the one of most clearance, or of least bending")


def _add_all_options(p: argparse.ArgumentParser, all_help: str) -> None:
    p.add_argument("--all", action="store_true", help=all_help)
    p.add_argument("--max-solutions", type=_positive_int, default=32, help="with --all: at most this many solutions (default 32)")
    p.add_argument("--rank", choices=RANKS, default="start",
                   help="with --all: nearest the start (--initial, default straight) first, least bending first, or (with --scene) most clearance first")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``fabrikc``."""
    from ._output import FORMATS

    parser = _Parser(prog="fabrikc", description="Inverse kinematics of continuum robots (FABRIKc).")
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")

    p_solve = sub.add_parser("solve", help="solve one target or a CSV of targets; prints JSON (or CSV)")
    _add_target_options(p_solve, "CSV with header x,y,z,dx,dy,dz or x,y,z (- reads standard input); one output row per target", METHODS)
    p_solve.add_argument("--history", action="store_true", help="include the per-iteration error history (JSON)")
    p_solve.add_argument("--format", choices=FORMATS, default="jsonl", help="with --targets: JSON Lines (default) or CSV")
    p_solve.add_argument("--out", metavar="FILE", help="write the output to FILE instead of standard output")
    p_solve.add_argument("--degrees", action="store_true", help="angles (theta, delta, direction error) in degrees")
    p_solve.add_argument("--scheduler", metavar="ADDRESS", help="with --targets: solve on this Dask scheduler's workers (the dask extra)")
    _add_scene_options(p_solve, "obstacles: a solution must keep the body clear of them (JSON adds clearance)")
    _add_prefer_option(p_solve)
    _add_all_options(p_solve, "with --target: every solution (JSON: count, continuous, solutions)")

    p_track = sub.add_parser("track", help="follow a path: every waypoint from the previous solution; prints JSON Lines (or CSV)")
    _add_target_options(p_track, "", METHODS, "waypoints, CSV with header x,y,z,dx,dy,dz or x,y,z (- reads standard input)")
    p_track.add_argument("--max-step", type=_positive_float, default=None,
                         help="a larger change between waypoints is a jump (range-normalized bend vector; default 0.1)")
    p_track.add_argument("--format", choices=FORMATS, default="jsonl", help="JSON Lines (default) or CSV")
    p_track.add_argument("--out", metavar="FILE", help="write the output to FILE instead of standard output")
    p_track.add_argument("--degrees", action="store_true", help="angles (theta, delta, direction error) in degrees")

    p_plot = sub.add_parser("plot", help="solve and draw: .png/.svg (shape + convergence), .gif (the phases), .html (3D view)")
    _add_target_options(p_plot, "many targets, solutions overlaid (.png, .svg or .html)", ("fabrikc", "paper"),
                        "a path followed waypoint by waypoint, played (.gif or .html)")
    p_plot.add_argument("--out", required=True, metavar="FILE", help="output: .png, .svg, .gif or .html")
    _add_scene_options(p_plot, "with --target: solve among these obstacles and draw them (.png, .svg or .html)")
    _add_prefer_option(p_plot)
    _add_all_options(p_plot, "with --target: every solution, drawn overlaid (.png, .svg or .html)")

    p_fk = sub.add_parser("fk", help="forward kinematics of a configuration, with its limits checked; prints JSON")
    p_fk.add_argument("robot", help="robot file (TOML; - reads standard input)")
    p_fk.add_argument("config", metavar="CONFIG.json", nargs="?",
                      help="configuration: a solution object, its 'configuration' list, or [[theta, delta, length], ...] (- reads standard input)")
    p_fk.add_argument("--actuation", metavar="FILE.json",
                      help='actuator readings instead of a configuration: {"tendons": [[...], ...], "feeds": [...]} (- reads standard input)')

    p_ws = sub.add_parser("workspace", help="a workspace map: reachable voxels and their dexterity, by IK queries at voxel centres (.npz)")
    p_ws.add_argument("robot", help="robot file (TOML; - reads standard input)")
    p_ws.add_argument("--voxel", type=_positive_float, required=True, help="voxel edge, robot units")
    p_ws.add_argument("--directions", type=_positive_int, default=64, help="tip directions tested per reachable voxel (default 64)")
    p_ws.add_argument("--max-iter", type=_count, default=50, help="iteration bound of every query (default 50)")
    p_ws.add_argument("--out", required=True, metavar="MAP.npz", help="the map (.npz: numpy arrays, the robot and units inside)")
    p_ws.add_argument("--plot", metavar="MAP.png|MAP.html", help="also draw it: dexterity in slices (.png/.svg) or in 3-D (.html)")
    p_ws.add_argument("--scheduler", metavar="ADDRESS", help="solve the queries on this Dask scheduler's workers (the dask extra)")
    _add_scene_options(p_ws, "obstacles: a query counts only with the body clear of them")

    p_view = sub.add_parser("view", help="the robot live in the browser: drag the target, it solves at once (the view extra)")
    p_view.add_argument("robot", help="robot file (TOML; - reads standard input)")
    p_view.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1; 0.0.0.0 for every interface)")
    p_view.add_argument("--port", type=_count, default=8080, help="port (default 8080; 0: a free one)")
    p_view.add_argument("--path", metavar="FILE.csv", help="also play this path back (the targets CSV format)")
    _add_scene_options(p_view, "obstacles: drawn, coloured by clearance, and kept clear by the solves")

    p_bench = sub.add_parser("bench", help="run the benchmarks (benchmarks/ in a source checkout); writes results.json and BENCHMARKS.md")
    p_bench.add_argument("--quick", action="store_true", help="small sets: a smoke run of a few minutes")
    p_bench.add_argument("--out", metavar="DIR", help="folder for results.json and BENCHMARKS.md (default: a new folder here, named in the output)")
    p_bench.add_argument("--update-checkout", action="store_true", help="write the checkout's own BENCHMARKS.md and benchmarks/results.json")
    p_bench.add_argument("--only", metavar="SUITE[,SUITE]", help="run these suites only")
    p_bench.add_argument("--report", metavar="RESULTS.json", help="render BENCHMARKS.md from a results file, measuring nothing")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 not converged, 2 bad input)."""
    out: TextIO = sys.stdout
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.version:
            import fabrikc

            out.write(f"fabrikc {fabrikc.__version__}\n")
            return EXIT_OK
        if args.command is None:  # no command: the usage and the list of commands
            parser.print_help(out)
            return EXIT_OK
        from . import _commands

        return int(_commands.COMMANDS[args.command](args, out))
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_BAD_INPUT
    except FabrikcError as exc:
        print(f"fabrikc: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # e.g. `fabrikc solve ... | head`
        return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
