"""``fabrikc view``: a viser server showing one robot, solving as the target gizmo is dragged.

Two modes: IK (drag the target: every move is a solve, drawn at once, with its error,
iterations, reason and time) and FK (sliders for θ, δ and L of every segment). A path, when
given, is solved once (``solve_path``) and played back with a waypoint slider. The gizmo's
callbacks are ``async`` so that they run in order on viser's event loop: a solve takes
microseconds, and one out of order would draw an older target's solution last.
"""

from __future__ import annotations

import contextlib
import io
import math
import threading
import time
from typing import Any

import numpy as np

from .._actuation import actuation
from .._clearance import Clearance
from .._model import Configuration, Robot, SegmentType
from .._options import DEFAULT_MAX_ITER, METHODS
from .._path import PathResult, solve_path
from .._results import SolveResult
from .._scene import Scene
from .._solver import forward, solve
from ._obstacles import ObstacleDrawing
from ._scene import RobotDrawing, SceneFrame, wxyz_of, z_axis_of

__all__ = ["Viewer"]


def _start_pose(robot: Robot) -> Configuration:
    """A pleasant first shape: every continuum segment bent by a third of its limit, in one plane."""
    theta = np.array([s.max_bend / 3 if s.type is SegmentType.CONTINUUM else 0.0 for s in robot.segments])
    return Configuration(robot, theta, np.zeros(robot.n_segments), robot.straight().length)


