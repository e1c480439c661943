"""Python API of the solver: :func:`solve`, :func:`forward` and their results."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np
import numpy.typing as npt

from ._errors import InputError, UnreachableTarget
from ._baselines import METHOD_DLS, METHOD_JACOBIAN
from ._driver import I_DIR_ERR, I_ITER, I_LIMITS_OK, I_NHIST, I_POS_ERR, I_RESTARTS, I_TIP, N_INFO, pack_params, solve_packed
from ._kernels import METHOD_FABRIKC, METHOD_PAPER, forward_frames
from ._model import Configuration, Robot

__all__ = [
    "Method",
    "SolveResult",
    "ForwardResult",
    "forward",
    "solve",
    "DEFAULT_TOL",
    "DEFAULT_MAX_ITER",
    "DIRECTION_TOL",
]

#: ``"fabrikc"``: limits inside the phases, stall escape, Gauss–Newton finish (default).
#: ``"paper"``: the plain algorithm of Section III, limits checked only afterwards.
#: ``"jacobian"``: the paper's generalized-inverse Jacobian baseline (compiled).
#: ``"dls"``: damped least squares / Levenberg–Marquardt baseline (compiled).
Method = Literal["fabrikc", "paper", "jacobian", "dls"]
_METHOD_CODE = {"fabrikc": METHOD_FABRIKC, "paper": METHOD_PAPER, "jacobian": METHOD_JACOBIAN, "dls": METHOD_DLS}

DEFAULT_TOL = 1e-3
#: Iteration bound: reaching iterations, Gauss–Newton steps and escape iterations, over all restarts.
DEFAULT_MAX_ITER = 1000
#: A solution's tip direction must be within this angle (radians) of the target's.
DIRECTION_TOL = 1e-6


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
        return self.frames[-1]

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
    direction_error: float,
    within_limits: bool,
    restarts: int,
    method: str,
    configuration: Configuration,
    tip_position: np.ndarray,
    tip_direction: np.ndarray,
) -> dict[str, Any]:
    """The CLI's JSON solution object (one place for its fields, single and batch)."""
    return {
        "converged": bool(converged),
        "iterations": int(iterations),
        "position_error": float(position_error),
        "direction_error": float(direction_error),
        "within_limits": bool(within_limits),
        "restarts": int(restarts),
        "method": method,
        "configuration": configuration.to_list(),
        "tip": {"position": tip_position.tolist(), "direction": tip_direction.tolist()},
    }


class SolveResult:
    """The outcome of :func:`solve`, verified by independent forward kinematics.

    Read-only (a slotted class rather than a frozen dataclass: it is built on every
    call of the hot path, so its attributes are views computed on access).

    Attributes:
        converged: True only if the forward kinematics of ``configuration`` puts the
            tip within ``tol`` of the target position, within :data:`DIRECTION_TOL`
            of the target direction (when one was given), and every θ and length
            is inside the robot's limits.
        iterations: Reaching iterations, Gauss–Newton steps and escape iterations used
            (at most ``max_iter``).
        position_error: |p_tip - p*| of ``configuration``, robot units.
        direction_error: Angle between tip and target directions, radians
            (0.0 when the target has no direction).
        configuration: The returned configuration (the best one seen).
        tip_position, tip_direction: Tip pose of ``configuration``, shape (3,).
        within_limits: Whether every θ and length is inside its limits.
        restarts: Seeded restarts used (method ``"fabrikc"``).
        method: The method that produced it.
        history: Position error before the first and after every reaching
            iteration, when requested (``history=True``), else ``None``.
    """

    __slots__ = ("_robot", "_out", "_tol", "_method", "_has_history")

    def __init__(self, robot: Robot, out: np.ndarray, tol: float, method: str, has_history: bool) -> None:
        # out = [info (N_INFO) | configuration (n, 3) row-major | history], as the kernel wrote it
        out.setflags(write=False)
        self._robot = robot
        self._out = out
        self._tol = tol
        self._method = method
        self._has_history = has_history

    @property
    def converged(self) -> bool:
        out = self._out
        return bool(out[I_POS_ERR] <= self._tol and out[I_DIR_ERR] <= DIRECTION_TOL and out[I_LIMITS_OK] != 0.0)

    @property
    def iterations(self) -> int:
        return int(self._out[I_ITER])

    @property
    def position_error(self) -> float:
        return float(self._out[I_POS_ERR])

    @property
    def direction_error(self) -> float:
        return float(self._out[I_DIR_ERR])

    @property
    def within_limits(self) -> bool:
        return bool(self._out[I_LIMITS_OK] != 0.0)

    @property
    def restarts(self) -> int:
        return int(self._out[I_RESTARTS])

    @property
    def configuration(self) -> Configuration:
        n = self._robot.n_segments
        return Configuration._trusted(self._robot, self._out[N_INFO : N_INFO + 3 * n].reshape(n, 3))

    @property
    def tip_position(self) -> np.ndarray:
        return self._out[I_TIP : I_TIP + 3]

    @property
    def tip_direction(self) -> np.ndarray:
        return self._out[I_TIP + 3 : I_TIP + 6]

    @property
    def method(self) -> str:
        return self._method

    @property
    def history(self) -> np.ndarray | None:
        if not self._has_history:
            return None
        start = N_INFO + 3 * self._robot.n_segments
        return self._out[start : start + int(self._out[I_NHIST])]

    def __repr__(self) -> str:
        return (
            f"SolveResult(converged={self.converged}, iterations={self.iterations}, "
            f"position_error={self.position_error:.3g}, direction_error={self.direction_error:.3g}, "
            f"restarts={self.restarts}, method={self._method!r})"
        )

    def to_dict(self) -> dict[str, Any]:
        """The JSON solution object of the CLI."""
        return solution_object(
            self.converged, self.iterations, self.position_error, self.direction_error, self.within_limits,
            self.restarts, self._method, self.configuration, self.tip_position, self.tip_direction,
        )


