"""Full-pose targets: a tip orientation as a rotation matrix or a quaternion (w, x, y, z),
checked, and the quaternion of a tip frame (conventions: docs/conventions.md)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._core.layout import DIRECTION_TOL
from ._errors import InputError

__all__ = ["row_target", "rotation_of", "rotation_rows", "quaternion_of", "quaternions_of", "frame_of", "agreed_direction", "ORTHONORMAL_TOL"]

#: How far a given rotation matrix may be from orthonormal (max |RᵀR - I|) and still be taken.
ORTHONORMAL_TOL = 1e-6


def rotation_of(orientation: Any, what: str = "target orientation") -> tuple[float, ...]:
    """The rotation of an orientation as nine floats, row by row: from a 3×3 rotation matrix
    (the tip frame's axes in world coordinates, as columns) or a quaternion (w, x, y, z),
    scalar first (normalized here). Plain floats: this is on the per-call path."""
    if type(orientation) is np.ndarray and orientation.dtype == np.float64 and orientation.shape == (3, 3):
        values = orientation.ravel().tolist()  # fast path: the usual call from numpy code
    else:
        try:
            arr = np.asarray(orientation, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{what} must be a 3x3 rotation matrix or a quaternion (w, x, y, z)") from None
        if arr.shape not in ((4,), (3, 3)):
            raise InputError(f"{what} must be a 3x3 rotation matrix or a quaternion (w, x, y, z), got shape {arr.shape}")
        values = arr.ravel().tolist()
    if not math.isfinite(math.fsum(values)):
        raise InputError(f"{what} must be finite, got {values}")
    if len(values) == 4:
        norm = math.sqrt(sum(v * v for v in values))
        if not norm > 1e-12:
            raise InputError(f"{what} quaternion must be non-zero, got {values}")
        return _matrix_of_quaternion([v / norm for v in values])
    a, b, c, d, e, f, g, h, i = values
    off = max(abs(a * a + d * d + g * g - 1.0), abs(b * b + e * e + h * h - 1.0), abs(c * c + f * f + i * i - 1.0),
              abs(a * b + d * e + g * h), abs(a * c + d * f + g * i), abs(b * c + e * f + h * i))  # |RᵀR - I|, entry by entry
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if off > ORTHONORMAL_TOL or det < 0.0:
        raise InputError(f"{what} must be a rotation matrix (orthonormal, determinant +1): |RᵀR - I| = {off:.3g}, det = {det:.3g}")
    return a, b, c, d, e, f, g, h, i


def _matrix_of_quaternion(q: list[float]) -> tuple[float, ...]:
    w, x, y, z = q
    return (
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    )


def rotation_rows(orientations: Any, count: int, what: str = "orientations") -> np.ndarray:
    """(N, 3, 3) rotation matrices of N orientations: (N, 3, 3) matrices or (N, 4) quaternions
    (w, x, y, z), checked as :func:`rotation_of` checks one (rows numbered from 0 in errors)."""
    try:
        arr = np.asarray(orientations, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must have shape (N, 3, 3) or (N, 4)") from None
    if arr.shape not in ((count, 3, 3), (count, 4)):
        raise InputError(f"{what} must have shape ({count}, 3, 3) or ({count}, 4) for {count} positions, got {arr.shape}")
    flat = arr.reshape(count, -1)
    bad = ~np.isfinite(flat).all(axis=1)
    if bad.any():
        raise InputError(f"{what} row {int(np.argmax(bad))}: values must be finite")
    if arr.ndim == 2:
        norms = np.linalg.norm(arr, axis=1)
        zero = ~(norms > 1e-12)
        if zero.any():
            raise InputError(f"{what} row {int(np.argmax(zero))}: quaternion must be non-zero")
        w, x, y, z = (arr / norms[:, None]).T
        return np.stack([
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
        ], axis=1)
    off = np.abs(np.swapaxes(arr, 1, 2) @ arr - np.eye(3)).max(axis=(1, 2))
    wrong = (off > ORTHONORMAL_TOL) | (np.linalg.det(arr) < 0.0)
    if wrong.any():
        k = int(np.argmax(wrong))
        raise InputError(f"{what} row {k}: must be a rotation matrix (orthonormal, determinant +1): |RᵀR - I| = {off[k]:.3g}")
    return arr.copy()


def quaternions_of(x_axes: np.ndarray, z_axes: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions [w, x, y, z], w ≥ 0, of frames given by their x and z axes
    (N, 3): :func:`quaternion_of` row by row, vectorized."""
    R = np.empty((x_axes.shape[0], 3, 3))
    R[:, :, 0] = x_axes
    R[:, :, 1] = np.cross(z_axes, x_axes)
    R[:, :, 2] = z_axes
    r00, r11, r22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    squares = np.stack([1.0 + r00 + r11 + r22, 1.0 + r00 - r11 - r22, 1.0 - r00 + r11 - r22, 1.0 - r00 - r11 + r22], axis=1)
    k = np.argmax(squares, axis=1)
    s = 2.0 * np.sqrt(np.maximum(squares[np.arange(len(k)), k], 1e-300))
    a = R[:, 2, 1] - R[:, 1, 2]
    b = R[:, 0, 2] - R[:, 2, 0]
    c = R[:, 1, 0] - R[:, 0, 1]
    ab = R[:, 0, 1] + R[:, 1, 0]
    ac = R[:, 0, 2] + R[:, 2, 0]
    bc = R[:, 1, 2] + R[:, 2, 1]
    forms = np.stack([
        np.stack([0.25 * s, a / s, b / s, c / s], axis=1),
        np.stack([a / s, 0.25 * s, ab / s, ac / s], axis=1),
        np.stack([b / s, ab / s, 0.25 * s, bc / s], axis=1),
        np.stack([c / s, ac / s, bc / s, 0.25 * s], axis=1),
    ], axis=0)
    q: np.ndarray = forms[k, np.arange(len(k))]
    q /= np.linalg.norm(q, axis=1)[:, None]
    q[q[:, 0] < 0.0] *= -1.0
    return q


def quaternion_of(R: np.ndarray) -> list[float]:
    """The unit quaternion [w, x, y, z], w ≥ 0, of a rotation matrix (3, 3): the same
    arithmetic as :func:`quaternions_of`, so that one solution and a batch's row agree."""
    R = np.asarray(R, dtype=float)
    return [float(v) for v in quaternions_of(R[None, :, 0], R[None, :, 2])[0]]


def frame_of(x_axis: np.ndarray, z_axis: np.ndarray) -> np.ndarray:
    """The rotation (3, 3) with columns x, z × x, z of a frame's x and z axes (orthonormal)."""
    R = np.empty((3, 3))
    R[:, 0] = x_axis
    R[:, 1] = np.cross(z_axis, x_axis)
    R[:, 2] = z_axis
    return R


def row_target(row: np.ndarray, kind: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(direction, orientation) of a kernel target row [p*, ẑ*, x̂*] of a TargetKind value
    ``kind``, as ``solve`` takes them (the direction None where the orientation holds it)."""
    if kind == 2:
        return None, frame_of(row[6:9], row[3:6])
    return (row[3:6] if kind == 1 else None), None


def agreed_direction(direction: Any, z_axis: tuple[float, float, float]) -> None:
    """Raise unless a direction given beside an orientation is its z axis (within DIRECTION_TOL)."""
    d = np.asarray(direction, dtype=float)
    norm = float(np.linalg.norm(d)) if d.shape == (3,) else 0.0
    if not (norm > 0.0 and math.isfinite(norm)):
        raise InputError(f"target direction must be 3 finite numbers, not zero, got {d.tolist()}")
    z = np.asarray(z_axis)
    angle = math.atan2(float(np.linalg.norm(np.cross(d / norm, z))), float(np.dot(d / norm, z)))
    if angle > DIRECTION_TOL:
        raise InputError(f"target direction and orientation disagree: the orientation's z axis is {angle:.3g} rad from the direction")
