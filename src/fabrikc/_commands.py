"""The commands of ``fabrikc`` (``cli`` parses, these run): solve, fk, plot, bench."""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO, TextIO

import numpy as np

from ._batch import solve_batch
from ._errors import InputError
from ._actuation import actuation
from ._cluster_cli import connect, solved_on_cluster
from ._io import load_actuation, load_configuration, load_robot
from ._scene import load_scene
from ._model import Robot
from ._output import Extra, dumps, summary_line
from ._path import solve_path
from ._results import BatchResult
from ._stream import OUTPUT_CHUNK, Progress, solved_locally, stream_rows
from ._solver import forward, solve
from ._targets import TargetChunk, ValidatedTargets, validated_targets
from .cli import EXIT_NOT_CONVERGED, EXIT_OK, UsageError

__all__ = ["COMMANDS", "solve_cmd", "track", "fk", "plot", "workspace_cmd", "view", "bench"]


@contextmanager
def _output(out: TextIO, path: str | None) -> Iterator[BinaryIO]:
    """Where the output goes, as bytes: standard output, or the file ``--out`` names."""
    if path is None:
        out.flush()
        yield out.buffer if hasattr(out, "buffer") else _TextBytes(out)  # type: ignore[misc]
        return
    try:
        handle = open(path, "wb")
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", source=path, location="--out") from None
    with handle:
        yield handle


class _TextBytes:
    """Bytes written to a text stream (a stand-in standard output without a buffer)."""

    def __init__(self, text: TextIO) -> None:
        self.text = text

    def write(self, data: bytes) -> int:
        return self.text.write(data.decode())

    def flush(self) -> None:
        self.text.flush()


def _robot_and_start(args: argparse.Namespace) -> tuple[Robot, Any]:
    if args.robot == "-" and getattr(args, "initial", None) == "-":
        raise UsageError(f"fabrikc {args.command}: only one file can be read from standard input")
    robot = load_robot(args.robot)
    initial = load_configuration(robot, args.initial) if getattr(args, "initial", None) else None
    return robot, initial


def _in_degrees(obj: dict[str, Any]) -> dict[str, Any]:
    """A solution object with its angles in degrees (``--degrees``)."""
    obj["angle_units"] = "deg"
    if obj.get("direction_error") is not None:
        obj["direction_error"] = math.degrees(obj["direction_error"])
    for item in obj["configuration"]:
        if "theta" in item:
            item["theta"] = math.degrees(item["theta"])
            item["delta"] = math.degrees(item["delta"])
    return obj


def _solution(result: Any, history: bool, degrees: bool) -> dict[str, Any]:
    obj: dict[str, Any] = result.to_dict()
    if history and result.history is not None:
        obj["history"] = result.history.tolist()
    return _in_degrees(obj) if degrees else obj


def solve_cmd(args: argparse.Namespace, out: TextIO) -> int:
    robot, initial = _robot_and_start(args)
    options = {"initial": initial, "tol": args.tol, "max_iter": args.max_iter, "method": args.method}
    if args.scene is not None:
        if "-" in (args.robot, args.initial, args.targets) and args.scene == "-":
            raise UsageError("fabrikc solve: only one file can be read from standard input")
        options.update(obstacles=load_scene(args.scene), margin=args.margin)
    elif args.margin != 0.0:
        raise UsageError("fabrikc solve: --margin goes with --scene")
    if args.targets is not None:
        if args.scene is not None and (args.format != "jsonl" or args.scheduler is not None):
            raise UsageError("fabrikc solve: --scene with --targets is solved here, row by row, in JSON Lines (--format jsonl)")
        if args.direction is not None:
            raise UsageError("fabrikc solve: --direction goes with --target; a CSV carries its own directions")
        if args.history and args.format != "jsonl":
            raise UsageError("fabrikc solve: --history is written in JSON Lines (--format jsonl)")
        if args.targets == "-" and "-" in (args.robot, args.initial):
            raise UsageError("fabrikc solve: only one file can be read from standard input")
        if args.scheduler is not None and args.history:
            raise UsageError("fabrikc solve: --history comes from the one-target solver, not from a cluster")
        with validated_targets(args.targets) as targets, _output(out, args.out) as sink:
            return _solve_file(robot, targets, args.targets, options, args, sink)
    if args.format != "jsonl":
        raise UsageError("fabrikc solve: --format csv goes with --targets (one target prints one JSON object)")
    if args.scheduler is not None:
        raise UsageError("fabrikc solve: --scheduler goes with --targets (one target is solved here)")
    result = solve(robot, args.target, args.direction, history=args.history, **options)
    with _output(out, args.out) as sink:
        sink.write(dumps(_solution(result, args.history, args.degrees)))
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


