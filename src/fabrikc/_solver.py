"""The per-call API: :func:`solve` and :func:`forward`, and how their inputs reach the kernels."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ._avoid import DEFAULT_SEEDS, Prefer
from ._compiled import arrays_of
from ._core._jit import compile_notice
from ._core.entry import SOLVE_PACKED
from ._core.geometry import forward_frames
from ._core.layout import Fault, TargetKind, fault_message
from ._errors import InputError
from ._model import Configuration, Robot
from ._options import DEFAULT_MAX_ITER, Method, SolveOptions, check_options
from ._orientation import agreed_direction, rotation_of
from ._results import ForwardResult, SolveResult, UnreachableTarget
from ._scene import Obstacle, Scene

__all__ = ["solve", "forward", "as_configuration", "initial_array", "target_floats", "pose_floats", "target_kind", "target_values",
           "raise_input_fault", "solve_checked", "solve_values"]


def _read3(value: Any, what: str) -> tuple[float, float, float]:
    """Three finite floats from a sequence or array (fast path for the per-call API)."""
    try:
        if type(value) is np.ndarray and value.shape == (3,):
            x, y, z = value.tolist()  # fast path: the usual call from numpy code
            x, y, z = float(x), float(y), float(z)
        else:
            a, b, c = value
            x, y, z = float(a), float(b), float(c)
    except (TypeError, ValueError):
        size = np.size(value) if not isinstance(value, str) else len(value)
        raise InputError(f"{what} must be 3 numbers, got {size}") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise InputError(f"{what} must be finite, got {[x, y, z]}")
    return x, y, z


def target_floats(position: npt.ArrayLike, direction: npt.ArrayLike | None) -> tuple[float, ...]:
    """The target as six Python floats (direction zeros when ``None``).

    Shapes are checked here; finiteness and the direction's norm in the kernel
    (cheaper), which reports them for :func:`raise_input_fault`. Always floats,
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


def pose_floats(position: npt.ArrayLike, direction: npt.ArrayLike | None, orientation: npt.ArrayLike, method: str) -> tuple[float, ...]:
    """A full-pose target as nine floats [p*, ẑ*, x̂*] (the orientation checked, and the
    direction against it when given)."""
    if method != "fabrikc":
        raise InputError(f"orientation targets are solved by method 'fabrikc' only, got {method!r}")
    r00, _r01, r02, r10, _r11, r12, r20, _r21, r22 = rotation_of(orientation)
    if direction is not None:
        agreed_direction(direction, (r02, r12, r22))
    x, y, z, _zx, _zy, _zz = target_floats(position, None)
    return x, y, z, r02, r12, r22, r00, r10, r20


def target_kind(directions: Any, orientations: Any) -> int:
    """The TargetKind value of a target (or a batch's targets) with these directions and orientations."""
    if orientations is not None:
        return TargetKind.POSE.value
    return TargetKind.POSITION.value if directions is None else TargetKind.DIRECTION.value


def target_values(position: npt.ArrayLike, direction: npt.ArrayLike | None, orientation: npt.ArrayLike | None,
                  method: str) -> tuple[tuple[float, ...], int]:
    """The target as the kernels take it: nine floats [p*, ẑ*, x̂*] (zeros where not given:
    :func:`target_floats`, :func:`pose_floats`) and its TargetKind value."""
    if orientation is None:
        return (*target_floats(position, direction), 0.0, 0.0, 0.0), target_kind(direction, None)
    return pose_floats(position, direction, orientation, method), TargetKind.POSE.value


def raise_input_fault(code: int, target: Sequence[float]) -> None:
    """Raise the InputError a kernel's fault code stands for (target: the six floats)."""
    if code == Fault.START_NOT_FINITE:
        raise InputError(fault_message(code, [], []), location="initial")
    raise InputError(fault_message(code, list(target[0:3]), list(target[3:6])))


def as_configuration(robot: Robot, configuration: Any) -> Configuration:
    """A Configuration of ``robot`` from any of its accepted forms (checked)."""
    if isinstance(configuration, Configuration):
        if configuration.robot is not robot and configuration.robot != robot:
            raise InputError("configuration belongs to another robot", location="configuration")
        return configuration
    if isinstance(configuration, list) and (not configuration or isinstance(configuration[0], dict)):
        return Configuration.from_list(robot, configuration)
    return Configuration.from_array(robot, configuration)


