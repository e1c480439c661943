"""Drawing on a given matplotlib axis: robots, targets, the joint chain, convergence.

The 3D geometry is the forward kinematics geometry: every backbone point is a frame
of eqs. (1)–(2).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .._errors import InputError
from .._model import Configuration, Robot, SegmentType
from .._results import SolveResult
from .._solver import as_configuration, forward
from .._trace import Trace

__all__ = ["SEGMENT_STYLE", "backbone", "virtual_chain", "draw_robot", "draw_target", "draw_history", "draw_chain", "result_title", "install_hint", "mpl", "equal_axes"]

#: Line style per segment type: continuum arcs, rigid links and prismatic feeds look different.
SEGMENT_STYLE: dict[SegmentType, dict[str, Any]] = {
    SegmentType.CONTINUUM: {"color": "tab:blue", "linewidth": 3.0, "linestyle": "-"},
    SegmentType.RIGID: {"color": "dimgray", "linewidth": 4.5, "linestyle": "-"},
    SegmentType.PRISMATIC: {"color": "tab:orange", "linewidth": 5.0, "linestyle": (0, (2, 1))},
}


def install_hint() -> str:
    """How to install the plot extra: from this checkout if fabrikc runs from one, else from PyPI."""
    root = Path(__file__).resolve().parents[3]
    if (root / "pyproject.toml").is_file() and (root / "src" / "fabrikc").is_dir():
        return f"{sys.executable} -m pip install -e '{root}[plot]'"
    return "pip install 'fabrikc[plot]'"


def mpl() -> tuple[Any, Any]:
    """matplotlib's Figure and its Agg canvas (an error naming the install command without them)."""
    try:
        import matplotlib  # noqa: F401
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3d projection)
    except ImportError:  # pragma: no cover - depends on the environment
        raise InputError(f"plotting needs matplotlib: {install_hint()}") from None
    return Figure, FigureCanvasAgg


def result_title(robot: Robot, result: SolveResult) -> str:
    """The title of a solution's picture: converged or not, the error, the iterations."""
    state = "converged" if result.converged else f"NOT converged ({result.reason})"
    return f"{robot.name or 'robot'}: {state}, error {result.position_error:.2g} {robot.units}, {result.iterations} iterations ({result.method})"


#: The solver never bends a segment beyond 179°; the virtual links are drawn at that bend.
_LINK_CAP = np.radians(179.0)


def _arc_local(theta: float, delta: float, length: float, s: np.ndarray) -> np.ndarray:
    """Points of a continuum segment's arc at the fractions s (k,) of its length, in its base
    frame: eq. (1) for the partial arc (sθ, δ, sL), with the series near θ = 0. Shape (k, 3)."""
    t = s * theta
    small = np.abs(t) < 1e-4
    safe = np.where(small, 1.0, t)
    side = length * s * np.where(small, t / 2.0 - t**3 / 24.0, (1.0 - np.cos(t)) / safe)
    up = length * s * np.where(small, 1.0 - t * t / 6.0, np.sin(t) / safe)
    return np.stack([np.cos(delta) * side, -np.sin(delta) * side, up], axis=1)


def _link(theta: float, length: float) -> float:
    """The virtual link length L·tan(θ/2)/θ (eq. 3), L/2 at θ = 0, taken at 179° beyond it."""
    h = 0.5 * min(theta, _LINK_CAP)
    return float(length * (0.5 * (1.0 + h * h / 3.0) if h < 1e-4 else 0.5 * np.tan(h) / h))


