"""The self-contained interactive 3D view (.html, plotly.js embedded; the ``plot`` extra)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .._errors import InputError
from .._model import Robot, SegmentType
from .._scene import HalfSpace, Scene
from .._solver import as_configuration
from ._draw import SEGMENT_STYLE, backbone, install_hint

__all__ = ["write_html", "write_path_html", "HTML_SIZE"]

#: The view's size in pixels, which its camera frames the robot for.
HTML_SIZE = (1200, 900)


def write_html(
    robot: Robot,
    configurations: Sequence[Any],
    path: str | os.PathLike[str],
    *,
    targets: Sequence[tuple[npt.ArrayLike, npt.ArrayLike | None]] = (),
    title: str | None = None,
    scene: Scene | None = None,
    margin: float = 0.0,
) -> None:
    """Write a self-contained interactive 3D view (.html, plotly.js embedded) of configurations.

    The view is :data:`HTML_SIZE`; its camera frames every backbone and target, with the
    axes labelled in the robot's units. ``title``: as a picture of the solution says it
    (converged or not, the error), or the robot's name. ``scene``: its obstacles too, red where
    the first configuration's body comes closer than ``margin``, and that body's point of least
    clearance.
    """
    if Path(path).suffix.lower() != ".html":
        raise InputError(f"output must end in .html, got {Path(path).name!r}", location="--out")
    try:
        import plotly.graph_objects as go
    except ImportError:  # pragma: no cover
        raise InputError(f"the .html view needs plotly: {install_hint()}") from None
    fig = go.Figure()
    shown: set[SegmentType] = set()
    points = []
    for cfg in configurations:
        for kind, p in backbone(robot, cfg):
            style = SEGMENT_STYLE[kind]
            fig.add_trace(go.Scatter3d(
                x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", name=kind.value, legendgroup=kind.value,
                showlegend=kind not in shown, line={"color": _plotly_color(style["color"]), "width": 2 * style["linewidth"],
                                                    "dash": "dash" if kind is SegmentType.PRISMATIC else "solid"}))
            shown.add(kind)
            points.append(p)
    for i, (position, d) in enumerate(targets):
        p = np.asarray(position, dtype=float)
        points.append(p[None])
        fig.add_trace(go.Scatter3d(x=[p[0]], y=[p[1]], z=[p[2]], mode="markers", name="target", legendgroup="target",
                                   marker={"color": "crimson", "size": 4}, showlegend=i == 0))
        if d is not None:
            d = np.asarray(d, dtype=float)
            q = p + 0.1 * robot.reach * d / np.linalg.norm(d)
            points.append(q[None])
            fig.add_trace(go.Scatter3d(x=[p[0], q[0]], y=[p[1], q[1]], z=[p[2], q[2]], mode="lines", legendgroup="target",
                                       line={"color": "crimson", "width": 3}, showlegend=False))
    if scene is not None and configurations:
        points += _add_scene(fig, robot, configurations[0], scene.in_units(robot.units), margin)
    fig.update_layout(scene=_scene(np.vstack(points) if points else np.zeros((1, 3)), robot.units), title=title or robot.name or "robot",
                      width=HTML_SIZE[0], height=HTML_SIZE[1], margin={"l": 10, "r": 10, "t": 50, "b": 10})
    fig.write_html(str(path), include_plotlyjs=True, full_html=True)


def _add_scene(fig: Any, robot: Robot, configuration: Any, scene: Scene, margin: float) -> list[np.ndarray]:
    """The obstacles as surfaces and the least-clearance point; returns the points to frame."""
    import plotly.graph_objects as go

    from .._clearance import clearance, point_at
    from ._obstacles import obstacle_colours, surfaces

    cfg = as_configuration(robot, configuration)
    framed = []
    for j, (ob, colour) in enumerate(zip(scene.obstacles, obstacle_colours(robot, cfg, scene, margin))):
        for x, y, z in surfaces(ob, 2.0 * robot.reach):
            fig.add_trace(go.Surface(x=x, y=y, z=z, opacity=0.35, showscale=False, colorscale=[[0, colour], [1, colour]],
                                     name=f"obstacle {j} ({ob.type})", showlegend=False, hoverinfo="name"))
            if not isinstance(ob, HalfSpace):  # a plane has no extent to frame
                framed.append(np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1))
    least = clearance(robot, cfg, scene)
    if least.segment is not None and least.s is not None:
        q = point_at(cfg, least.segment, least.s)
        fig.add_trace(go.Scatter3d(x=[q[0]], y=[q[1]], z=[q[2]], mode="markers", marker={"color": "black", "size": 5, "symbol": "x"},
                                   name=f"least clearance {least.distance:.3g} {robot.units}"))
    return framed


def _scene(points: np.ndarray, units: str) -> dict[str, Any]:
    """Equal axes around the points (a cube, 10 % to spare) and a camera that sees all of it."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    center = 0.5 * (lo + hi)
    half = 0.55 * max(float((hi - lo).max()), 1e-9)
    axis = {"x": 0, "y": 1, "z": 2}
    scene: dict[str, Any] = {f"{a}axis": {"title": f"{a} ({units})", "range": [center[i] - half, center[i] + half]} for a, i in axis.items()}
    scene.update(aspectmode="cube", camera={"eye": {"x": 1.6, "y": 1.6, "z": 1.0}, "center": {"x": 0, "y": 0, "z": 0}})
    return scene


