"""Batch solving: many targets in one call, in parallel over all cores."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ._driver import (
    I_DIR_ERR,
    I_ITER,
    I_LIMITS_OK,
    I_POS_ERR,
    I_RESTARTS,
    I_TIP,
    N_INFO,
    pack_params,
    solve_many,
)
from ._errors import InputError
from ._model import Configuration, Robot
from ._solver import DEFAULT_MAX_ITER, DEFAULT_TOL, DIRECTION_TOL, Method, _check_options, _initial_array, solution_object

__all__ = ["BatchResult", "solve_batch"]


@dataclass(frozen=True)
class BatchResult:
    """Solutions of N targets, each verified by independent forward kinematics.

    Attributes:
        converged: (N,) bool, as :attr:`SolveResult.converged` per target.
        iterations: (N,) int.
        position_error: (N,) float, robot units.
        direction_error: (N,) float, radians (0 for position-only targets).
        within_limits: (N,) bool.
        restarts: (N,) int.
        configurations: (N, n, 3) float, rows ``[theta, delta, length]`` per segment.
        tip_positions, tip_directions: (N, 3) float.

    The arrays are read-only (copy one to change it).
    """

    robot: Robot
    converged: np.ndarray
    iterations: np.ndarray
    position_error: np.ndarray
    direction_error: np.ndarray
    within_limits: np.ndarray
    restarts: np.ndarray
    configurations: np.ndarray
    tip_positions: np.ndarray
    tip_directions: np.ndarray
    method: str

    def __len__(self) -> int:
        return int(self.converged.shape[0])

    def configuration(self, i: int) -> Configuration:
        """The configuration of target ``i``."""
        rows = self.configurations[i]
        if not rows.flags.writeable and rows.flags.c_contiguous:  # as solve_batch made it: no copy, no re-check
            return Configuration._trusted(self.robot, rows)
        return Configuration.from_array(self.robot, rows)

    def to_dict(self, i: int) -> dict[str, Any]:
        """Target ``i`` as the CLI's JSON solution object."""
        return solution_object(
            self.converged[i], self.iterations[i], self.position_error[i], self.direction_error[i], self.within_limits[i],
            self.restarts[i], self.method, self.configuration(i), self.tip_positions[i], self.tip_directions[i],
        )


def _rows3(value: npt.ArrayLike, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(f"{what} must have shape (N, 3), got {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise InputError(f"{what} row {int(np.argmax(bad))}: values must be finite")
    return arr


def solve_batch(
    robot: Robot,
    positions: npt.ArrayLike,
    directions: npt.ArrayLike | None = None,
    *,
    initial: Any = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    method: Method = "fabrikc",
) -> BatchResult:
    """Solve N targets in one call, in parallel over all cores (numba threads).

    Args:
        robot: The robot.
        positions: (N, 3) target tip positions, robot units.
        directions: (N, 3) target tip directions (normalized here), or ``None``
            for position-only targets.
        initial: One start configuration for every target (default: as for
            :func:`solve`, fitted to each target).
        tol, max_iter, method: As for :func:`solve`.

    Rows are independent: a row's result does not depend on the others, and is
    :func:`solve`'s on that row up to floating-point rounding (the parallel kernel
    is compiled separately). Rows are numbered from 0 in errors.
    """
    code = _check_options(tol, max_iter, method)
    pos = _rows3(positions, "positions")
    n_targets = pos.shape[0]
    targets = np.zeros((n_targets, 6))
    targets[:, :3] = pos
    has_dir = directions is not None
    if has_dir:
        dirs = _rows3(directions, "directions")
        if dirs.shape[0] != n_targets:
            raise InputError(f"directions has {dirs.shape[0]} rows but positions has {n_targets}")
        norms = np.sqrt(np.einsum("ij,ij->i", dirs, dirs))
        zero = ~(norms > 1e-12)
        if zero.any():
            raise InputError(f"directions row {int(np.argmax(zero))}: must be non-zero")
        targets[:, 3:] = dirs / norms[:, None]
    init = _initial_array(robot, initial)
    params = pack_params(has_dir, tol, max_iter, code, initial is None)
    cfg = np.empty((n_targets, robot.n_segments, 3))
    info = np.empty((n_targets, N_INFO))
    if n_targets:
        solve_many(robot.table, robot.base, targets, init, params, cfg, info)
    pos_err = info[:, I_POS_ERR].copy()
    dir_err = info[:, I_DIR_ERR].copy()
    limits = info[:, I_LIMITS_OK] != 0.0
    arrays = {
        "converged": (pos_err <= tol) & (dir_err <= DIRECTION_TOL) & limits,
        "iterations": info[:, I_ITER].astype(np.int64),
        "position_error": pos_err,
        "direction_error": dir_err,
        "within_limits": limits,
        "restarts": info[:, I_RESTARTS].astype(np.int64),
        "configurations": cfg,
        "tip_positions": info[:, I_TIP : I_TIP + 3].copy(),
        "tip_directions": info[:, I_TIP + 3 : I_TIP + 6].copy(),
    }
    for arr in arrays.values():
        arr.setflags(write=False)  # a result, read-only like SolveResult's
    return BatchResult(robot=robot, method=method, **arrays)