def _solve_file(robot: Robot, targets: ValidatedTargets, name: str, options: dict[str, Any], args: argparse.Namespace, sink: BinaryIO) -> int:
    if args.history or "obstacles" in options:  # histories and obstacles: the one-target solver, row by row
        if targets.rows == 0:
            sys.stderr.write(f"fabrikc: {name}: a header and no rows: nothing to solve\n")
            return EXIT_OK
        converged, reasons = 0, Counter[str]()
        for chunk in targets.chunks(OUTPUT_CHUNK):
            for i in range(chunk.positions.shape[0]):
                d = None if chunk.directions is None else chunk.directions[i]
                result = solve(robot, chunk.positions[i], d, history=args.history, **options)
                sink.write(dumps({**_solution(result, args.history, args.degrees), "row": chunk.first_row + i}))
                converged += result.converged
                reasons.update([result.reason] if result.reason else [])
        sys.stderr.write(summary_line(targets.rows, converged, dict(reasons)) + "\n")
        return EXIT_OK

    if args.scheduler is not None:
        with solved_on_cluster(args.scheduler, robot, targets, options) as solved:
            stream_rows(robot, targets, name, args.format, args.degrees, sink, solved)
        return EXIT_OK

    def solve_chunk(chunk: TargetChunk) -> tuple[BatchResult, Extra]:
        return solve_batch(robot, chunk.positions, chunk.directions, **options), ()

    stream_rows(robot, targets, name, args.format, args.degrees, sink, solved_locally(targets, solve_chunk))
    return EXIT_OK


def track(args: argparse.Namespace, out: TextIO) -> int:
    """``fabrikc track``: a path's waypoints in order, each from the previous solution."""
    robot, initial = _robot_and_start(args)
    if args.path == "-" and "-" in (args.robot, args.initial):
        raise UsageError("fabrikc track: only one file can be read from standard input")
    options = {"tol": args.tol, "max_iter": args.max_iter, "method": args.method, "max_step": args.max_step}
    names = ["step", "jump"] + (["tendon_step"] if robot.has_tendons else [])
    start: list[Any] = [initial]  # the last converged solution, carried from chunk to chunk

    def solve_chunk(chunk: TargetChunk) -> tuple[BatchResult, Extra]:
        res = solve_path(robot, chunk.positions, chunk.directions, initial=start[0], **options)
        done = np.flatnonzero(res.converged)
        if done.size:
            start[0] = res.configurations[done[-1]]
        extra = [("step", res.step), ("jump", res.jump)]
        return res, extra + ([("tendon_step", res.tendon_step)] if res.tendon_step is not None else [])

    with validated_targets(args.path) as targets, _output(out, args.out) as sink:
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
        "tip": {"position": tip[:3, 3].tolist(), "direction": tip[:3, 2].tolist(), "rotation": tip[:3, :3].tolist()},
        "frames": [
            {"segment": i, "type": seg.type.value, "position": f[:3, 3].tolist(), "rotation": f[:3, :3].tolist()}
            for i, (seg, f) in enumerate(zip(robot.segments, frames[1:]))
        ],
    }
    if robot.has_tendons:
        obj["actuation"] = actuation(robot, config).per_segment()
    with _output(out, None) as sink:
        sink.write(dumps(obj))
    return EXIT_OK


def _writable(path: str) -> None:
    folder = Path(path).resolve().parent
    if not folder.is_dir():
        raise InputError(f"no such folder: {folder}", source=path, location="--out")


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
    _writable(args.out)
    result = solve(robot, args.target, args.direction, obstacles=scene, margin=args.margin, **options)
    if ext == ".html":
        plotting.write_html(robot, [result.configuration], args.out, targets=[(args.target, args.direction)],
                            title=plotting.result_title(robot, result), scene=scene, margin=args.margin)
    else:
        plotting.plot_among(robot, result, args.target, args.direction, scene, args.out, margin=args.margin)
    obj = {**result.to_dict(), "out": args.out}
    with _output(out, None) as sink:
        sink.write(dumps(obj))
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


