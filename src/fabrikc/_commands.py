"""The commands of ``fabrikc`` (``cli`` parses, these run): solve, fk, plot, bench."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections import Counter
from pathlib import Path
from typing import Any, BinaryIO, TextIO

import numpy as np

from ._batch import solve_batch
from ._orientation import quaternion_of
from ._errors import InputError
from ._actuation import actuation
from ._cluster_cli import connect, solved_on_cluster
from ._io import load_actuation, load_configuration, load_robot
from ._scene import load_scene
from ._model import Robot
from ._output import CLEARANCE_COLUMNS, Extra, dumps, summary_line
from ._path import solve_path
from ._results import BatchResult
from ._stream import OUTPUT_CHUNK, Progress, solved_locally, stream_rows
from ._solver import forward, solve
from ._targets import TargetChunk, ValidatedTargets, validated_targets
from ._cli_common import all_options_unused, every_solution, in_degrees, output, robot_and_start, solution_json, writable
from ._plot_commands import plot
from .cli import EXIT_NOT_CONVERGED, EXIT_OK, UsageError

__all__ = ["COMMANDS", "solve_cmd", "track", "fk", "plot", "workspace_cmd", "view", "bench"]


def solve_cmd(args: argparse.Namespace, out: TextIO) -> int:
    robot, initial = robot_and_start(args)
    options = {"initial": initial, "tol": args.tol, "max_iter": args.max_iter, "method": args.method}
    if args.scene is not None:
        if "-" in (args.robot, args.initial, args.targets) and args.scene == "-":
            raise UsageError("fabrikc solve: only one file can be read from standard input")
        options.update(obstacles=load_scene(args.scene), margin=args.margin)
        if not args.all:
            options["prefer"] = args.prefer
        elif args.prefer != "start":
            raise UsageError("fabrikc solve: --prefer goes with one solution; --all ranks its solutions by --rank")
    elif args.margin != 0.0 or args.prefer != "start":
        raise UsageError("fabrikc solve: --margin and --prefer go with --scene")
    if args.targets is not None:
        all_options_unused(args, "solve")
        if args.scene is not None and args.scheduler is not None:
            raise UsageError("fabrikc solve: --scene with --targets is solved here, not on a cluster (--scheduler)")
        if args.scene is not None and args.prefer != "start" and args.format != "jsonl":
            raise UsageError("fabrikc solve: --prefer with --targets is solved row by row, in JSON Lines (--format jsonl)")
        if args.direction is not None or args.orientation is not None:
            raise UsageError("fabrikc solve: --direction and --orientation go with --target; a CSV carries its own")
        if args.history and args.format != "jsonl":
            raise UsageError("fabrikc solve: --history is written in JSON Lines (--format jsonl)")
        if args.targets == "-" and "-" in (args.robot, args.initial):
            raise UsageError("fabrikc solve: only one file can be read from standard input")
        if args.scheduler is not None and args.history:
            raise UsageError("fabrikc solve: --history comes from the one-target solver, not from a cluster")
        with validated_targets(args.targets) as targets, output(out, args.out) as sink:
            return _solve_file(robot, targets, args.targets, options, args, sink)
    if args.format != "jsonl":
        raise UsageError("fabrikc solve: --format csv goes with --targets (one target prints one JSON object)")
    if args.scheduler is not None:
        raise UsageError("fabrikc solve: --scheduler goes with --targets (one target is solved here)")
    if args.all:
        return _solve_all_cmd(args, robot, options, out)
    all_options_unused(args, "solve")
    result = solve(robot, args.target, args.direction, history=args.history, orientation=args.orientation, **options)
    with output(out, args.out) as sink:
        sink.write(dumps(solution_json(result, args.history, args.degrees)))
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


def _solve_all_cmd(args: argparse.Namespace, robot: Robot, options: dict[str, Any], out: TextIO) -> int:
    """``fabrikc solve --all``: {"count", "continuous", "solutions": [...]} (exit 1 when none)."""
    sols = every_solution(args, robot, options, "solve")
    obj = sols.to_dict()
    if args.degrees:
        obj["solutions"] = [in_degrees(o) for o in obj["solutions"]]
    with output(out, args.out) as sink:
        sink.write(dumps(obj))
    return EXIT_OK if len(sols) else EXIT_NOT_CONVERGED


def _solve_file(robot: Robot, targets: ValidatedTargets, name: str, options: dict[str, Any], args: argparse.Namespace, sink: BinaryIO) -> int:
    if args.history or options.get("prefer", "start") != "start":  # histories and preferences: the one-target solver, row by row
        if targets.rows == 0:
            sys.stderr.write(f"fabrikc: {name}: a header and no rows: nothing to solve\n")
            return EXIT_OK
        converged, reasons = 0, Counter[str]()
        for chunk in targets.chunks(OUTPUT_CHUNK):
            for i in range(chunk.positions.shape[0]):
                d = None if chunk.directions is None else chunk.directions[i]
                q = None if chunk.orientations is None else chunk.orientations[i]
                result = solve(robot, chunk.positions[i], d, history=args.history, orientation=q, **options)
                sink.write(dumps({**solution_json(result, args.history, args.degrees), "row": chunk.first_row + i}))
                converged += result.converged
                reasons.update([result.reason] if result.reason else [])
        sys.stderr.write(summary_line(targets.rows, converged, dict(reasons)) + "\n")
        return EXIT_OK

    if args.scheduler is not None:
        with solved_on_cluster(args.scheduler, robot, targets, options) as solved:
            stream_rows(robot, targets, name, args.format, args.degrees, sink, solved)
        return EXIT_OK

    batch_options = {k: v for k, v in options.items() if k != "prefer"}  # "start" here: the batch's own choice

    def solve_chunk(chunk: TargetChunk) -> tuple[BatchResult, Extra]:
        return solve_batch(robot, chunk.positions, chunk.directions, orientations=chunk.orientations, **batch_options), ()

    columns = CLEARANCE_COLUMNS if "obstacles" in options else ()
    stream_rows(robot, targets, name, args.format, args.degrees, sink, solved_locally(targets, solve_chunk), columns)
    return EXIT_OK


def track(args: argparse.Namespace, out: TextIO) -> int:
    """``fabrikc track``: a path's waypoints in order, each from the previous solution."""
    robot, initial = robot_and_start(args)
    if args.path == "-" and "-" in (args.robot, args.initial):
        raise UsageError("fabrikc track: only one file can be read from standard input")
    options = {"tol": args.tol, "max_iter": args.max_iter, "method": args.method, "max_step": args.max_step}
    names = ["step", "jump"] + (["tendon_step"] if robot.has_tendons else [])
    start: list[Any] = [initial]  # the last converged solution, carried from chunk to chunk

    def solve_chunk(chunk: TargetChunk) -> tuple[BatchResult, Extra]:
        res = solve_path(robot, chunk.positions, chunk.directions, initial=start[0], orientations=chunk.orientations, **options)
        done = np.flatnonzero(res.converged)
        if done.size:
            start[0] = res.configurations[done[-1]]
        extra = [("step", res.step), ("jump", res.jump)]
        return res, extra + ([("tendon_step", res.tendon_step)] if res.tendon_step is not None else [])

    with validated_targets(args.path) as targets, output(out, args.out) as sink:
        stream_rows(robot, targets, args.path, args.format, args.degrees, sink, solved_locally(targets, solve_chunk), names)
    return EXIT_OK


