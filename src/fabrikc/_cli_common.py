"""What the commands of ``fabrikc`` share: where their output goes, the robot and start they
read, angles in degrees, and the options of ``--all``."""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO, TextIO

from ._errors import InputError
from ._io import load_configuration, load_robot
from ._model import Robot
from .cli import UsageError

__all__ = ["output", "TextBytes", "robot_and_start", "in_degrees", "solution_json", "all_options_unused", "every_solution", "writable"]


@contextmanager
def output(out: TextIO, path: str | None) -> Iterator[BinaryIO]:
    """Where the output goes, as bytes: standard output, or the file ``--out`` names."""
    if path is None:
        out.flush()
        yield out.buffer if hasattr(out, "buffer") else TextBytes(out)  # type: ignore[misc]
        return
    try:
        handle = open(path, "wb")
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", source=path, location="--out") from None
    with handle:
        yield handle


class TextBytes:
    """Bytes written to a text stream (a stand-in standard output without a buffer)."""

    def __init__(self, text: TextIO) -> None:
        self.text = text

    def write(self, data: bytes) -> int:
        return self.text.write(data.decode())

    def flush(self) -> None:
        self.text.flush()


def robot_and_start(args: argparse.Namespace) -> tuple[Robot, Any]:
    if args.robot == "-" and getattr(args, "initial", None) == "-":
        raise UsageError(f"fabrikc {args.command}: only one file can be read from standard input")
    robot = load_robot(args.robot)
    initial = load_configuration(robot, args.initial) if getattr(args, "initial", None) else None
    return robot, initial


def in_degrees(obj: dict[str, Any]) -> dict[str, Any]:
    """A solution object with its angles in degrees (``--degrees``)."""
    obj["angle_units"] = "deg"
    for key in ("direction_error", "orientation_error"):
        if obj.get(key) is not None:
            obj[key] = math.degrees(obj[key])
    for item in obj["configuration"]:
        if "theta" in item:
            item["theta"] = math.degrees(item["theta"])
            item["delta"] = math.degrees(item["delta"])
    return obj


def solution_json(result: Any, history: bool, degrees: bool) -> dict[str, Any]:
    obj: dict[str, Any] = result.to_dict()
    if history and result.history is not None:
        obj["history"] = result.history.tolist()
    return in_degrees(obj) if degrees else obj


def all_options_unused(args: argparse.Namespace, command: str) -> None:
    """--max-solutions and --rank mean something only with --all (and --all only with --target)."""
    if args.all:
        raise UsageError(f"fabrikc {command}: --all goes with --target (every solution of one target)")
    if args.max_solutions != 32 or args.rank != "start":
        raise UsageError(f"fabrikc {command}: --max-solutions and --rank go with --all")


def every_solution(args: argparse.Namespace, robot: Robot, options: dict[str, Any], command: str) -> Any:
    """The SolutionSet of ``--all`` (one target, no obstacles, method fabrikc)."""
    from ._solve_all import solve_all

    if args.method != "fabrikc" or (command == "solve" and args.history):
        raise UsageError(f"fabrikc {command}: --all solves with method fabrikc, without --history")
    among = {"obstacles": options["obstacles"], "margin": options["margin"]} if "obstacles" in options else {}
    return solve_all(robot, args.target, args.direction, orientation=args.orientation, max_solutions=args.max_solutions,
                     rank=args.rank, initial=options["initial"], tol=options["tol"], **among)


def writable(path: str) -> None:
    folder = Path(path).resolve().parent
    if not folder.is_dir():
        raise InputError(f"no such folder: {folder}", source=path, location="--out")