def plot(args: argparse.Namespace, out: TextIO) -> int:
    from . import plotting
    from ._trace import trace

    robot, initial = _robot_and_start(args)
    ext = Path(args.out).suffix.lower()
    options = {"initial": initial, "tol": args.tol, "max_iter": args.max_iter, "method": args.method}
    if args.path is not None:
        return _plot_path(args, robot, initial, ext, out)
    if args.scene is not None:
        return _plot_among(args, robot, options, ext, out)
    if args.targets is not None:
        if args.direction is not None:
            raise UsageError("fabrikc plot: --direction goes with --target; a CSV carries its own directions")
        if ext not in (".png", ".svg", ".html"):
            raise UsageError(f"fabrikc plot: --targets draws .png, .svg or .html, got {Path(args.out).name!r}")
        _writable(args.out)
        results, targets = [], []
        with validated_targets(args.targets) as valid:
            for chunk in valid.chunks():
                for i in range(chunk.positions.shape[0]):
                    d = None if chunk.directions is None else chunk.directions[i]
                    results.append(solve(robot, chunk.positions[i], d, **options))
                    targets.append((chunk.positions[i], d))
        plotting.plot_many(robot, results, targets, args.out)
        obj: dict[str, Any] = {"out": args.out, "targets": len(results), "converged": sum(r.converged for r in results), "units": robot.units}
    else:
        if ext not in (".png", ".svg", ".gif", ".html"):
            raise UsageError(f"fabrikc plot: --out must end in .png, .svg, .gif or .html, got {Path(args.out).name!r}")
        _writable(args.out)
        rec = trace(robot, args.target, args.direction, **options)
        if ext == ".gif":
            plotting.animate_phases(rec, args.out)
        elif ext == ".html":
            plotting.write_html(robot, [rec.result.configuration], args.out, targets=[(rec.target_position, rec.target_direction)],
                                title=plotting.result_title(robot, rec.result))
        else:
            plotting.plot_solution(rec, args.out)
        obj = {**rec.result.to_dict(), "out": args.out}
    with _output(out, None) as sink:
        sink.write(dumps(obj))
    return EXIT_OK if args.targets is not None or obj["converged"] else EXIT_NOT_CONVERGED


def _plot_path(args: argparse.Namespace, robot: Robot, initial: Any, ext: str, out: TextIO) -> int:
    """``plot --path``: the path followed waypoint by waypoint, played as a .gif or an .html."""
    from . import plotting

    if args.direction is not None:
        raise UsageError("fabrikc plot: --direction goes with --target; a path CSV carries its own directions")
    if ext not in (".gif", ".html"):
        raise UsageError(f"fabrikc plot: --path plays a .gif or an .html, got {Path(args.out).name!r}")
    _writable(args.out)
    with validated_targets(args.path) as valid:
        chunks = list(valid.chunks(max(valid.rows, 1)))
    if not chunks:
        raise InputError("a header and no rows: nothing to play", source=args.path)
    chunk = chunks[0]
    res = solve_path(robot, chunk.positions, chunk.directions, initial=initial, tol=args.tol, max_iter=args.max_iter, method=args.method)
    if ext == ".gif":
        plotting.animate_path(res, chunk.positions, args.out)
    else:
        plotting.write_path_html(res, chunk.positions, args.out)
    obj = {"out": args.out, "waypoints": len(res), "converged": int(res.converged.sum()), "jumps": int(res.jump.sum()), "units": robot.units}
    with _output(out, None) as sink:
        sink.write(dumps(obj))
    return EXIT_OK


def workspace_cmd(args: argparse.Namespace, out: TextIO) -> int:
    """``fabrikc workspace``: the map, saved as .npz (and drawn with --plot)."""
    from ._workspace import workspace

    if Path(args.out).suffix.lower() != ".npz":
        raise UsageError(f"fabrikc workspace: --out must end in .npz, got {Path(args.out).name!r}")
    _writable(args.out)
    if args.plot is not None:
        if Path(args.plot).suffix.lower() not in (".png", ".svg", ".html"):
            raise UsageError(f"fabrikc workspace: --plot must end in .png, .svg or .html, got {Path(args.plot).name!r}")
        _writable(args.plot)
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
    with _output(out, None) as sink:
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