def backbone(robot: Robot, configuration: Any, samples: int = 24) -> list[tuple[SegmentType, np.ndarray]]:
    """Backbone points per segment, each (k, 3) in world coordinates, by forward kinematics.

    A continuum segment is sampled at ``samples`` points along its arc (the
    partial arcs (sθ, δ, sL), s ∈ [0, 1], of eq. 1); straight segments by their two
    ends. The last point of the last segment is the tip.
    """
    cfg = as_configuration(robot, configuration).as_array()
    frames = forward(robot, cfg).frames
    out = []
    for i, seg in enumerate(robot.segments):
        base = frames[i]
        if seg.type is SegmentType.CONTINUUM:
            local = _arc_local(cfg[i, 0], cfg[i, 1], cfg[i, 2], np.linspace(0.0, 1.0, samples))
            pts = local @ base[:3, :3].T + base[:3, 3]
            pts[-1] = frames[i + 1][:3, 3]  # exactly the segment end
        else:
            pts = np.vstack([base[:3, 3], frames[i + 1][:3, 3]])
        out.append((seg.type, pts))
    return out


def virtual_chain(robot: Robot, configuration: Any) -> list[np.ndarray]:
    """Per continuum segment: its base, virtual joint and end, (3, 3) in world coordinates (eqs. 3–5)."""
    cfg = as_configuration(robot, configuration).as_array()
    return _virtual(robot, cfg, forward(robot, cfg).frames)


def _virtual(robot: Robot, cfg: np.ndarray, frames: np.ndarray) -> list[np.ndarray]:
    """Per continuum segment: base, virtual joint, end (3, 3) (eqs. 3–5)."""
    out = []
    for i, seg in enumerate(robot.segments):
        if seg.type is SegmentType.CONTINUUM:
            l = _link(cfg[i, 0], cfg[i, 2])
            b, e = frames[i][:3, 3], frames[i + 1][:3, 3]
            out.append(np.vstack([b, b + l * frames[i][:3, 2], e]))
    return out


def draw_robot(
    ax: Any,
    robot: Robot,
    configuration: Configuration | Sequence[dict[str, Any]] | npt.ArrayLike,
    *,
    frames: bool = True,
    virtual: bool = True,
    frame_scale: float | None = None,
    alpha: float = 1.0,
    label: str | None = None,
) -> list[tuple[SegmentType, np.ndarray]]:
    """Draw a configuration on a 3D matplotlib axis; returns the backbone drawn.

    Continuum, rigid and prismatic segments get the styles of
    :data:`SEGMENT_STYLE`; ``frames`` draws the x (red), y (green), z (blue)
    axes of every segment end; ``virtual`` the virtual joints and links (Fig. 5a/b).
    """
    cfg = as_configuration(robot, configuration).as_array()
    pts = backbone(robot, cfg)
    fr = forward(robot, cfg).frames
    scale = frame_scale if frame_scale is not None else 0.08 * max(robot.reach, 1e-9)
    for j, (kind, p) in enumerate(pts):
        ax.plot(p[:, 0], p[:, 1], p[:, 2], alpha=alpha, label=label if j == 0 else None, **SEGMENT_STYLE[kind])
    if virtual:
        for v in _virtual(robot, cfg, fr):
            ax.plot(v[:, 0], v[:, 1], v[:, 2], color="black", linewidth=0.8, linestyle="--", alpha=0.7 * alpha)
            ax.scatter([v[1, 0]], [v[1, 1]], [v[1, 2]], color="black", s=12, alpha=alpha)
    if frames:
        for f in fr:
            o = f[:3, 3]
            for c, col in enumerate(("red", "green", "blue")):
                d = scale * f[:3, c]
                ax.quiver(o[0], o[1], o[2], d[0], d[1], d[2], color=col, linewidth=1.0, alpha=alpha)
    return pts


def draw_target(
    ax: Any, position: npt.ArrayLike, direction: npt.ArrayLike | None = None, *, length: float = 20.0, size: float = 140.0
) -> None:
    """Mark a target position (star) and, if given, its direction (arrow) on a 3D axis."""
    p = np.asarray(position, dtype=float)
    ax.scatter([p[0]], [p[1]], [p[2]], marker="*", s=size, color="crimson", label="target", depthshade=False)
    if direction is not None:
        d = np.asarray(direction, dtype=float)
        d = length * d / np.linalg.norm(d)
        ax.quiver(p[0], p[1], p[2], d[0], d[1], d[2], color="crimson", linewidth=1.5)


