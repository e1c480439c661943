"""Pictures of robots, solutions and the reaching phases (matplotlib; the ``plot`` extra).

Everything draws with matplotlib's object API on figures of its own (no pyplot,
no global state), so it works headless. The 3D geometry is the forward
kinematics geometry: every backbone point is a frame of eqs. (1)–(2).

Compose your own figures with :func:`draw_robot`, :func:`draw_target` and
:func:`draw_history`; or write files with :func:`plot_solution`,
:func:`animate_phases`, :func:`write_html` and :func:`plot_many`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ._errors import InputError
from ._model import Configuration, Robot, SegmentType
from ._results import SolveResult
from ._solver import as_configuration, forward
from ._trace import Trace

__all__ = [
    "SEGMENT_STYLE",
    "backbone",
    "draw_robot",
    "draw_target",
    "draw_history",
    "draw_chain",
    "plot_solution",
    "animate_phases",
    "write_html",
    "plot_many",
]

#: Line style per segment type: continuum arcs, rigid links and prismatic feeds look different.
SEGMENT_STYLE: dict[SegmentType, dict[str, Any]] = {
    SegmentType.CONTINUUM: {"color": "tab:blue", "linewidth": 3.0, "linestyle": "-"},
    SegmentType.RIGID: {"color": "dimgray", "linewidth": 4.5, "linestyle": "-"},
    SegmentType.PRISMATIC: {"color": "tab:orange", "linewidth": 5.0, "linestyle": (0, (2, 1))},
}


def _mpl() -> tuple[Any, Any]:
    try:
        import matplotlib  # noqa: F401
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3d projection)
    except ImportError:  # pragma: no cover - depends on the environment
        raise InputError("plotting needs matplotlib: pip install 'fabrikc[plot]'") from None
    return Figure, FigureCanvasAgg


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


def _equal_axes(ax: Any, points: np.ndarray, units: str) -> None:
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


def draw_history(axes: Sequence[Any], trace: Trace) -> None:
    """Error against iteration (log scale) and θ, δ, L per segment against iteration (Fig. 5c–f).

    ``axes``: four 2D axes (error, θ, δ, L). The last point of each curve is the
    returned solution (after any Gauss–Newton finish).
    """
    from matplotlib.ticker import MaxNLocator

    ax_err, ax_th, ax_de, ax_len = axes
    robot = trace.robot
    hist = list(trace.result.history if trace.result.history is not None else [])
    final_err = trace.result.position_error
    # The returned solution at its iteration count: after the reaching iterations come the
    # Gauss–Newton steps (and any escape's iterations), which the history does not hold.
    last = max(trace.result.iterations, len(hist) - 1)
    ax_err.semilogy(range(len(hist)), np.maximum(hist, 1e-16), marker="o", markersize=3, label="reaching")
    ax_err.semilogy([len(hist) - 1, last], [max(hist[-1], 1e-16) if hist else final_err, max(final_err, 1e-16)],
                    color="tab:green", marker="s", markersize=4, label="returned")
    ax_err.set_ylabel(f"position error ({robot.units})")
    ax_err.legend(fontsize=7)
    cfgs = [c.as_array() for c in trace.configurations()] + [trace.result.configuration.as_array()]
    arr = np.array(cfgs)
    its = np.append(np.arange(len(cfgs) - 1), last)
    for i, seg in enumerate(robot.segments):
        if seg.type is SegmentType.CONTINUUM:
            ax_th.plot(its, np.degrees(arr[:, i, 0]), label=f"segment {i}")
            ax_de.plot(its, np.degrees(arr[:, i, 1]), label=f"segment {i}")
        if not seg.fixed_length or seg.type is SegmentType.CONTINUUM:
            ax_len.plot(its, arr[:, i, 2], label=f"segment {i} ({seg.type.value})")
    ax_th.set_ylabel("θ (deg)")
    ax_de.set_ylabel("δ (deg)")
    ax_len.set_ylabel(f"L ({robot.units})")
    ax_len.set_xlabel("iteration")
    for a in (ax_th, ax_de, ax_len):
        a.legend(fontsize=7)
    for a in axes:
        a.xaxis.set_major_locator(MaxNLocator(integer=True))


def _figure(width: float, height: float) -> Any:
    Figure, Canvas = _mpl()
    fig = Figure(figsize=(width, height), dpi=100)
    Canvas(fig)
    return fig


def _check_ext(path: str | os.PathLike[str], allowed: tuple[str, ...]) -> str:
    ext = Path(path).suffix.lower()
    if ext not in allowed:
        raise InputError(f"output must end in {', '.join(allowed)}, got {Path(path).name!r}", location="--out")
    return ext


def plot_solution(trace: Trace, path: str | os.PathLike[str]) -> None:
    """Write a .png or .svg: the solved shape in 3D beside its convergence (Fig. 5)."""
    _check_ext(path, (".png", ".svg"))
    robot = trace.robot
    fig = _figure(13.0, 8.0)
    grid = fig.add_gridspec(4, 2, width_ratios=(1.25, 1.0))
    ax3 = fig.add_subplot(grid[:, 0], projection="3d")
    start = trace.configurations()[0] if trace.snapshots else robot.straight()
    draw_robot(ax3, robot, start, frames=False, virtual=True, alpha=0.25, label="start")
    pts = draw_robot(ax3, robot, trace.result.configuration, label="solution")
    draw_target(ax3, trace.target_position, trace.target_direction, length=0.12 * robot.reach)
    allp = np.vstack([p for _, p in pts] + [p for _, p in backbone(robot, start)] + [trace.target_position[None]])
    _equal_axes(ax3, allp, robot.units)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], label=f"{kind.value}", **SEGMENT_STYLE[kind]) for kind in SegmentType
               if any(seg.type is kind for seg in robot.segments)]
    handles += [Line2D([], [], color="black", linestyle="--", linewidth=0.8, marker="o", markersize=3, label="virtual links / joints"),
                Line2D([], [], color="crimson", marker="*", linestyle="", markersize=10, label="target"),
                Line2D([], [], color="gray", alpha=0.3, linewidth=3, label="start (faint)")]
    res = trace.result
    ax3.set_title(f"{robot.name or 'robot'}: {'converged' if res.converged else 'NOT converged'}, "
                  f"error {res.position_error:.2g} {robot.units}, {res.iterations} iterations ({res.method})", fontsize=9)
    ax3.legend(handles=handles, fontsize=7, loc="upper left")
    axes = [fig.add_subplot(grid[r, 1]) for r in range(4)]
    draw_history(axes, trace)
    fig.tight_layout()
    fig.savefig(path)


def animate_phases(trace: Trace, path: str | os.PathLike[str], *, fps: float = 3.0) -> int:
    """Write a .gif of the forward and backward reaching phases, phase by phase (Fig. 3).

    Returns the number of frames (start, every phase, and the returned solution).
    """
    _check_ext(path, (".gif",))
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
        _equal_axes(ax, allp, robot.units)
        ax.set_title(title, fontsize=10)

    anim = FuncAnimation(fig, frame, frames=n_frames, interval=1000.0 / fps)
    anim.save(str(path), writer=PillowWriter(fps=fps))  # type: ignore[arg-type]  # a float rate works
    return n_frames


def write_html(
    robot: Robot,
    configurations: Sequence[Any],
    path: str | os.PathLike[str],
    *,
    targets: Sequence[tuple[npt.ArrayLike, npt.ArrayLike | None]] = (),
) -> None:
    """Write a self-contained interactive 3D view (.html, plotly.js embedded) of configurations."""
    _check_ext(path, (".html",))
    try:
        import plotly.graph_objects as go
    except ImportError:  # pragma: no cover
        raise InputError("the .html view needs plotly: pip install 'fabrikc[plot]'") from None
    fig = go.Figure()
    names = {SegmentType.CONTINUUM: "continuum", SegmentType.RIGID: "rigid", SegmentType.PRISMATIC: "prismatic"}
    shown: set[SegmentType] = set()
    for cfg in configurations:
        for kind, p in backbone(robot, cfg):
            style = SEGMENT_STYLE[kind]
            fig.add_trace(go.Scatter3d(
                x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", name=names[kind], legendgroup=names[kind],
                showlegend=kind not in shown, line={"color": _plotly_color(style["color"]), "width": 2 * style["linewidth"],
                                                    "dash": "dash" if kind is SegmentType.PRISMATIC else "solid"}))
            shown.add(kind)
    for position, d in targets:
        p = np.asarray(position, dtype=float)
        fig.add_trace(go.Scatter3d(x=[p[0]], y=[p[1]], z=[p[2]], mode="markers", name="target",
                                   marker={"color": "crimson", "size": 4}, showlegend=False))
        if d is not None:
            d = np.asarray(d, dtype=float)
            q = p + 0.1 * robot.reach * d / np.linalg.norm(d)
            fig.add_trace(go.Scatter3d(x=[p[0], q[0]], y=[p[1], q[1]], z=[p[2], q[2]], mode="lines",
                                       line={"color": "crimson", "width": 3}, showlegend=False))
    u = robot.units
    fig.update_layout(scene={"aspectmode": "data", "xaxis_title": f"x ({u})", "yaxis_title": f"y ({u})", "zaxis_title": f"z ({u})"},
                      title=robot.name or "robot", margin={"l": 0, "r": 0, "t": 40, "b": 0})
    fig.write_html(str(path), include_plotlyjs=True, full_html=True)


def _plotly_color(name: str) -> str:
    from matplotlib.colors import to_hex

    return to_hex(name)


def plot_many(
    robot: Robot,
    results: Sequence[SolveResult],
    targets: Sequence[tuple[npt.ArrayLike, npt.ArrayLike | None]],
    path: str | os.PathLike[str],
) -> None:
    """Write a .png/.svg of many solutions overlaid with their targets (as the paper's Fig. 6b)."""
    ext = _check_ext(path, (".png", ".svg", ".html"))
    if ext == ".html":
        write_html(robot, [r.configuration for r in results], path, targets=targets)
        return
    fig = _figure(9.0, 8.0)
    ax = fig.add_subplot(projection="3d")
    allp: list[np.ndarray] = []
    for res, (p, d) in zip(results, targets):
        pts = draw_robot(ax, robot, res.configuration, frames=False, virtual=False, alpha=0.6 if res.converged else 0.2)
        allp.extend(q for _, q in pts)
        draw_target(ax, p, d, length=0.06 * robot.reach, size=30.0)
        allp.append(np.asarray(p, dtype=float)[None])
    if allp:
        _equal_axes(ax, np.vstack(allp), robot.units)
    solved = sum(r.converged for r in results)
    ax.set_title(f"{robot.name or 'robot'}: {solved}/{len(results)} targets solved", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
