"""What the solvers return: results verified by independent forward kinematics, and the
error raised when a strict solve does not reach its target."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from ._actuation import actuation
from ._core.layout import UNREACHABLE_REASONS, Info, Unreachable, output_configuration, output_history
from ._errors import FabrikcError
from ._model import Configuration, Robot
from ._options import is_converged
from ._orientation import frame_of, quaternion_of

__all__ = ["ForwardResult", "SolveResult", "BatchResult", "UnreachableTarget", "solution_object", "reason_of"]


@dataclass(frozen=True, slots=True)
class ForwardResult:
    """Forward kinematics of a configuration.

    Attributes:
        frames: Homogeneous frames in world coordinates, shape (n+1, 4, 4): index 0
            is the base, index i the end of segment i-1 (i = 1..n).
    """

    frames: np.ndarray

    @property
    def tip(self) -> np.ndarray:
        """The tip frame, shape (4, 4)."""
        return cast(np.ndarray, self.frames[-1])

    @property
    def tip_position(self) -> np.ndarray:
        """Tip position p_ne, shape (3,), robot units."""
        return self.frames[-1, :3, 3]

    @property
    def tip_direction(self) -> np.ndarray:
        """Tip pointing direction ẑ_ne (unit), shape (3,)."""
        return self.frames[-1, :3, 2]


def solution_object(
    converged: bool,
    iterations: int,
    position_error: float,
    direction_error: float | None,
    within_limits: bool,
    restarts: int,
    method: str,
    configuration: Configuration,
    tip_position: np.ndarray,
    tip_direction: np.ndarray,
    reason: str | None,
    orientation_error: float | None = None,
    tip_x: np.ndarray | None = None,
) -> dict[str, Any]:
    """The CLI's JSON solution object (one place for its fields, single and batch).
    ``direction_error`` is None (JSON null) for a target without a direction, and
    ``orientation_error`` for one without an orientation; ``tip_x``: the tip frame's x axis,
    for the tip's quaternion."""
    obj: dict[str, Any] = {
        "converged": bool(converged),
        "reason": reason,
        "iterations": int(iterations),
        "position_error": float(position_error),
        "direction_error": None if direction_error is None else float(direction_error),
        "orientation_error": None if orientation_error is None else float(orientation_error),
        "within_limits": bool(within_limits),
        "restarts": int(restarts),
        "method": method,
        "units": configuration.robot.units,
        "angle_units": "rad",
        "configuration": configuration.to_list(),
        "tip": {"position": tip_position.tolist(), "direction": tip_direction.tolist()},
    }
    if tip_x is not None:
        obj["tip"]["quaternion"] = quaternion_of(frame_of(tip_x, tip_direction))
    if configuration.robot.has_tendons:
        obj["actuation"] = actuation(configuration.robot, configuration).per_segment()
    return obj


#: The reason of a target met with the body not clear of the obstacles (``obstacles=``).
IN_COLLISION = "in collision"


def reason_of(converged: bool, unreachable: float) -> str | None:
    """Why a solve did not converge: provably "beyond reach" or "outside the bending limits",
    else "not converged"; None for one that did."""
    return None if converged else UNREACHABLE_REASONS[Unreachable(int(unreachable))]