def initial_array(robot: Robot, initial: Any, *, check_finite: bool = True) -> np.ndarray:
    """The start configuration as the kernels take it: (n, 3) float64, C order, read-only.

    Always the same array type, so a user's start does not compile a second
    version of the kernels (read-only and writable arrays are different types).
    ``check_finite=False``: an (n, 3) float array is not checked for NaN and inf here
    (the per-call entry does it, and ``solve`` then raises the same error).
    """
    if initial is None:
        return arrays_of(robot).straight
    if isinstance(initial, SolveResult):
        initial = initial.configuration  # a previous result: its configuration
    if type(initial) is Configuration and initial.robot is robot:
        return initial._rows  # fast path (a control loop's previous result): already checked, read-only
    if type(initial) is np.ndarray and initial.dtype == np.float64 and initial.shape == (robot.n_segments, 3):
        arr = initial.copy()  # fast path for an (n, 3) array: the same checks as Configuration's, cheaper
        if not check_finite or np.isfinite(arr).all():
            arr.setflags(write=False)
            return arr
    arr = as_configuration(robot, initial).as_array()  # validates, with its error messages
    arr.setflags(write=False)
    return arr


def forward(robot: Robot, configuration: Configuration | Sequence[dict[str, Any]] | npt.ArrayLike) -> ForwardResult:
    """Forward kinematics, eqs. (1)–(2), of every segment end.

    Args:
        robot: The robot.
        configuration: A :class:`Configuration`, the JSON ``configuration`` list,
            or an (n, 3) array of rows ``[theta, delta, length]``.
    """
    cfg = as_configuration(robot, configuration)
    arrays = arrays_of(robot)
    frames = forward_frames(arrays.table, arrays.base, cfg._rows)
    frames.setflags(write=False)
    return ForwardResult(frames)


def _solved_among(robot: Robot, position: Any, direction: Any, among: tuple[Any, float, int, Prefer], options: dict[str, Any],
                  strict: bool) -> SolveResult:
    """``solve`` with ``obstacles=``: ``among`` is (obstacles, margin, seeds, prefer) (``_avoid``)."""
    from ._avoid import solve_among

    obstacles, margin, seeds, prefer = among
    cleared = solve_among(robot, position, direction, obstacles, margin, seeds, options, prefer)
    if strict and not cleared.converged:
        raise UnreachableTarget(cleared, cleared.position_error)
    return cleared


def _raise_fault(robot: Robot, initial: Any, fault: int, target: Sequence[float]) -> None:
    """Raise the error of a per-call entry's fault code (a start that is not finite as any
    configuration that is not finite)."""
    if fault == Fault.START_NOT_FINITE:
        as_configuration(robot, initial)  # raises
    raise_input_fault(fault, target)


def solve_values(robot: Robot, target: tuple[tuple[float, ...], int], opts: SolveOptions, initial: Any, history: bool) -> SolveResult:
    """:func:`solve` of a target as :func:`target_values` gives it, by checked options
    (``check_options``), from ``initial`` as ``solve`` takes it (checked here; ``None``: the
    default start)."""
    init = arrays_of(robot).straight if initial is None else initial_array(robot, initial, check_finite=False)
    return _solved_packed(robot, (init, 1 if initial is None else 0), target, opts, history, initial)


def solve_checked(robot: Robot, start: np.ndarray, target: tuple[tuple[float, ...], int], opts: SolveOptions, history: bool) -> SolveResult:
    """:func:`solve` from ``start`` (n, 3), read-only (``initial_array``), of a target as
    :func:`target_values` gives it, by checked options (``check_options``), without checking
    them again: the search among obstacles restarts a query from its seeds this way, once the
    query's first :func:`solve` has checked its target and options (and so compiled or loaded
    the kernel) and the seeds are configurations inside the limits."""
    return _solved_packed(robot, (start, 0), target, opts, history, start)


