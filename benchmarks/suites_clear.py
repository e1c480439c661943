"""Suite among obstacles (issue 14): CR-Solver's sphere scenes and robots
(benchmarks/data/crsolver), every answer checked by a clearance computed here from the
independent forward kinematics (``_reference``), not by the solver's word."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import fabrikc
from _reference import backbone_points, tip_poses
from common import DATA

CRSOLVER = DATA / "crsolver"
SCENES = ("cube", "octahedron", "icosahedron", "lattice", "random")
ROBOTS = ("cr3", "cr4", "cr5", "cr6", "cr3x", "cr4x", "cr5x", "cr6x")
_SAMPLES = 2001  # backbone points per segment in the check


@dataclass(frozen=True)
class SceneRow:
    robot: str
    scene: str
    targets: int
    success: float
    in_collision: int
    median_us: float
    p99_us: float
    mean_restarts: float
    blind_clear: float
    bank_ms: float


def verified_clear(robot: fabrikc.Robot, cfg: np.ndarray, scene: fabrikc.Scene) -> bool:
    """Clearance >= 0 for sure: backbone points of every segment by the independent forward
    kinematics, and the 1-Lipschitz bound between them (an interval [a, b] holds no value
    below (f(a) + f(b) - (b - a)) / 2); intervals the bound cannot clear are sampled 64 times
    finer, at most four times (down to ~1e-10 of a segment), before the answer is no."""
    centers = np.array([ob.center for ob in scene.obstacles])
    radii = np.array([ob.radius for ob in scene.obstacles])

    def gap(i: int, s: np.ndarray) -> np.ndarray:
        p = backbone_points(robot, cfg, i, s)
        return (np.linalg.norm(p[:, None, :] - centers[None], axis=2) - radii).min(axis=1) - robot.segments[i].radius

    for i in range(robot.n_segments):
        s = np.linspace(0.0, cfg[i, 2], _SAMPLES)
        f = gap(i, s)
        for _ in range(5):
            if f.min() < 0.0:
                return False
            bound = (f[:-1] + f[1:] - np.diff(s)) / 2
            open_ = np.flatnonzero(bound < 0.0)
            if not open_.size:
                break
            fine = np.concatenate([np.linspace(s[k], s[k + 1], 65) for k in open_])
            s, f = fine, gap(i, fine)
        else:
            return False
    return True


def _pose_ok(robot, cfg, position, direction, tol, angle_tol) -> bool:
    p, z = tip_poses(robot, cfg[None])
    angle = np.arctan2(np.linalg.norm(np.cross(z[0], direction)), z[0] @ direction)
    limits = all(seg.length_min - 1e-12 <= cfg[i, 2] <= seg.length_max + 1e-12 and
                 (seg.max_bend_deg is None or cfg[i, 0] <= np.radians(seg.max_bend_deg) + 1e-12) for i, seg in enumerate(robot.segments))
    return bool(np.linalg.norm(p[0] - position) <= tol and angle <= angle_tol and limits)


def _files(suffix: str, count: int):
    """(robot name, robot, scene name, scene, its first ``count`` targets) of every robot × scene file."""
    for name in ROBOTS:
        robot = fabrikc.load_robot(CRSOLVER / "robots" / f"{name}.toml")
        for scene_name in SCENES:
            scene = fabrikc.load_scene(CRSOLVER / "scenes" / f"{scene_name}.toml")
            yield name, robot, scene_name, scene, np.loadtxt(CRSOLVER / f"{name}_{scene_name}{suffix}", delimiter=",", skiprows=1)[:count]


def _built_bank(robot: fabrikc.Robot, scene: fabrikc.Scene) -> float:
    """Build the robot's seed bank among the scene, as the first query there that needs seeds
    would (once per robot and scene), before the warm-up call and the timed loop; returns its
    time, ms: its configurations' clearances to the scene, and the configurations themselves
    where the robot (loaded once for all its scenes here) does not have enough yet."""
    from fabrikc._avoid import DEFAULT_SEEDS, _clear_bank

    t0 = time.perf_counter()
    _clear_bank(robot, scene, 0.0, DEFAULT_SEEDS)
    ms = 1e3 * (time.perf_counter() - t0)
    _load_clearing(robot, scene)
    return ms


def _load_clearing(robot: fabrikc.Robot, scene: fabrikc.Scene) -> None:
    """Load the clearing kernel from numba's cache (about 20 ms, once per process) before a
    timed loop, by one step of clearing the straight shape towards its own tip: the warm-up
    query may not clear anything, and the load would otherwise land on the loop's first query
    that does."""
    from fabrikc._compiled import arrays_of
    from fabrikc._core.clearing import clear_configuration
    from fabrikc._core.layout import TargetKind, pack_clear_params

    arrays = arrays_of(robot)
    straight = robot.straight().as_array()
    tip = fabrikc.forward(robot, straight).frames[-1]
    values = np.concatenate([tip[:3, 3], tip[:3, 2], tip[:3, 0]])
    params = pack_clear_params(TargetKind.POSE.value, 0.0, 0.0, 1e-5, 1)
    clear_configuration(arrays.blob, straight, values, params, scene.spheres()[1], arrays.body, np.empty_like(straight))


def bench_obstacles(count: int, report) -> list[SceneRow]:
    """The first ``count`` targets of every robot × scene file, one ``solve(..., obstacles=)``
    each (position + direction, tol 1e-5 m), timed as a loop of calls after the seed bank is
    built (``bank_ms``); success = tip within 1e-5 m, direction within
    1e-6 rad, limits kept, and the body clear (verified_clear). ``blind_clear``: the share of
    obstacle-blind solves (the same call without the scene) that happen to be clear."""
    rows = []
    for name, robot, scene_name, scene, targets in _files(".csv", count):
        bank_ms = _built_bank(robot, scene)
        fabrikc.solve(robot, targets[0, :3], targets[0, 3:], obstacles=scene, tol=1e-5)  # warm
        directions = targets[:, 3:] / np.linalg.norm(targets[:, 3:], axis=1, keepdims=True)
        times, results = [], []
        for position, direction in zip(targets[:, :3], directions):  # timed as a loop of calls, checked after
            t0 = time.perf_counter()
            results.append(fabrikc.solve(robot, position, direction, obstacles=scene, tol=1e-5))
            times.append(time.perf_counter() - t0)
        ok = collide = blind = 0
        for position, direction, r in zip(targets[:, :3], directions, results):
            cfg = r.configuration.as_array()
            ok += bool(r.converged and _pose_ok(robot, cfg, position, direction, 1e-5, 1e-6) and verified_clear(robot, cfg, scene))
            collide += r.reason == "in collision"
            b = fabrikc.solve(robot, position, direction, tol=1e-5)
            blind += bool(b.converged and verified_clear(robot, b.configuration.as_array(), scene))
        restarts = [r.restarts for r in results]
        t = np.array(times) * 1e6
        row_ = SceneRow(name, scene_name, len(targets), ok / len(targets), collide, float(np.median(t)), float(np.percentile(t, 99)),
                        float(np.mean(restarts)), blind / len(targets), bank_ms)
        report(f"obstacles {name}/{scene_name}: success {row_.success:.4f}, median {row_.median_us:.0f} us, p99 {row_.p99_us:.0f} us, "
               f"blind clear {row_.blind_clear:.2f}")
        rows.append(row_)
    return rows


def bench_obstacle_poses(count: int, report) -> list[SceneRow]:
    """As :func:`bench_obstacles` with the same targets as full poses (``.pose.csv``:
    quaternions, scalar first): one ``solve(..., orientation=q, obstacles=)`` each; success also
    needs the angle of R_tipᵀ R* ≤ 1e-6 rad (``_reference.tip_frames``). ``blind_clear``: the
    same share for the obstacle-blind full-pose solve."""
    from _reference import rotation_angles, tip_frames
    from fabrikc._orientation import rotation_rows

    rows = []
    for name, robot, scene_name, scene, targets in _files(".pose.csv", count):
        rotations = rotation_rows(targets[:, 3:], len(targets))
        bank_ms = _built_bank(robot, scene)
        fabrikc.solve(robot, targets[0, :3], orientation=targets[0, 3:], obstacles=scene, tol=1e-5)  # warm
        times, results = [], []
        for position, q in zip(targets[:, :3], targets[:, 3:]):  # timed as a loop of calls, checked after
            t0 = time.perf_counter()
            results.append(fabrikc.solve(robot, position, orientation=q, obstacles=scene, tol=1e-5))
            times.append(time.perf_counter() - t0)
        ok = collide = blind = 0
        for position, R, q, r in zip(targets[:, :3], rotations, targets[:, 3:], results):
            cfg = r.configuration.as_array()
            p, F = tip_frames(robot, cfg[None])
            pose_ok = np.linalg.norm(p[0] - position) <= 1e-5 and rotation_angles(F, R[None])[0] <= 1e-6
            ok += bool(r.converged and pose_ok and _pose_ok(robot, cfg, position, R[:, 2], 1e-5, 1e-6) and verified_clear(robot, cfg, scene))
            collide += r.reason == "in collision"
            b = fabrikc.solve(robot, position, orientation=q, tol=1e-5)
            blind += bool(b.converged and verified_clear(robot, b.configuration.as_array(), scene))
        t = np.array(times) * 1e6
        row_ = SceneRow(name, scene_name, len(targets), ok / len(targets), collide, float(np.median(t)), float(np.percentile(t, 99)),
                        float(np.mean([r.restarts for r in results])), blind / len(targets), bank_ms)
        report(f"obstacle poses {name}/{scene_name}: success {row_.success:.4f}, median {row_.median_us:.0f} us, p99 {row_.p99_us:.0f} us")
        rows.append(row_)
    return rows