class SolveResult:
    """The outcome of :func:`~fabrikc.solve`, verified by independent forward kinematics.

    Read-only (a slotted class rather than a frozen dataclass: it is built on every
    call of the hot path, so its attributes are views computed on access).

    Attributes:
        converged: True only if the forward kinematics of ``configuration`` puts the
            tip within ``tol`` of the target position, within ``DIRECTION_TOL``
            of the target direction (when one was given), and every θ and length
            is inside the robot's limits.
        iterations: Reaching iterations, Gauss–Newton steps and escape iterations used
            (at most ``max_iter``).
        position_error: |p_tip - p*| of ``configuration``, robot units.
        direction_error: Angle between tip and target directions, radians
            (0.0 when the target has no direction; JSON null).
        reason: None when converged; else why not ("beyond reach", "outside the bending
            limits": both provable; "not converged").
        configuration: The returned configuration (the best one seen).
        tip_position, tip_direction: Tip pose of ``configuration``, shape (3,).
        within_limits: Whether every θ and length is inside its limits.
        restarts: Seeded restarts used (method ``"fabrikc"``).
        method: The method that produced it.
        history: Position error at the start and after every iteration (reaching
            iterations, Gauss–Newton steps, escape iterations: ``iterations + 1`` values),
            when requested (``history=True``), else ``None``.
    """

    __slots__ = ("_robot", "_out", "_tol", "_method", "_has_history", "_has_dir", "_has_pose")

    def __init__(self, robot: Robot, out: np.ndarray, tol: float, method: str, has_history: bool, has_dir: bool = True,
                 has_pose: bool = False) -> None:
        # out: a solve's output array as the kernel wrote it (layout.split_output)
        out.setflags(write=False)
        self._robot = robot
        self._out = out
        self._tol = tol
        self._method = method
        self._has_history = has_history
        self._has_dir = has_dir
        self._has_pose = has_pose

    @property
    def converged(self) -> bool:
        out = self._out
        return bool(is_converged(out[Info.POS_ERR], out[Info.DIR_ERR], out[Info.LIMITS_OK] != 0.0, self._tol, out[Info.ORI_ERR]))

    @property
    def reason(self) -> str | None:
        """None when converged; else "beyond reach" or "outside the bending limits" (both
        provable, and then answered at once) or "not converged"."""
        return reason_of(self.converged, self._out[Info.UNREACHABLE])

    @property
    def tol(self) -> float:
        """The position tolerance it was solved to, robot units."""
        return self._tol

    @property
    def iterations(self) -> int:
        return int(self._out[Info.ITER])

    @property
    def position_error(self) -> float:
        return float(self._out[Info.POS_ERR])

    @property
    def direction_error(self) -> float:
        return float(self._out[Info.DIR_ERR])

    @property
    def orientation_error(self) -> float | None:
        """The angle of R_tipᵀ R* (rad) for a full-pose target (``orientation=``), else None."""
        return float(self._out[Info.ORI_ERR]) if self._has_pose else None

    @property
    def tip_orientation(self) -> np.ndarray:
        """The tip frame's rotation (3, 3): its axes in world coordinates, as columns."""
        return frame_of(self._out[Info.TIP_X : Info.TIP_X + 3], self.tip_direction)

    @property
    def within_limits(self) -> bool:
        return bool(self._out[Info.LIMITS_OK] != 0.0)

    @property
    def restarts(self) -> int:
        return int(self._out[Info.RESTARTS])

    @property
    def configuration(self) -> Configuration:
        return Configuration._trusted(self._robot, output_configuration(self._out, self._robot.n_segments))

    @property
    def tip_position(self) -> np.ndarray:
        return self._out[Info.TIP : Info.TIP + 3]

    @property
    def tip_direction(self) -> np.ndarray:
        return self._out[Info.TIP_DIR : Info.TIP_DIR + 3]

    @property
    def method(self) -> str:
        return self._method

    @property
    def clearance(self) -> Any:
        """The body's least clearance to the scene (a ``Clearance``) when solved with
        ``obstacles=``, else None."""
        return None

    @property
    def history(self) -> np.ndarray | None:
        if not self._has_history:
            return None
        return output_history(self._out, self._robot.n_segments)[: int(self._out[Info.NHIST])]

    def __repr__(self) -> str:
        return (
            f"SolveResult(converged={self.converged}, iterations={self.iterations}, "
            f"position_error={self.position_error:.3g}, direction_error={self.direction_error:.3g}, "
            f"restarts={self.restarts}, method={self._method!r})"
        )

    def to_dict(self) -> dict[str, Any]:
        """The JSON solution object of the CLI."""
        return solution_object(
            self.converged, self.iterations, self.position_error, self.direction_error if self._has_dir else None,
            self.within_limits, self.restarts, self._method, self.configuration, self.tip_position, self.tip_direction, self.reason,
            self.orientation_error, self._out[Info.TIP_X : Info.TIP_X + 3],
        )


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
        orientation_error: (N,) float, radians: the angle of R_tipᵀ R* (0 without orientations).
        tip_x_axes: (N, 3) float, the tip frames' x axes (:attr:`tip_orientations`: whole frames).
        clearance: (N, 4) float rows [distance, segment, s, obstacle] of the body's least
            clearance (``solve_batch(..., obstacles=)``), else None.
        in_collision: (N,) bool: the target met, the body not clear (``obstacles=``), else None.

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
    unreachable: np.ndarray  # (N,) layout.Unreachable codes
    has_direction: bool
    orientation_error: np.ndarray
    tip_x_axes: np.ndarray
    has_orientation: bool = False
    clearance: np.ndarray | None = None
    in_collision: np.ndarray | None = None

    @property
    def tip_orientations(self) -> np.ndarray:
        """(N, 3, 3) the tip frames' rotations (axes as columns)."""
        R = np.empty((len(self), 3, 3))
        R[:, :, 0] = self.tip_x_axes
        R[:, :, 1] = np.cross(self.tip_directions, self.tip_x_axes)
        R[:, :, 2] = self.tip_directions
        return R

    def __len__(self) -> int:
        return int(self.converged.shape[0])

    def reason(self, i: int) -> str | None:
        """As :attr:`SolveResult.reason`, for target ``i``."""
        if self.in_collision is not None and self.in_collision[i]:
            return IN_COLLISION
        return reason_of(bool(self.converged[i]), self.unreachable[i])

    @property
    def reasons(self) -> list[str | None]:
        """:meth:`reason` of every target."""
        return [self.reason(i) for i in range(len(self))]

    def reason_counts(self) -> dict[str, int]:
        """How many targets did not converge, by :meth:`reason` (the reasons that occur)."""
        codes = self.unreachable.astype(np.int64)
        failed = ~self.converged if self.in_collision is None else ~self.converged & ~self.in_collision
        counts = np.bincount(codes[failed], minlength=len(UNREACHABLE_REASONS))
        out = {UNREACHABLE_REASONS[Unreachable(code)]: int(k) for code, k in enumerate(counts) if k}
        if self.in_collision is not None and self.in_collision.any():
            out[IN_COLLISION] = int(self.in_collision.sum())
        return out

    def configuration(self, i: int) -> Configuration:
        """The configuration of target ``i``."""
        rows = self.configurations[i]
        if not rows.flags.writeable and rows.flags.c_contiguous:  # as solve_batch made it: no copy, no re-check
            return Configuration._trusted(self.robot, rows)
        return Configuration.from_array(self.robot, rows)

    def to_dict(self, i: int) -> dict[str, Any]:
        """Target ``i`` as the CLI's JSON solution object."""
        obj = solution_object(
            self.converged[i], self.iterations[i], self.position_error[i], self.direction_error[i] if self.has_direction else None,
            self.within_limits[i], self.restarts[i], self.method, self.configuration(i), self.tip_positions[i], self.tip_directions[i],
            self.reason(i), self.orientation_error[i] if self.has_orientation else None, self.tip_x_axes[i],
        )
        if self.clearance is not None:
            from ._clearance import Clearance

            obj["clearance"] = Clearance.of_row(self.clearance[i]).to_dict()
        return obj


class UnreachableTarget(FabrikcError):
    """Raised by ``solve(..., strict=True)`` when no configuration met the target.

    Attributes:
        best: The :class:`SolveResult` of the closest configuration found.
        error: Its true (forward-kinematics) tip position error, robot units.
    """

    def __init__(self, best: SolveResult, error: float):
        self.best = best
        self.error = error
        super().__init__(f"target not reached: closest configuration is {error:.6g} robot units away")

    def __reduce__(self) -> tuple[Any, ...]:  # keep picklable with the extra arguments
        return (type(self), (self.best, self.error))
