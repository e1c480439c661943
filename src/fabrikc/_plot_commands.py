"""``fabrikc plot``: solve and draw one target, many, a path, among obstacles, or every solution."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, TextIO

from ._cli_common import all_options_unused, every_solution, output, robot_and_start, writable
from ._errors import InputError
from ._model import Robot
from ._output import dumps
from ._path import solve_path
from ._scene import load_scene
from ._solver import solve
from ._targets import validated_targets
from .cli import EXIT_NOT_CONVERGED, EXIT_OK, UsageError

__all__ = ["plot"]


def _plot_all(args: argparse.Namespace, robot: Robot, options: dict[str, Any], ext: str, out: TextIO) -> int:
    """``fabrikc plot --all``: every solution of one target, drawn overlaid."""
    from . import plotting

    if args.target is None:
        raise UsageError("fabrikc plot: --all goes with --target (every solution of one target)")
    if args.scene is not None:
        raise UsageError("fabrikc plot: --all draws no scene (fabrikc solve --all --scene lists the clear solutions)")
    if ext not in (".png", ".svg", ".html"):
        raise UsageError(f"fabrikc plot: --all draws .png, .svg or .html, got {Path(args.out).name!r}")
    writable(args.out)
    sols = every_solution(args, robot, options, "plot")
    if not len(sols):  # nothing to draw: no file is written
        sys.stderr.write("fabrikc: no solution found: nothing drawn\n")
    else:
        target = (args.target, args.direction if args.orientation is None else sols[0].tip_direction)
        kind = "a continuous family, " if sols.continuous else ""
        plotting.plot_many(robot, list(sols), [target] * len(sols), args.out,
                           title=f"{robot.name or 'robot'}: {kind}{len(sols)} solutions of one target")
    obj = {"out": args.out if len(sols) else None, "count": len(sols), "continuous": sols.continuous, "units": robot.units}
    with output(out, None) as sink:
        sink.write(dumps(obj))
    return EXIT_OK if len(sols) else EXIT_NOT_CONVERGED


def _plot_among(args: argparse.Namespace, robot: Robot, options: dict[str, Any], ext: str, out: TextIO) -> int:
    """``fabrikc plot --scene``: the solution among the obstacles, in a picture."""
    from . import plotting

    if args.target is None:
        raise UsageError("fabrikc plot: --scene goes with --target (one solution among the obstacles)")
    if ext not in (".png", ".svg", ".html"):
        raise UsageError(f"fabrikc plot: --scene draws .png, .svg or .html, got {Path(args.out).name!r}")
    if "-" in (args.robot, args.initial) and args.scene == "-":
        raise UsageError("fabrikc plot: only one file can be read from standard input")
    scene = load_scene(args.scene)
    writable(args.out)
    result = solve(robot, args.target, args.direction, obstacles=scene, margin=args.margin, orientation=args.orientation,
                   prefer=args.prefer, **options)
    if ext == ".html":
        plotting.write_html(robot, [result.configuration], args.out, targets=[(args.target, args.direction)],
                            title=plotting.result_title(robot, result), scene=scene, margin=args.margin)
    else:
        plotting.plot_among(robot, result, args.target, args.direction, scene, args.out, margin=args.margin)
    obj = {**result.to_dict(), "out": args.out}
    with output(out, None) as sink:
        sink.write(dumps(obj))
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


def plot(args: argparse.Namespace, out: TextIO) -> int:
    from . import plotting
    from ._trace import trace

    robot, initial = robot_and_start(args)
    ext = Path(args.out).suffix.lower()
    options = {"initial": initial, "tol": args.tol, "max_iter": args.max_iter, "method": args.method}
    if args.scene is None and (args.margin != 0.0 or args.prefer != "start"):
        raise UsageError("fabrikc plot: --margin and --prefer go with --scene")
    if args.all:
        return _plot_all(args, robot, options, ext, out)
    all_options_unused(args, "plot")
    if args.path is not None:
        return _plot_path(args, robot, initial, ext, out)
    if args.scene is not None:
        return _plot_among(args, robot, options, ext, out)
    if args.targets is not None:
        if args.direction is not None or args.orientation is not None:
            raise UsageError("fabrikc plot: --direction and --orientation go with --target; a CSV carries its own")
        if ext not in (".png", ".svg", ".html"):
            raise UsageError(f"fabrikc plot: --targets draws .png, .svg or .html, got {Path(args.out).name!r}")
        writable(args.out)
        results, targets = [], []
        with validated_targets(args.targets) as valid:
            for chunk in valid.chunks():
                for i in range(chunk.positions.shape[0]):
                    d = None if chunk.directions is None else chunk.directions[i]
                    q = None if chunk.orientations is None else chunk.orientations[i]
                    results.append(solve(robot, chunk.positions[i], d, orientation=q, **options))
                    targets.append((chunk.positions[i], d))
        plotting.plot_many(robot, results, targets, args.out)
        obj: dict[str, Any] = {"out": args.out, "targets": len(results), "converged": sum(r.converged for r in results), "units": robot.units}
    else:
        if ext not in (".png", ".svg", ".gif", ".html"):
            raise UsageError(f"fabrikc plot: --out must end in .png, .svg, .gif or .html, got {Path(args.out).name!r}")
        writable(args.out)
        rec = trace(robot, args.target, args.direction, orientation=args.orientation, **options)
        if ext == ".gif":
            plotting.animate_phases(rec, args.out)
        elif ext == ".html":
            plotting.write_html(robot, [rec.result.configuration], args.out, targets=[(rec.target_position, rec.target_direction)],
                                title=plotting.result_title(robot, rec.result))
        else:
            plotting.plot_solution(rec, args.out)
        obj = {**rec.result.to_dict(), "out": args.out}
    with output(out, None) as sink:
        sink.write(dumps(obj))
    return EXIT_OK if args.targets is not None or obj["converged"] else EXIT_NOT_CONVERGED


def _plot_path(args: argparse.Namespace, robot: Robot, initial: Any, ext: str, out: TextIO) -> int:
    """``plot --path``: the path followed waypoint by waypoint, played as a .gif or an .html."""
    from . import plotting

    if args.direction is not None or args.orientation is not None:
        raise UsageError("fabrikc plot: --direction and --orientation go with --target; a path CSV carries its own")
    if ext not in (".gif", ".html"):
        raise UsageError(f"fabrikc plot: --path plays a .gif or an .html, got {Path(args.out).name!r}")
    writable(args.out)
    with validated_targets(args.path) as valid:
        chunks = list(valid.chunks(max(valid.rows, 1)))
    if not chunks:
        raise InputError("a header and no rows: nothing to play", source=args.path)
    chunk = chunks[0]
    res = solve_path(robot, chunk.positions, chunk.directions, orientations=chunk.orientations, initial=initial, tol=args.tol, max_iter=args.max_iter, method=args.method)
    if ext == ".gif":
        plotting.animate_path(res, chunk.positions, args.out)
    else:
        plotting.write_path_html(res, chunk.positions, args.out)
    obj = {"out": args.out, "waypoints": len(res), "converged": int(res.converged.sum()), "jumps": int(res.jump.sum()), "units": robot.units}
    with output(out, None) as sink:
        sink.write(dumps(obj))
    return EXIT_OK