def fk(args: argparse.Namespace, out: TextIO) -> int:
    if (args.config is None) == (args.actuation is None):
        raise UsageError("fabrikc fk: give a configuration file or --actuation FILE.json (one of them)")
    if args.robot == "-" and "-" in (args.config, args.actuation):
        raise UsageError("fabrikc fk: only one file can be read from standard input")
    robot = load_robot(args.robot)
    config = load_configuration(robot, args.config) if args.config is not None else load_actuation(robot, args.actuation)
    frames = forward(robot, config).frames
    tip = frames[-1]
    violations = config.violations()
    obj = {
        "within_limits": not violations,
        "violations": violations,
        "units": robot.units,
        "configuration": config.to_list(),
        "tip": {"position": tip[:3, 3].tolist(), "direction": tip[:3, 2].tolist(), "rotation": tip[:3, :3].tolist(),
                "quaternion": quaternion_of(tip[:3, :3])},
        "frames": [
            {"segment": i, "type": seg.type.value, "position": f[:3, 3].tolist(), "rotation": f[:3, :3].tolist()}
            for i, (seg, f) in enumerate(zip(robot.segments, frames[1:]))
        ],
    }
    if robot.has_tendons:
        obj["actuation"] = actuation(robot, config).per_segment()
    with output(out, None) as sink:
        sink.write(dumps(obj))
    return EXIT_OK