def _read3(value: npt.ArrayLike, what: str) -> tuple[float, float, float]:
    """Three finite floats from a sequence or array (fast path for the per-call API)."""
    try:
        if type(value) is np.ndarray and value.shape == (3,):
            x, y, z = value.tolist()  # fast path: the usual call from numpy code
            x, y, z = float(x), float(y), float(z)
        else:
            a, b, c = value  # type: ignore[misc]
            x, y, z = float(a), float(b), float(c)
    except (TypeError, ValueError):
        size = np.size(value) if not isinstance(value, str) else len(value)
        raise InputError(f"{what} must be 3 numbers, got {size}") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise InputError(f"{what} must be finite, got {[x, y, z]}")
    return x, y, z


def _target_floats(position: npt.ArrayLike, direction: npt.ArrayLike | None) -> tuple[float, ...]:
    """The target as six Python floats (direction zeros when ``None``).

    Shapes are checked here; finiteness and the direction's norm in the kernel
    (cheaper), which reports them for :func:`_raise_input_fault`. Always floats,
    so that every call meets the same compiled version of the kernel.
    """
    if type(position) is np.ndarray and position.shape == (3,) and position.dtype.kind == "f":
        x, y, z = position.tolist()  # fast path: the usual call from numpy code
    else:
        x, y, z = _read3(position, "target position")
    if direction is None:
        return x, y, z, 0.0, 0.0, 0.0
    if type(direction) is np.ndarray and direction.shape == (3,) and direction.dtype.kind == "f":
        zx, zy, zz = direction.tolist()
    else:
        zx, zy, zz = _read3(direction, "target direction")
    return x, y, z, zx, zy, zz


def _pack_inputs(
    position: npt.ArrayLike, direction: npt.ArrayLike | None, tol: float, max_iter: int, code: int, default_start: bool
) -> np.ndarray:
    """The input array of ``trace_one``: [position, direction, has_dir, tol, max_iter, method, switch, default_start]."""
    target = np.array(_target_floats(position, direction))
    return np.concatenate((target, pack_params(direction is not None, tol, max_iter, code, default_start)))


def _raise_input_fault(code: int, target: Sequence[float]) -> None:
    """Turn the kernel's input-check code into the InputError it stands for (target: the six floats)."""
    if code == -1:
        raise InputError(f"target position must be finite, got {list(target[0:3])}")
    if code == -2:
        raise InputError(f"target direction must be finite, got {list(target[3:6])}")
    if code == -4:
        raise InputError("values must be finite", location="initial")
    raise InputError(f"target direction must be non-zero, got {list(target[3:6])}")


