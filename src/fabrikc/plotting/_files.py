"""Picture files: a solution beside its convergence (.png/.svg), the reaching phases (.gif),
and many solutions overlaid (.png/.svg/.html). Drawn with matplotlib's object API on
figures of their own (no pyplot, no global state), so they work headless."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .._errors import InputError
from .._model import Robot, SegmentType
from .._results import SolveResult
from .._trace import Trace
from ._draw import SEGMENT_STYLE, backbone, draw_chain, draw_history, draw_robot, draw_target, equal_axes, mpl, result_title
from ._html import write_html

__all__ = ["plot_solution", "animate_phases", "animate_path", "plot_many", "check_ext", "frame_indices"]


def _figure(width: float, height: float) -> Any:
    Figure, Canvas = mpl()
    fig = Figure(figsize=(width, height), dpi=100)
    Canvas(fig)
    return fig


def check_ext(path: str | os.PathLike[str], allowed: tuple[str, ...]) -> str:
    ext = Path(path).suffix.lower()
    if ext not in allowed:
        raise InputError(f"output must end in {', '.join(allowed)}, got {Path(path).name!r}", location="--out")
    return ext


def plot_solution(trace: Trace, path: str | os.PathLike[str]) -> None:
    """Write a .png or .svg: the solved shape in 3D beside its convergence (Fig. 5)."""
    check_ext(path, (".png", ".svg"))
    robot = trace.robot
    fig = _figure(13.0, 8.0)
    grid = fig.add_gridspec(4, 2, width_ratios=(1.25, 1.0))
    ax3 = fig.add_subplot(grid[:, 0], projection="3d")
    start = trace.configurations()[0] if trace.snapshots else robot.straight()
    draw_robot(ax3, robot, start, frames=False, virtual=True, alpha=0.25, label="start")
    pts = draw_robot(ax3, robot, trace.result.configuration, label="solution")
    draw_target(ax3, trace.target_position, trace.target_direction, length=0.12 * robot.reach)
    allp = np.vstack([p for _, p in pts] + [p for _, p in backbone(robot, start)] + [trace.target_position[None]])
    equal_axes(ax3, allp, robot.units)
    handles = _legend(robot, virtual=True, extra=[("start (faint)", {"color": "gray", "alpha": 0.3, "linewidth": 3})])
    ax3.set_title(result_title(robot, trace.result), fontsize=9)
    ax3.legend(handles=handles, fontsize=7, loc="upper left")
    axes = [fig.add_subplot(grid[r, 1]) for r in range(4)]
    draw_history(axes, trace)
    fig.tight_layout()
    fig.savefig(path)


def animate_phases(trace: Trace, path: str | os.PathLike[str], *, fps: float = 3.0) -> int:
    """Write a .gif of the forward and backward reaching phases, phase by phase (Fig. 3).

    Returns the number of frames (start, every phase, and the returned solution).
    """
    check_ext(path, (".gif",))
    from matplotlib.animation import FuncAnimation, PillowWriter

    robot = trace.robot
    fig = _figure(7.0, 7.0)
    ax = fig.add_subplot(projection="3d")
    snaps = list(trace.snapshots)
    allp = np.vstack([s.points() for s in snaps if len(s.points())] + [trace.target_position[None]]
                     + [p for _, p in backbone(robot, trace.result.configuration)])
    n_frames = len(snaps) + 1

    def frame(i: int) -> None:
        ax.cla()
        draw_target(ax, trace.target_position, trace.target_direction, length=0.12 * robot.reach)
        if i < len(snaps):
            s = snaps[i]
            draw_chain(ax, s)
            title = "start" if s.phase == "start" else f"iteration {s.iteration}: after the {s.phase} phase"
        else:
            draw_robot(ax, robot, trace.result.configuration, frames=False)
            title = f"returned solution (error {trace.result.position_error:.2g} {robot.units})"
        equal_axes(ax, allp, robot.units)
        ax.set_title(title, fontsize=10)

    anim = FuncAnimation(fig, frame, frames=n_frames, interval=1000.0 / fps)
    anim.save(str(path), writer=PillowWriter(fps=fps))  # type: ignore[arg-type]  # a float rate works
    return n_frames


def frame_indices(count: int, max_frames: int) -> np.ndarray:
    """At most ``max_frames`` indices spread evenly over ``count`` waypoints, the last included."""
    if count <= max_frames:
        return np.arange(count)
    return np.unique(np.linspace(0, count - 1, max_frames).round().astype(np.int64))


def animate_path(result: Any, positions: npt.ArrayLike, path: str | os.PathLike[str], *, max_frames: int = 60, fps: float = 10.0) -> int:
    """Write a .gif of a path followed waypoint by waypoint (a :class:`~fabrikc.PathResult`):
    the robot at each shown waypoint, the waypoints as a line, the ones passed in colour.
    Returns the number of frames (at most ``max_frames``, spread over the path)."""
    check_ext(path, (".gif",))
    from matplotlib.animation import FuncAnimation, PillowWriter

    robot = result.robot
    P = np.asarray(positions, dtype=float)
    fig = _figure(7.0, 7.0)
    ax = fig.add_subplot(projection="3d")
    shown = frame_indices(len(result), max_frames)
    allp = np.vstack([P] + [q for i in shown for _, q in backbone(robot, result.configuration(int(i)))])

    def frame(k: int) -> None:
        i = int(shown[k])
        ax.cla()
        ax.plot(P[:, 0], P[:, 1], P[:, 2], color="0.7", linewidth=1)
        ax.plot(P[: i + 1, 0], P[: i + 1, 1], P[: i + 1, 2], color="crimson", linewidth=1.5)
        draw_robot(ax, robot, result.configuration(i), frames=False, alpha=1.0 if result.converged[i] else 0.3)
        equal_axes(ax, allp, robot.units)
        state = "jump" if result.jump[i] else ("converged" if result.converged[i] else result.reason(i))
        ax.set_title(f"waypoint {i + 1}/{len(result)}: {state}, error {result.position_error[i]:.2g} {robot.units}", fontsize=10)

    anim = FuncAnimation(fig, frame, frames=len(shown), interval=1000.0 / fps)
    anim.save(str(path), writer=PillowWriter(fps=fps))  # type: ignore[arg-type]  # a float rate works
    return len(shown)


def plot_many(
    robot: Robot,
    results: Sequence[SolveResult],
    targets: Sequence[tuple[npt.ArrayLike, npt.ArrayLike | None]],
    path: str | os.PathLike[str],
    title: str | None = None,
) -> Any:
    """Write a .png/.svg of many solutions overlaid with their targets (as the paper's Fig. 6b),
    or the .html view of them; returns the matplotlib Figure (None for .html). ``title``:
    default "NAME: k/N targets solved"."""
    ext = check_ext(path, (".png", ".svg", ".html"))
    solved = sum(r.converged for r in results)
    title = title if title is not None else f"{robot.name or 'robot'}: {solved}/{len(results)} targets solved"
    if ext == ".html":
        write_html(robot, [r.configuration for r in results], path, targets=targets, title=title)
        return None
    fig = _figure(9.0, 8.0)
    ax = fig.add_subplot(projection="3d")
    allp: list[np.ndarray] = []
    for res, (p, d) in zip(results, targets):
        pts = draw_robot(ax, robot, res.configuration, frames=False, virtual=False, alpha=0.6 if res.converged else 0.2)
        allp.extend(q for _, q in pts)
        draw_target(ax, p, d, length=0.06 * robot.reach, size=30.0)
        allp.append(np.asarray(p, dtype=float)[None])
    if allp:
        equal_axes(ax, np.vstack(allp), robot.units)
    ax.set_title(title, fontsize=10)
    ax.legend(handles=_legend(robot, virtual=False, extra=[("solution (faint: not converged)", {"color": "tab:blue", "alpha": 0.6, "linewidth": 3})]),
              fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    return fig


def _legend(robot: Robot, *, virtual: bool, extra: Sequence[tuple[str, dict[str, Any]]] = ()) -> list[Any]:
    """Legend handles: the segment types the robot has, the target, and ``extra`` (label, line style)."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], label=kind.value, **SEGMENT_STYLE[kind]) for kind in SegmentType if any(s.type is kind for s in robot.segments)]
    if virtual:
        handles.append(Line2D([], [], color="black", linestyle="--", linewidth=0.8, marker="o", markersize=3, label="virtual links / joints"))
    handles.append(Line2D([], [], color="crimson", marker="*", linestyle="", markersize=10, label="target"))
    return handles + [Line2D([], [], label=label, **style) for label, style in extra]
