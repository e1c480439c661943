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
from ._draw import SEGMENT_STYLE, backbone, install_hint

__all__ = ["write_html", "HTML_SIZE"]

#: The view's size in pixels, which its camera frames the robot for.
HTML_SIZE = (1200, 900)


def write_html(
    robot: Robot,
    configurations: Sequence[Any],
    path: str | os.PathLike[str],
    *,
    targets: Sequence[tuple[npt.ArrayLike, npt.ArrayLike | None]] = (),
    title: str | None = None,
) -> None:
    """Write a self-contained interactive 3D view (.html, plotly.js embedded) of configurations.

    The view is :data:`HTML_SIZE`; its camera frames every backbone and target, with the
    axes labelled in the robot's units. ``title``: as a picture of the solution says it
    (converged or not, the error), or the robot's name.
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
    fig.update_layout(scene=_scene(np.vstack(points) if points else np.zeros((1, 3)), robot.units), title=title or robot.name or "robot",
                      width=HTML_SIZE[0], height=HTML_SIZE[1], margin={"l": 10, "r": 10, "t": 50, "b": 10})
    fig.write_html(str(path), include_plotlyjs=True, full_html=True)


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


