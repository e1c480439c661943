"""Batch solving: many targets in one call, in parallel over all cores."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ._compiled import arrays_of
from ._core._jit import compile_notice
from ._core.rows import solve_rows
from ._core.layout import DIRECTION_TOL, N_INFO, TARGET_WIDTH, Info, TargetKind, pack_params
from ._errors import InputError
from ._model import Robot
from ._options import DEFAULT_MAX_ITER, Method, check_options, is_converged
from ._orientation import rotation_rows
from ._results import BatchResult
from ._scene import Obstacle, Scene
from ._solver import initial_array, target_kind
from ._avoid import DEFAULT_SEEDS

__all__ = ["BatchResult", "solve_batch", "target_rows", "batch_arrays", "cleared_arrays", "batch_result"]


def _rows3(value: npt.ArrayLike, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(f"{what} must have shape (N, 3), got {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise InputError(f"{what} row {int(np.argmax(bad))}: values must be finite")
    return arr


def target_rows(positions: npt.ArrayLike, directions: npt.ArrayLike | None, orientations: npt.ArrayLike | None = None) -> np.ndarray:
    """The kernels' (N, TARGET_WIDTH) target rows [p*, ẑ*, x̂*] (ẑ* normalized, x̂* the x axis
    of an orientation; zeros where not given), every row checked (rows numbered from 0 in errors)."""
    pos = _rows3(positions, "positions")
    n_targets = pos.shape[0]
    targets = np.zeros((n_targets, TARGET_WIDTH))
    targets[:, :3] = pos
    if orientations is not None:
        rot = rotation_rows(orientations, n_targets)
        if directions is not None:
            given = target_rows(pos, directions)[:, 3:6]
            angle = np.arctan2(np.linalg.norm(np.cross(given, rot[:, :, 2]), axis=1), np.einsum("ij,ij->i", given, rot[:, :, 2]))
            off = angle > DIRECTION_TOL
            if off.any():
                raise InputError(f"directions row {int(np.argmax(off))}: disagrees with the orientation's z axis by {angle[int(np.argmax(off))]:.3g} rad")
        targets[:, 3:6] = rot[:, :, 2]
        targets[:, 6:9] = rot[:, :, 0]
        return targets
    if directions is not None:
        dirs = _rows3(directions, "directions")
        if dirs.shape[0] != n_targets:
            raise InputError(f"directions has {dirs.shape[0]} rows but positions has {n_targets}")
        # elementwise, not einsum: einsum's rounding depends on the array's memory layout
        norms = np.sqrt(dirs[:, 0] * dirs[:, 0] + dirs[:, 1] * dirs[:, 1] + dirs[:, 2] * dirs[:, 2])
        zero = ~(norms > 1e-12)
        if zero.any():
            raise InputError(f"directions row {int(np.argmax(zero))}: must be non-zero")
        targets[:, 3:6] = dirs / norms[:, None]
    return targets


def solve_batch(
    robot: Robot,
    positions: npt.ArrayLike,
    directions: npt.ArrayLike | None = None,
    *,
    initial: Any = None,
    tol: float | None = None,
    max_iter: int = DEFAULT_MAX_ITER,
    method: Method = "fabrikc",
    client: Any = None,
    obstacles: Scene | Sequence[Obstacle] | None = None,
    margin: float = 0.0,
    seeds: int = DEFAULT_SEEDS,
    orientations: npt.ArrayLike | None = None,
) -> BatchResult:
    """Solve N targets in one call, in parallel over all cores (numba threads), or over the
    workers of a Dask cluster.

    Args:
        robot: The robot.
        positions: (N, 3) target tip positions, robot units.
        directions: (N, 3) target tip directions (normalized here), or ``None``
            for position-only targets.
        orientations: (N, 3, 3) rotation matrices or (N, 4) quaternions (w, x, y, z) of
            full-pose targets (as ``solve``'s ``orientation``; ``directions``, if given too,
            must agree with them). Method ``"fabrikc"`` only.
        initial: One start configuration for every target (default: as for
            :func:`~fabrikc.solve`, fitted to each target).
        tol, max_iter, method: As for :func:`~fabrikc.solve`.
        client: A ``distributed.Client``: the targets are solved in chunks on its workers
            (the ``dask`` extra; process workers with one thread each, see ``_cluster``),
            with results bit-identical to the local run.
        obstacles, margin, seeds: As for :func:`~fabrikc.solve`: a row counts only with the
            body clear of the obstacles; the rows whose batch solution collides are solved
            again one by one, here, as ``solve(..., obstacles=)`` solves them
            (``BatchResult.clearance``, ``in_collision``).

    Rows are independent: a row's result does not depend on the others, and is
    :func:`~fabrikc.solve`'s on that row up to floating-point rounding (the parallel
    kernel is compiled separately). Rows are numbered from 0 in errors.
    """
    arrays = arrays_of(robot)
    tol, max_iter, method, code = check_options(tol, max_iter, method, arrays.default_tol)
    if orientations is not None and method != "fabrikc":
        raise InputError(f"orientation targets are solved by method 'fabrikc' only, got {method!r}")
    targets = target_rows(positions, directions, orientations)
    n_targets = targets.shape[0]
    kind = target_kind(directions, orientations)
    has_dir = kind != TargetKind.POSITION.value
    init = initial_array(robot, initial)
    params = pack_params(kind, tol, max_iter, code, initial is None)
    if client is not None:
        from ._cluster import is_client, solve_rows_on

        if not is_client(client):
            raise InputError(f"client must be a distributed.Client, got {type(client).__name__}", location="client")
        cfg, info = solve_rows_on(client, arrays.blob, targets, init, params)
    else:
        cfg = np.empty((n_targets, robot.n_segments, 3))
        info = np.empty((n_targets, N_INFO))
        if n_targets:
            with compile_notice("batch solver"):
                solve_rows(arrays.blob, targets, init[None], params, cfg, info)
    if obstacles is None:
        return batch_result(robot, cfg, info, tol, method, has_dir, kind == TargetKind.POSE.value)
    from ._avoid import clear_batch

    options = {"initial": initial, "tol": tol, "max_iter": max_iter, "method": method}
    clear = clear_batch(robot, targets, kind, cfg, info, tol, (obstacles, margin, seeds), options)
    return BatchResult(robot=robot, method=method, has_direction=has_dir, has_orientation=kind == TargetKind.POSE.value,
                       **cleared_arrays(cfg, info, tol, clear, margin))


def batch_arrays(cfg: np.ndarray, info: np.ndarray, tol: float) -> dict[str, np.ndarray]:
    """The per-target arrays of a BatchResult, from the kernels' configurations (N, n, 3) and
    infos (N, N_INFO), read-only."""
    pos_err = info[:, Info.POS_ERR].copy()
    dir_err = info[:, Info.DIR_ERR].copy()
    ori_err = info[:, Info.ORI_ERR].copy()
    limits = info[:, Info.LIMITS_OK] != 0.0
    arrays = {
        "converged": is_converged(pos_err, dir_err, limits, tol, ori_err),
        "orientation_error": ori_err,
        "tip_x_axes": info[:, Info.TIP_X : Info.TIP_X + 3].copy(),
        "iterations": info[:, Info.ITER].astype(np.int64),
        "position_error": pos_err,
        "direction_error": dir_err,
        "within_limits": limits,
        "restarts": info[:, Info.RESTARTS].astype(np.int64),
        "configurations": cfg,
        "tip_positions": info[:, Info.TIP : Info.TIP + 3].copy(),
        "tip_directions": info[:, Info.TIP_DIR : Info.TIP_DIR + 3].copy(),
        "unreachable": info[:, Info.UNREACHABLE].astype(np.int8),
    }
    for arr in arrays.values():
        arr.setflags(write=False)  # a result, read-only like SolveResult's
    return arrays


def cleared_arrays(cfg: np.ndarray, info: np.ndarray, tol: float, clear: np.ndarray, margin: float) -> dict[str, np.ndarray]:
    """:func:`batch_arrays` among obstacles: ``converged`` also requires the clearance rows
    ``clear`` (N, 4) to keep ``margin``; with ``clearance`` and ``in_collision`` (the target met,
    the body not clear), all read-only."""
    fields = batch_arrays(cfg, info, tol)
    keeps = clear[:, 0] >= margin
    converged, in_collision = fields["converged"] & keeps, fields["converged"] & ~keeps
    for arr in (converged, in_collision, clear):
        arr.setflags(write=False)
    fields.update(converged=converged, clearance=clear, in_collision=in_collision)
    return fields


def batch_result(robot: Robot, cfg: np.ndarray, info: np.ndarray, tol: float, method: str, has_direction: bool,
                 has_orientation: bool = False) -> BatchResult:
    """The BatchResult of the kernels' configurations (N, n, 3) and infos (N, N_INFO)."""
    return BatchResult(robot=robot, method=method, has_direction=has_direction, has_orientation=has_orientation,
                       **batch_arrays(cfg, info, tol))
