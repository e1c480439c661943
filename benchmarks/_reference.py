"""An independent forward kinematics for checking solutions, written from the paper's
equations (1)–(2) with plain numpy (no code shared with the solver), vectorized over N."""

from __future__ import annotations

import numpy as np

import fabrikc
from fabrikc import SegmentType


def tip_poses(robot: fabrikc.Robot, cfgs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tip positions and directions (N, 3) for configurations (N, n, 3) = [θ, δ, L]."""
    p, R = tip_frames(robot, cfgs)
    return p, R[:, :, 2]


def tip_frames(robot: fabrikc.Robot, cfgs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tip positions (N, 3) and tip frames (N, 3, 3) for configurations (N, n, 3) = [θ, δ, L]."""
    n_cfg = cfgs.shape[0]
    R = np.repeat(np.asarray(robot.base_rotation, dtype=float)[None], n_cfg, axis=0)
    p = np.repeat(np.asarray(robot.base_position, dtype=float)[None], n_cfg, axis=0)
    for i, seg in enumerate(robot.segments):
        th, de, ln = cfgs[:, i, 0], cfgs[:, i, 1], cfgs[:, i, 2]
        if seg.type is not SegmentType.CONTINUUM:
            p = p + ln[:, None] * R[:, :, 2]
            continue
        safe = np.where(th == 0.0, 1.0, th)
        vers = 2.0 * np.sin(th / 2) ** 2  # 1 - cos θ without its cancellation at small bends
        local = np.where(
            (th == 0.0)[:, None],
            np.stack([np.zeros_like(ln), np.zeros_like(ln), ln], axis=1),
            (ln / safe)[:, None] * np.stack([np.cos(de) * vers, -np.sin(de) * vers, np.sin(th)], axis=1),
        )  # eq. (1)
        zero, one = np.zeros_like(th), np.ones_like(th)
        R_t1 = np.stack(
            [np.stack([zero, np.cos(de), np.sin(de)], 1), np.stack([zero, -np.sin(de), np.cos(de)], 1), np.stack([one, zero, zero], 1)], 1
        )
        Rz = np.stack(
            [np.stack([np.cos(th), -np.sin(th), zero], 1), np.stack([np.sin(th), np.cos(th), zero], 1), np.stack([zero, zero, one], 1)], 1
        )
        local_R = R_t1 @ Rz @ np.transpose(R_t1, (0, 2, 1))  # eq. (2)
        p = p + np.einsum("nij,nj->ni", R, local)
        R = R @ local_R
    return p, R


def rotation_angles(R: np.ndarray, R_target: np.ndarray) -> np.ndarray:
    """(N,) angles (rad) of R_iᵀ R*_i, by the trace and the skew part."""
    M = np.einsum("nji,njk->nik", R, R_target)
    skew = 0.5 * np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0], M[:, 1, 0] - M[:, 0, 1]], axis=1)
    return np.arctan2(np.linalg.norm(skew, axis=1), 0.5 * (np.trace(M, axis1=1, axis2=2) - 1.0))


def verified_poses(robot, cfgs, positions, rotations, tol=1e-3, angle_tol=1e-6):
    """Per-target success for full poses: FK within tol, the rotation within angle_tol (rad),
    every θ and length inside its limits."""
    p, R = tip_frames(robot, cfgs)
    ok = (np.linalg.norm(p - positions, axis=1) <= tol) & (rotation_angles(R, rotations) <= angle_tol)
    return ok & verified(robot, cfgs, p, None, tol=np.inf)


def verified(robot, cfgs, positions, directions, tol=1e-3, angle_tol_deg=0.01):
    """Per-target success: FK within tol, direction within angle_tol_deg, every θ and length in its limits."""
    p, z = tip_poses(robot, cfgs)
    ok = np.linalg.norm(p - positions, axis=1) <= tol
    if directions is not None:
        zt = directions / np.linalg.norm(directions, axis=1, keepdims=True)
        ang = np.degrees(np.arctan2(np.linalg.norm(np.cross(z, zt), axis=1), np.einsum("ij,ij->i", z, zt)))
        ok &= ang <= angle_tol_deg
    for i, seg in enumerate(robot.segments):
        ln = cfgs[:, i, 2]
        ok &= (ln >= seg.length_min - 1e-9) & (ln <= seg.length_max + 1e-9)
        if seg.type is SegmentType.CONTINUUM:
            ok &= (cfgs[:, i, 0] >= -1e-12) & (cfgs[:, i, 0] <= np.radians(seg.max_bend_deg) + 1e-9)
    return ok


def backbone_points(robot: fabrikc.Robot, cfg: np.ndarray, segment: int, count: int | np.ndarray) -> np.ndarray:
    """Points (k, 3) of a segment's backbone for configuration ``cfg`` (n, 3): ``count`` evenly
    spaced ones, or those at the arc lengths ``count`` (an array); the tips of the chain cut at
    arc length s, bent there by θ·s/L."""
    s = np.linspace(0.0, cfg[segment, 2], count) if np.ndim(count) == 0 else np.asarray(count, dtype=float)
    cut = np.repeat(cfg[None], len(s), axis=0)
    cut[:, segment, 2] = s
    cut[:, segment, 0] = cfg[segment, 0] * s / cfg[segment, 2]
    cut[:, segment + 1 :, 2] = 0.0
    return tip_poses(robot, cut)[0]