def _check_options(tol: Any, max_iter: Any, method: Any) -> int:
    code = _METHOD_CODE.get(method)
    if type(tol) is float and type(max_iter) is int and 0.0 < tol < math.inf and max_iter >= 0 and code is not None:
        return code  # the common case, checked cheaply
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise InputError(f"tol must be a positive number, got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 0:
        raise InputError(f"max_iter must be a non-negative integer, got {max_iter!r}")
    if code is None:
        raise InputError(f"unknown method {method!r} (one of {', '.join(get_args(Method))})")
    return code


def _as_configuration(robot: Robot, configuration: Any) -> Configuration:
    if isinstance(configuration, Configuration):
        if configuration.robot is not robot and configuration.robot != robot:
            raise InputError("configuration belongs to another robot", location="configuration")
        return configuration
    if isinstance(configuration, list) and (not configuration or isinstance(configuration[0], dict)):
        return Configuration.from_list(robot, configuration)
    return Configuration.from_array(robot, configuration)


def _initial_array(robot: Robot, initial: Any, *, check_finite: bool = True) -> np.ndarray:
    """The start configuration as the kernels take it: (n, 3) float64, C order, read-only.

    Always the same array type, so a user's start does not compile a second
    version of the kernels (read-only and writable arrays are different types).
    ``check_finite=False``: an (n, 3) float array is not checked for NaN and inf here
    (``solve_packed`` does it, and ``solve`` then raises the same error).
    """
    if initial is None:
        return robot.straight_array
    if type(initial) is Configuration and initial.robot is robot:
        return initial._rows  # fast path (a control loop's previous result): already checked, read-only
    if type(initial) is np.ndarray and initial.dtype == np.float64 and initial.shape == (robot.n_segments, 3):
        arr = initial.copy()  # fast path for an (n, 3) array: the same checks as Configuration's, cheaper
        if not check_finite or np.isfinite(arr).all():
            arr.setflags(write=False)
            return arr
    arr = _as_configuration(robot, initial).as_array()  # validates, with its error messages
    arr.setflags(write=False)
    return arr


def forward(robot: Robot, configuration: Configuration | Sequence[dict[str, Any]] | npt.ArrayLike) -> ForwardResult:
    """Forward kinematics, eqs. (1)–(2), of every segment end.

    Args:
        robot: The robot.
        configuration: A :class:`Configuration`, the JSON ``configuration`` list,
            or an (n, 3) array of rows ``[theta, delta, length]``.
    """
    cfg = _as_configuration(robot, configuration)
    frames = forward_frames(robot.table, robot.base, cfg.as_array())
    frames.setflags(write=False)
    return ForwardResult(frames)


def solve(
    robot: Robot,
    position: npt.ArrayLike,
    direction: npt.ArrayLike | None = None,
    *,
    initial: Configuration | Sequence[dict[str, Any]] | npt.ArrayLike | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    method: Method = "fabrikc",
    history: bool = False,
    strict: bool = False,
) -> SolveResult:
    """Solve the inverse kinematics for a tip position and pointing direction.

    Args:
        robot: The robot.
        position: Target tip position p*, shape (3,), robot units (world frame).
        direction: Target tip direction ẑ*, shape (3,), normalized here; ``None``
            leaves the tip direction free (position-only target).
        initial: Start configuration (the robot's current pose). Default: straight,
            its variable lengths (feeds, extensible segments) at one common fraction
            of their ranges such that the straight robot is as long as the target is
            far from the base (``default_start`` in ``_driver``). A start with a segment
            bent by 0.1 rad or more and its tip within a tenth of the robot's reach of
            the target (in a control loop, the last solution) goes to the Gauss–Newton
            finish at once.
        tol: Position tolerance ε, robot units (> 0).
        max_iter: Bound on all the work (k_max): reaching iterations, Gauss–Newton
            steps and the least-squares escape's iterations, over all restarts;
            ``iterations`` never exceeds it.
        method: ``"fabrikc"`` (default), ``"paper"`` (Section III as published), or the
            compiled baselines ``"jacobian"`` and ``"dls"``.
        history: Record the error per iteration in ``SolveResult.history``.
        strict: Raise :class:`UnreachableTarget` instead of returning a
            non-converged result.
    """
    code = _check_options(tol, max_iter, method)
    x, y, z, zx, zy, zz = target = _target_floats(position, direction)
    init = _initial_array(robot, initial, check_finite=False)
    out = np.empty(N_INFO + 3 * robot.n_segments + (max_iter + 1 if history else 0))
    fault = solve_packed(
        robot.kernel_blob, init, out, x, y, z, zx, zy, zz,
        0 if direction is None else 1, float(tol), int(max_iter), code, 1 if initial is None else 0,
    )
    if fault:
        if fault == -4:
            _as_configuration(robot, initial)  # raises, as for any configuration that is not finite
        _raise_input_fault(fault, target)
    result = SolveResult(robot, out, tol, method, history)
    if strict and not result.converged:
        raise UnreachableTarget(result, result.position_error)
    return result