def draw_chain(ax: Any, snapshot: Any, *, color: str = "tab:purple", alpha: float = 1.0) -> None:
    """Draw a :class:`~fabrikc.ChainSnapshot`: segment arcs, virtual links and joints (Fig. 3)."""
    for arc in snapshot.arcs():
        ax.plot(arc[:, 0], arc[:, 1], arc[:, 2], color="tab:blue", linewidth=3.0, alpha=alpha)
    pts = snapshot.points()
    if len(pts):
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=color, linewidth=1.0, linestyle="--", alpha=alpha)
        ax.scatter(pts[1:-1, 0], pts[1:-1, 1], pts[1:-1, 2], color=color, s=18, alpha=alpha)
        ax.scatter([pts[0, 0]], [pts[0, 1]], [pts[0, 2]], color="black", marker="s", s=18, alpha=alpha)


def draw_history(axes: Sequence[Any], trace: Trace) -> None:
    """Error against iteration (log scale) and θ, δ, L per segment against iteration (Fig. 5c–f).

    ``axes``: four 2D axes (error, θ, δ, L). Every iteration is drawn: reaching iterations,
    Gauss–Newton steps and escape iterations alike (``trace.steps``, ``result.history``); the
    last point of each curve is the returned solution.
    """
    from matplotlib.ticker import MaxNLocator

    ax_err, ax_th, ax_de, ax_len = axes
    robot = trace.robot
    hist = np.asarray(trace.result.history if trace.result.history is not None else [trace.result.position_error])
    ax_err.semilogy(np.arange(len(hist)), np.maximum(hist, 1e-16), marker="o", markersize=3, label="every iteration")
    ax_err.axhline(trace.result.tol, color="tab:green", linewidth=0.8, linestyle=":", label="tolerance")
    ax_err.set_ylabel(f"position error ({robot.units})")
    ax_err.legend(fontsize=7)
    if trace.steps is not None and len(trace.steps):
        arr = np.asarray(trace.steps)
    else:  # a Trace built without its steps: the chain's backward phases, then the answer
        arr = np.array([c.as_array() for c in trace.configurations()] + [trace.result.configuration.as_array()])
    its = np.arange(len(arr))
    for i, seg in enumerate(robot.segments):
        if seg.type is SegmentType.CONTINUUM:
            ax_th.plot(its, np.degrees(arr[:, i, 0]), marker=".", markersize=3, label=f"segment {i}")
            ax_de.plot(its, np.degrees(arr[:, i, 1]), marker=".", markersize=3, label=f"segment {i}")
        if not seg.fixed_length or seg.type is SegmentType.CONTINUUM:
            ax_len.plot(its, arr[:, i, 2], marker=".", markersize=3, label=f"segment {i} ({seg.type.value})")
    ax_th.set_ylabel("θ (deg)")
    ax_de.set_ylabel("δ (deg)")
    ax_len.set_ylabel(f"L ({robot.units})")
    ax_len.set_xlabel("iteration")
    for a in (ax_th, ax_de, ax_len):
        a.legend(fontsize=7)
    for a in axes:
        a.xaxis.set_major_locator(MaxNLocator(integer=True))


def equal_axes(ax: Any, points: np.ndarray, units: str) -> None:
    """Equal scales on a 3D axis around ``points`` (k, 3), with labelled axes."""
    lo = points.min(axis=0)
    hi = points.max(axis=0)
    center = 0.5 * (lo + hi)
    half = 0.55 * max(float((hi - lo).max()), 1e-9)
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)
    ax.set_zlim(center[2] - half, center[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set_xlabel(f"x ({units})")
    ax.set_ylabel(f"y ({units})")
    ax.set_zlabel(f"z ({units})")