def _solved_packed(robot: Robot, start: tuple[np.ndarray, int], target: tuple[tuple[float, ...], int], opts: SolveOptions, history: bool,
                   initial: Any) -> SolveResult:
    """The per-call entry (``SOLVE_PACKED``) from a start as the kernels take it and whether it is
    the default one; ``initial``: the caller's start, named in a fault's error."""
    (x, y, z, zx, zy, zz, xx, xy, xz), kind = target
    tol, max_iter, method, code = opts
    init, default = start
    arrays = arrays_of(robot)
    out = np.empty(arrays.out_size + (max_iter + 1 if history else 0))
    kernel = SOLVE_PACKED[code]
    if kernel.overloads:
        fault = kernel(arrays.blob, init, out, x, y, z, zx, zy, zz, xx, xy, xz, kind, tol, max_iter, code, default)
    else:  # the first call in this process: numba loads the cached machine code, or compiles it
        with compile_notice("solver"):
            fault = kernel(arrays.blob, init, out, x, y, z, zx, zy, zz, xx, xy, xz, kind, tol, max_iter, code, default)
    if fault:
        _raise_fault(robot, initial, fault, target[0])
    return SolveResult(robot, out, tol, method, history, kind != 0, kind == 2)


def solve(
    robot: Robot,
    position: npt.ArrayLike,
    direction: npt.ArrayLike | None = None,
    *,
    initial: SolveResult | Configuration | Sequence[dict[str, Any]] | npt.ArrayLike | None = None,
    tol: float | None = None,
    max_iter: int = DEFAULT_MAX_ITER,
    method: Method = "fabrikc",
    history: bool = False,
    strict: bool = False,
    obstacles: Scene | Sequence[Obstacle] | None = None,
    margin: float = 0.0,
    seeds: int = DEFAULT_SEEDS,
    prefer: Prefer = "start",
    orientation: npt.ArrayLike | None = None,
) -> SolveResult:
    """Solve the inverse kinematics for a tip position and pointing direction.

    Args:
        robot: The robot.
        position: Target tip position p*, shape (3,), robot units (world frame).
        direction: Target tip direction ẑ*, shape (3,), normalized here; ``None``
            leaves the tip direction free (position-only target).
        orientation: Target tip frame R* (a full pose): a 3×3 rotation matrix (the tip
            frame's axes in world coordinates, as columns) or a unit quaternion (w, x, y, z),
            scalar first. ``converged`` then also requires the angle of R_tipᵀ R* to be
            ≤ 1e-6 rad (``orientation_error``). A ``direction`` given too must be its z axis.
            Method ``"fabrikc"`` only.
        initial: Start configuration (the robot's current pose; a previous
            :class:`SolveResult` stands for its configuration). Default: straight,
            its variable lengths (feeds, extensible segments) at one common fraction
            of their ranges such that the straight robot is as long as the target is
            far from the base. A start with a segment bent by 0.1 rad or more and its
            tip within a tenth of the robot's reach of the target (in a control loop,
            the last solution) goes to the Gauss–Newton finish at once.
        tol: Position tolerance ε, robot units (> 0); default 1e-3 mm in the robot's units
            (``DEFAULT_TOL``, ``Robot.units``).
        max_iter: Bound on all the work (k_max): reaching iterations, Gauss–Newton
            steps and the least-squares escape's iterations, over all restarts;
            ``iterations`` never exceeds it.
        method: ``"fabrikc"`` (default), ``"paper"`` (Section III as published), or the
            compiled baselines ``"jacobian"`` and ``"dls"``.
        history: Record the error per iteration in ``SolveResult.history``.
        strict: Raise :class:`UnreachableTarget` instead of returning a
            non-converged result.
        obstacles: A :class:`Scene` (any units) or obstacles in robot units: ``converged``
            then also requires the body (each segment's ``radius`` around its backbone) to
            clear them by ``margin``; the result carries ``clearance``; a target met only in
            collision is "in collision", with the clearest configuration. A solution that
            collides is followed by restarts from the robot's seed bank (``_avoid``).
        margin: The clearance required, robot units (kept apart from the body radius).
        seeds: Restarts (within ``max_iter``) after the start's solution collides (the
            solve from the start may then use a quarter of ``max_iter``).
        prefer: Among obstacles, which clear solution to return: ``"start"`` the first found
            (the caller's start first, the default), ``"clearance"`` the one of most clearance,
            ``"least_bend"`` the one of least Σθ², both over every seed within ``max_iter``.
    """
    if obstacles is not None:
        options = {"initial": initial, "tol": tol, "max_iter": max_iter, "method": method, "history": history, "orientation": orientation}
        return _solved_among(robot, position, direction, (obstacles, margin, seeds, prefer), options, strict)
    opts = check_options(tol, max_iter, method, arrays_of(robot).default_tol)
    result = solve_values(robot, target_values(position, direction, orientation, opts[2]), opts, initial, history)
    if strict and not result.converged:
        raise UnreachableTarget(result, result.position_error)
    return result
