"""The robot in a viser scene: its backbone coloured by segment type, the virtual joints and
links (eqs. 3–5), the tip frame. Scene units are the robot's reach (the robot fits in the
unit ball around its base, where viser's default camera looks)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._model import Configuration, Robot
from .._solver import forward
from ..plotting import SEGMENT_STYLE, backbone, virtual_chain

__all__ = ["SceneFrame", "RobotDrawing", "rgb", "wxyz_of", "z_axis_of"]


def rgb(name: str) -> tuple[int, int, int]:
    """A matplotlib colour name as 0–255 RGB (the same colours as the pictures)."""
    from matplotlib.colors import to_rgb

    r, g, b = to_rgb(name)
    return round(255 * r), round(255 * g), round(255 * b)


class SceneFrame:
    """World (robot units) to scene coordinates: centred on the base, scaled by 1 / reach."""

    def __init__(self, robot: Robot) -> None:
        self.base = np.asarray(robot.base_position, dtype=float)
        self.scale = 1.0 / max(robot.reach, 1e-12)

    def to_scene(self, p: Any) -> np.ndarray:
        out: np.ndarray = (np.asarray(p, dtype=float) - self.base) * self.scale
        return out

    def to_world(self, q: Any) -> np.ndarray:
        out: np.ndarray = np.asarray(q, dtype=float) / self.scale + self.base
        return out


def _pairs(points: np.ndarray) -> np.ndarray:
    """A polyline (k, 3) as its k − 1 segments (k − 1, 2, 3)."""
    return np.stack([points[:-1], points[1:]], axis=1)


class RobotDrawing:
    """The scene nodes of one robot configuration, updated in place."""

    def __init__(self, scene: Any, robot: Robot, frame: SceneFrame, configuration: Configuration) -> None:
        self.robot = robot
        self.frame = frame
        segs, colors = self._backbone(configuration)
        self.body = scene.add_line_segments("/robot/body", segs, colors, thickness=7.0, thickness_units="screen")
        links, joints = self._virtual(configuration)
        self.links = scene.add_line_segments("/robot/virtual_links", links, (40, 40, 40), thickness=1.5, thickness_units="screen")
        self.joints = scene.add_point_cloud("/robot/virtual_joints", joints, (40, 40, 40), point_size=0.02, point_shape="circle")
        self.tip = scene.add_frame("/robot/tip", axes_length=0.08, axes_radius=0.004)
        scene.add_grid("/grid", width=2.0, height=2.0, cell_size=0.1, position=(0.0, 0.0, 0.0))
        self.configuration = configuration
        self.update(configuration)

    def _backbone(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        segs, colors = [], []
        for kind, pts in backbone(self.robot, configuration):
            pairs = _pairs(self.frame.to_scene(pts))
            segs.append(pairs)
            colors.append(np.broadcast_to(np.array(rgb(SEGMENT_STYLE[kind]["color"]), dtype=np.uint8), pairs.shape).copy())
        return np.concatenate(segs).astype(np.float32), np.concatenate(colors)

    def _virtual(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        chains = virtual_chain(self.robot, configuration)
        if not chains:
            return np.zeros((1, 2, 3), dtype=np.float32), np.zeros((1, 3), dtype=np.float32)
        links = np.concatenate([_pairs(self.frame.to_scene(c)) for c in chains]).astype(np.float32)
        joints = np.array([self.frame.to_scene(c[1]) for c in chains], dtype=np.float32)
        return links, joints

    def update(self, configuration: Configuration) -> None:
        """Show ``configuration``."""
        segs, colors = self._backbone(configuration)
        self.body.points = segs
        self.body.colors = colors
        links, joints = self._virtual(configuration)
        self.links.points = links
        self.joints.points = joints
        tip = forward(self.robot, configuration).frames[-1]
        self.tip.position = tuple(self.frame.to_scene(tip[:3, 3]))
        self.tip.wxyz = tuple(wxyz_of(tip[:3, :3]))
        self.configuration = configuration

    def show_virtual(self, visible: bool) -> None:
        self.links.visible = visible
        self.joints.visible = visible


def wxyz_of(R: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    quat = np.array(q)
    out: np.ndarray = quat / np.linalg.norm(quat)
    return out


def z_axis_of(wxyz: Any) -> np.ndarray:
    """The z axis (third column of the rotation) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in wxyz)
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