class Viewer:
    """A live view of ``robot`` on ``http://host:port`` (port 0: a free one).

    Attributes:
        url: Where the page is served.
        configuration: The configuration drawn now.
        result: The last solve (None before the first).
        scene, margin: The obstacles (in robot units) the solves keep the body clear of, or None.
        least: The drawn configuration's least clearance to the scene (None without one).
    """

    def __init__(self, robot: Robot, *, host: str = "127.0.0.1", port: int = 8080, path: tuple[np.ndarray, np.ndarray | None] | None = None,
                 scene: Scene | None = None, margin: float = 0.0) -> None:
        import viser

        self.robot = robot
        self.frame = SceneFrame(robot)
        self.result: SolveResult | None = None
        self._lock = threading.Lock()
        self._syncing = False  # the sliders are being set from a solution (their callbacks do nothing)
        with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner of its own; `fabrikc view` prints the URL
            self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.url = f"http://{host}:{self.server.get_port()}"
        camera = self.server.initial_camera  # the whole reach in view, from above and aside
        camera.position = (1.3, -1.3, 1.1)
        camera.look_at = (0.0, 0.0, 0.35)
        camera.up = (0.0, 0.0, 1.0)
        start = _start_pose(robot)
        self.drawing = RobotDrawing(self.server.scene, robot, self.frame, start)
        self.scene = None if scene is None else scene.in_units(robot.units)
        self.margin = margin
        self.obstacles = None if self.scene is None else ObstacleDrawing(self.server.scene, self.scene, self.frame, margin)
        self.least: Clearance | None = None if self.obstacles is None else self.obstacles.update(start)
        tip = forward(robot, start).frames[-1]
        self.gizmo = self.server.scene.add_transform_controls("/target", scale=0.15, position=tuple(self.frame.to_scene(tip[:3, 3])),
                                                              wxyz=tuple(wxyz_of(tip[:3, :3])))
        solve(robot, tip[:3, 3], tip[:3, 2], max_iter=5)  # the compiled solver loaded before the first drag
        self._gui()
        self.gizmo.on_update(self._on_gizmo)
        for control in [] if self.obstacles is None else self.obstacles.controls:
            control.on_update(self._on_obstacle)
        self.path = self._path_controls(path) if path is not None else None
        self._show_status(None, None)

    @property
    def configuration(self) -> Configuration:
        return self.drawing.configuration

    def _gui(self) -> None:
        gui = self.server.gui
        self.status = gui.add_markdown("")
        self.mode = gui.add_dropdown("mode", ("IK: drag the target", "FK: sliders"), initial_value="IK: drag the target")
        self.method = gui.add_dropdown("method", METHODS, initial_value="fabrikc")
        self.with_direction = gui.add_checkbox("meet the pointing direction", initial_value=True)
        self.max_iter = gui.add_number("max_iter", initial_value=DEFAULT_MAX_ITER, min=0, max=100000, step=1)
        self.virtual = gui.add_checkbox("virtual joints and links", initial_value=True)
        self.virtual.on_update(lambda _e: self.drawing.show_virtual(bool(self.virtual.value)))
        self.tendons = gui.add_markdown("") if self.robot.has_tendons else None
        self.sliders: list[tuple[int, str, Any]] = []
        with gui.add_folder("configuration"):
            for i, seg in enumerate(self.robot.segments):
                if seg.type is SegmentType.CONTINUUM:
                    self.sliders.append((i, "theta", gui.add_slider(f"θ{i} (deg)", 0.0, seg.max_bend_deg or 180.0, 0.1, 0.0)))
                    self.sliders.append((i, "delta", gui.add_slider(f"δ{i} (deg)", -180.0, 180.0, 0.1, 0.0)))
                if not seg.fixed_length:
                    self.sliders.append((i, "length", gui.add_slider(f"L{i} ({self.robot.units})", seg.length_min, seg.length_max,
                                                                     (seg.length_max - seg.length_min) / 1000, seg.length_min)))
        for _i, _name, slider in self.sliders:
            slider.on_update(self._on_slider)
        for control in (self.method, self.with_direction, self.max_iter):
            control.on_update(self._on_option)
        self._sync_sliders(self.configuration)

    def _path_controls(self, path: tuple[np.ndarray, np.ndarray | None]) -> PathResult:
        positions, directions = path
        among: dict[str, Any] = {} if self.scene is None else {"obstacles": self.scene, "margin": self.margin}
        result = solve_path(self.robot, positions, directions, **among)
        gui = self.server.gui
        pts = self.frame.to_scene(positions)
        self.server.scene.add_line_segments("/path", np.stack([pts[:-1], pts[1:]], 1).astype(np.float32), (220, 20, 60),
                                            thickness=2.0, thickness_units="screen")
        with gui.add_folder("path"):
            self.waypoint = gui.add_slider("waypoint", 1, len(result), 1, 1)
            play = gui.add_button("play")
        self.waypoint.on_update(lambda _e: self._show_waypoint(int(self.waypoint.value) - 1))
        play.on_click(lambda _e: self._play())
        self.path_positions = positions
        return result

    def _show_waypoint(self, i: int) -> None:
        if self.path is None:
            return
        cfg = self.path.configuration(i)
        with self._lock:
            self.drawing.update(cfg)
            self._update_obstacles(cfg)
            self.gizmo.position = tuple(self.frame.to_scene(self.path_positions[i]))
        state = "jump" if self.path.jump[i] else ("converged" if self.path.converged[i] else self.path.reason(i))
        self.status.content = (f"**waypoint {i + 1}/{len(self.path)}**: {state}, error {self.path.position_error[i]:.3g} "
                               f"{self.robot.units}, {int(self.path.iterations[i])} iterations, step {self.path.step[i]:.3g}")
        self._sync_sliders(cfg)

    def _play(self) -> None:
        if self.path is None:
            return
        for i in range(len(self.path)):
            self.waypoint.value = i + 1  # type: ignore[misc]  # (settable; fires _show_waypoint)
            time.sleep(0.03)

    def _on_option(self, _event: Any) -> None:
        if str(self.mode.value).startswith("IK"):
            self.solve_at_gizmo()

    def _on_obstacle(self, _event: Any) -> None:
        self.move_obstacles()

    def move_obstacles(self) -> None:
        """Take the obstacles where their gizmos are, and solve again (IK) or recolour (FK)."""
        if self.obstacles is None:
            return
        self.scene = self.obstacles.dragged()
        if str(self.mode.value).startswith("IK"):
            self.solve_at_gizmo()
        else:
            with self._lock:
                self._update_obstacles(self.configuration)
            self._show_status(None, None)

    async def _on_gizmo(self, _event: Any) -> None:
        if str(self.mode.value).startswith("IK"):
            self.solve_at_gizmo()

    def solve_at_gizmo(self) -> SolveResult:
        """Solve for the gizmo's pose (its position; its z axis as the direction when that is on) and draw the solution."""
        position = self.frame.to_world(self.gizmo.position)
        direction = z_axis_of(self.gizmo.wxyz) if self.with_direction.value else None
        among: dict[str, Any] = {} if self.scene is None else {"obstacles": self.scene, "margin": self.margin}
        t0 = time.perf_counter()
        result = solve(self.robot, position, direction, initial=self.result,
                       method=str(self.method.value), max_iter=int(self.max_iter.value), **among)  # type: ignore[arg-type]
        if not result.converged and self.result is not None:  # from the last solution it failed: try the default start
            result = solve(self.robot, position, direction, method=str(self.method.value), max_iter=int(self.max_iter.value), **among)  # type: ignore[arg-type]
        seconds = time.perf_counter() - t0
        with self._lock:
            self.drawing.update(result.configuration)
            self._update_obstacles(result.configuration)
        self._show_status(result, seconds)
        self._sync_sliders(result.configuration)
        if result.converged:  # last: whoever waits for a new result finds everything drawn
            self.result = result
        return result

    def _on_slider(self, _event: Any) -> None:
        if self._syncing or not str(self.mode.value).startswith("FK"):
            return
        rows = self.configuration.as_array()
        for i, name, slider in self.sliders:
            value = float(slider.value)
            rows[i, {"theta": 0, "delta": 1, "length": 2}[name]] = math.radians(value) if name != "length" else value
        cfg = Configuration.from_array(self.robot, rows)
        tip = forward(self.robot, cfg).frames[-1]
        with self._lock:
            self.drawing.update(cfg)
            self._update_obstacles(cfg)
            self.gizmo.position = tuple(self.frame.to_scene(tip[:3, 3]))
            self.gizmo.wxyz = tuple(wxyz_of(tip[:3, :3]))
        self._show_status(None, None)

    def _sync_sliders(self, cfg: Configuration) -> None:
        rows = cfg.as_array()
        self._syncing = True
        try:
            for i, name, slider in self.sliders:
                value = rows[i, {"theta": 0, "delta": 1, "length": 2}[name]]
                if name == "delta":
                    value = (value + math.pi) % (2 * math.pi) - math.pi
                slider.value = math.degrees(value) if name != "length" else float(value)
        finally:
            self._syncing = False
        if self.tendons is not None:
            act = actuation(self.robot, cfg).per_segment()
            lines = [f"segment {k}: " + ", ".join(f"{v:+.3f}" for v in t) for k, t in enumerate(act["tendons"]) if t]
            self.tendons.content = f"**tendon length changes** ({self.robot.units}, + = shorter)  \n" + "  \n".join(lines)

    def _update_obstacles(self, cfg: Configuration) -> None:
        if self.obstacles is not None:
            self.least = self.obstacles.update(cfg)

    def _show_status(self, result: SolveResult | None, seconds: float | None) -> None:
        clear = "" if self.least is None else f"  \nclearance {self.least.distance:.3g} {self.robot.units} (segment {self.least.segment})"
        if result is None:
            head = "drag the target: every move is solved at once" if str(self.mode.value).startswith("IK") else "forward kinematics"
            self.status.content = head + clear
            return
        head = "**converged**" if result.converged else f"**not converged: {result.reason}**"
        self.status.content = (f"{head}  \nerror {result.position_error:.3g} {self.robot.units}, {result.iterations} iterations, "
                               f"{1e6 * (seconds or 0.0):.0f} µs per solve ({result.method})" + clear)

    def stop(self) -> None:
        """Stop serving."""
        self.server.stop()
