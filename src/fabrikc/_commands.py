"""The commands of ``fabrikc`` (``cli`` parses, these run): solve, fk, plot, bench."""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO, TextIO

from ._batch import solve_batch
from ._errors import InputError
from ._io import load_configuration, load_robot
from ._model import Robot
from ._output import csv_chunk, csv_header, dumps, jsonl_chunk, summary_line
from ._solver import forward, solve
from ._targets import ValidatedTargets, validated_targets
from .cli import EXIT_NOT_CONVERGED, EXIT_OK, UsageError

__all__ = ["COMMANDS", "solve_cmd", "fk", "plot", "bench"]

#: Rows solved and written at a time with --targets (bounded memory, batches big enough).
OUTPUT_CHUNK = 16384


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
    if args.targets is not None:
        if args.direction is not None:
            raise UsageError("fabrikc solve: --direction goes with --target; a CSV carries its own directions")
        if args.history and args.format != "jsonl":
            raise UsageError("fabrikc solve: --history is written in JSON Lines (--format jsonl)")
        if args.targets == "-" and "-" in (args.robot, args.initial):
            raise UsageError("fabrikc solve: only one file can be read from standard input")
        with validated_targets(args.targets) as targets, _output(out, args.out) as sink:
            return _solve_file(robot, targets, args.targets, options, args, sink)
    if args.format != "jsonl":
        raise UsageError("fabrikc solve: --format csv goes with --targets (one target prints one JSON object)")
    result = solve(robot, args.target, args.direction, history=args.history, **options)
    with _output(out, args.out) as sink:
        sink.write(dumps(_solution(result, args.history, args.degrees)))
    return EXIT_OK if result.converged else EXIT_NOT_CONVERGED


def _solve_file(robot: Robot, targets: ValidatedTargets, name: str, options: dict[str, Any], args: argparse.Namespace, sink: BinaryIO) -> int:
    total = targets.rows  # every row checked before anything is written
    if total == 0:
        sys.stderr.write(f"fabrikc: {name}: a header and no rows: nothing to solve\n")
        return EXIT_OK
    progress = _Progress(total) if sys.stderr.isatty() else None
    converged = 0
    reasons: Counter[str] = Counter()
    if args.format == "csv":
        sink.write(csv_header(robot, args.degrees))
    for chunk in targets.chunks(OUTPUT_CHUNK):
        if args.history:  # histories come from the one-target solver
            for i in range(chunk.positions.shape[0]):
                d = None if chunk.directions is None else chunk.directions[i]
                result = solve(robot, chunk.positions[i], d, history=True, **options)
                sink.write(dumps({**_solution(result, True, args.degrees), "row": chunk.first_row + i}))
                converged += result.converged
                reasons.update([result.reason] if result.reason else [])
        else:
            batch = solve_batch(robot, chunk.positions, chunk.directions, **options)
            write = csv_chunk if args.format == "csv" else jsonl_chunk
            sink.write(write(batch, chunk.first_row, args.degrees))
            converged += int(batch.converged.sum())
            reasons.update(batch.reason_counts())
        if progress is not None:
            progress.update(chunk.first_row + chunk.positions.shape[0] - 1)
    if progress is not None:
        progress.close()
    sys.stderr.write(summary_line(total, converged, dict(reasons)) + "\n")
    return EXIT_OK


class _Progress:
    """A one-line progress bar on stderr (only when stderr is a terminal)."""

    def __init__(self, total: int) -> None:
        self.total = max(total, 1)

    def update(self, done: int) -> None:
        bar = "#" * int(30 * done / self.total)
        sys.stderr.write(f"\rfabrikc: [{bar:<30}] {done}/{self.total} targets")
        sys.stderr.flush()

    def close(self) -> None:
        sys.stderr.write("\n")


def fk(args: argparse.Namespace, out: TextIO) -> int:
    if args.robot == "-" and args.config == "-":
        raise UsageError("fabrikc fk: only one file can be read from standard input")
    robot = load_robot(args.robot)
    config = load_configuration(robot, args.config)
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
    with _output(out, None) as sink:
        sink.write(dumps(obj))
    return EXIT_OK


def _writable(path: str) -> None:
    folder = Path(path).resolve().parent
    if not folder.is_dir():
        raise InputError(f"no such folder: {folder}", source=path, location="--out")


def plot(args: argparse.Namespace, out: TextIO) -> int:
    from . import plotting
    from ._trace import trace

    robot, initial = _robot_and_start(args)
    ext = Path(args.out).suffix.lower()
    options = {"initial": initial, "tol": args.tol, "max_iter": args.max_iter, "method": args.method}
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
COMMANDS = {"solve": solve_cmd, "fk": fk, "plot": plot, "bench": bench}