def _plotly_color(name: str) -> str:
    from matplotlib.colors import to_hex

    return to_hex(name)




def write_path_html(result: Any, positions: npt.ArrayLike, path: str | os.PathLike[str], *, max_frames: int = 200) -> int:
    """Write a self-contained .html that plays a path (a :class:`~fabrikc.PathResult`): the
    robot at each shown waypoint (a slider and a play button), the waypoints as a line.
    Returns the number of frames (at most ``max_frames``, spread over the path)."""
    if Path(path).suffix.lower() != ".html":
        raise InputError(f"output must end in .html, got {Path(path).name!r}", location="--out")
    try:
        import plotly.graph_objects as go
    except ImportError:  # pragma: no cover
        raise InputError(f"the .html view needs plotly: {install_hint()}") from None
    robot = result.robot
    P = np.asarray(positions, dtype=float)
    count = len(result)
    shown = np.arange(count) if count <= max_frames else np.unique(np.linspace(0, count - 1, max_frames).round().astype(np.int64))

    def robot_trace(i: int) -> Any:
        pts = np.vstack([q for _, q in backbone(robot, result.configuration(int(i)))])
        return go.Scatter3d(x=pts[:, 0], y=pts[:, 1], z=pts[:, 2], mode="lines", name="robot", line={"color": "#1f77b4", "width": 8})

    line = go.Scatter3d(x=P[:, 0], y=P[:, 1], z=P[:, 2], mode="lines", name="path", line={"color": "crimson", "width": 3})
    frames = [go.Frame(data=[robot_trace(i)], traces=[1], name=str(int(i))) for i in shown]
    fig = go.Figure(data=[line, robot_trace(int(shown[0]))], frames=frames)
    allp = np.vstack([P] + [q for i in shown for _, q in backbone(robot, result.configuration(int(i)))])
    steps = [{"args": [[str(int(i))], {"frame": {"duration": 0, "redraw": True}, "mode": "immediate"}], "label": str(int(i) + 1), "method": "animate"}
             for i in shown]
    play = {"type": "buttons", "showactive": False, "x": 0.05, "y": 0.05,
            "buttons": [{"label": "play", "method": "animate", "args": [None, {"frame": {"duration": 40, "redraw": True}, "fromcurrent": True}]}]}
    title = f"{robot.name or 'robot'}: {int(result.converged.sum())}/{count} waypoints solved, {int(result.jump.sum())} jumps"
    fig.update_layout(scene=_scene(allp, robot.units), title=title, width=HTML_SIZE[0], height=HTML_SIZE[1],
                      margin={"l": 10, "r": 10, "t": 50, "b": 10}, updatemenus=[play],
                      sliders=[{"steps": steps, "currentvalue": {"prefix": "waypoint "}}])
    fig.write_html(str(path), include_plotlyjs=True, full_html=True, auto_play=False)
    return len(shown)