def workspace_cmd(args: argparse.Namespace, out: TextIO) -> int:
    """``fabrikc workspace``: the map, saved as .npz (and drawn with --plot)."""
    from ._workspace import workspace

    if Path(args.out).suffix.lower() != ".npz":
        raise UsageError(f"fabrikc workspace: --out must end in .npz, got {Path(args.out).name!r}")
    writable(args.out)
    if args.plot is not None:
        if Path(args.plot).suffix.lower() not in (".png", ".svg", ".html"):
            raise UsageError(f"fabrikc workspace: --plot must end in .png, .svg or .html, got {Path(args.plot).name!r}")
        writable(args.plot)
    robot = load_robot(args.robot)
    if args.robot == "-" and args.scene == "-":
        raise UsageError("fabrikc workspace: only one file can be read from standard input")
    scene = None if args.scene is None else load_scene(args.scene)
    if scene is None and args.margin != 0.0:
        raise UsageError("fabrikc workspace: --margin goes with --scene")
    bar = Progress(1) if sys.stderr.isatty() else None

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.total = max(total, 1)
            bar.update(done)

    with contextlib.ExitStack() as stack:
        client = stack.enter_context(connect(args.scheduler)) if args.scheduler is not None else None
        wmap = workspace(robot, voxel=args.voxel, directions=args.directions, max_iter=args.max_iter, client=client, progress=progress,
                         scene=scene, margin=args.margin)
    if bar is not None:
        bar.close()
    wmap.save(args.out)
    if args.plot is not None:
        from .plotting import plot_workspace

        plot_workspace(wmap, args.plot)
    obj = {"out": args.out, "plot": args.plot, "shape": list(wmap.shape), "voxel": wmap.voxel, "units": robot.units,
           "reachable_voxels": int(wmap.reachable.sum()), "directions": int(wmap.directions.shape[0]),
           "mean_dexterity": float(wmap.dexterity[wmap.reachable].mean()) if wmap.reachable.any() else 0.0}
    with output(out, None) as sink:
        sink.write(dumps(obj))
    return EXIT_OK


def view(args: argparse.Namespace, out: TextIO) -> int:
    """``fabrikc view``: serve the live view until interrupted."""
    import time

    from . import viewer

    robot = load_robot(args.robot)
    path = None
    if args.path is not None:
        if args.robot == "-" and args.path == "-":
            raise UsageError("fabrikc view: only one file can be read from standard input")
        with validated_targets(args.path) as valid:
            chunk = next(iter(valid.chunks(max(valid.rows, 1))), None)
        if chunk is None:
            raise InputError("a header and no rows: nothing to play", source=args.path)
        path = (chunk.positions, chunk.directions)
    if "-" in (args.robot, args.path) and args.scene == "-":
        raise UsageError("fabrikc view: only one file can be read from standard input")
    scene = None if args.scene is None else load_scene(args.scene)
    try:
        live = viewer.Viewer(robot, host=args.host, port=args.port, path=path, scene=scene, margin=args.margin)
    except OSError as exc:
        raise InputError(f"cannot serve on {args.host}:{args.port}: {exc.strerror or exc}", location="--port") from None
    out.write(f"fabrikc view: {live.url} (Ctrl-C stops)\n")
    out.flush()
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        live.stop()
    return EXIT_OK


def bench(args: argparse.Namespace, out: TextIO) -> int:
    import importlib.util

    script = Path(__file__).resolve().parents[2] / "benchmarks" / "run.py"
    if not script.is_file():
        raise UsageError(f"fabrikc bench: {script} not found: run it from a source checkout (pip install -e .)")
    spec = importlib.util.spec_from_file_location("fabrikc_benchmarks_run", script)
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    argv = (["--quick"] if args.quick else []) + (["--update-checkout"] if args.update_checkout else [])
    for flag, value in (("--out", args.out), ("--only", args.only), ("--report", args.report)):
        if value:
            argv += [flag, value]
    return int(module.main(argv))


#: The command of each name (cli.main runs the one given).
COMMANDS = {"solve": solve_cmd, "track": track, "fk": fk, "plot": plot, "workspace": workspace_cmd, "view": view, "bench": bench}
