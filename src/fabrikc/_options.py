"""The solve options, each defined once: methods, tolerances, bounds, and when a solution counts.

``solve``, ``solve_batch`` and ``trace`` validate their options here (:func:`check_options`)
and judge convergence by :func:`is_converged`; the CLI and the benchmarks read the methods
from :data:`Method`.
"""

from __future__ import annotations

import math
from typing import Any, Literal, get_args

import numpy as np

from ._core.layout import DIRECTION_TOL, Info, MethodCode
from ._errors import InputError

__all__ = [
    "Method",
    "METHODS",
    "Rank",
    "RANKS",
    "Prefer",
    "PREFER",
    "DEFAULT_TOL",
    "DEFAULT_MAX_ITER",
    "DIRECTION_TOL",
    "default_tol",
    "SolveOptions",
    "check_options",
    "with_max_iter",
    "is_converged",
    "converged_rows",
]

#: ``"fabrikc"``: limits inside the phases, stall escapes, Gauss–Newton finish (default).
#: ``"paper"``: the plain algorithm of Section III, limits checked only afterwards.
#: ``"jacobian"``: the paper's generalized-inverse Jacobian baseline (compiled).
#: ``"dls"``: damped least squares / Levenberg–Marquardt baseline (compiled).
Method = Literal["fabrikc", "paper", "jacobian", "dls"]

#: The method names, in the order of :data:`Method`.
METHODS: tuple[str, ...] = get_args(Method)

#: How ``solve_all`` ranks its solutions: nearest the start first, least bending (Σθ²) first,
#: or (among obstacles) most clearance first.
Rank = Literal["start", "least_bend", "clearance"]
RANKS: tuple[str, ...] = get_args(Rank)

#: Which clear solution a solve among obstacles returns (``solve(..., prefer=)``): the first
#: found (the caller's start first), the one of most clearance, or the one of least Σθ².
Prefer = Literal["start", "clearance", "least_bend"]
PREFER: tuple[str, ...] = get_args(Prefer)

_CODE = {name: int(MethodCode[name.upper()]) for name in METHODS}

#: The default position tolerance ε: 1e-3 mm, applied in the robot's units (a robot in metres
#: gets 1e-6). An explicit ``tol`` is in the robot's units.
DEFAULT_TOL = 1e-3
#: Iteration bound: reaching iterations, Gauss–Newton steps and escape iterations, over all restarts.
DEFAULT_MAX_ITER = 1000


def default_tol(mm_per_unit: float) -> float:
    """The default tolerance (:data:`DEFAULT_TOL` millimetres) in units of ``mm_per_unit`` mm."""
    return DEFAULT_TOL / mm_per_unit


#: Checked options of a solve: (tol, max_iter, method, code), code the method's
#: layout.MethodCode. A plain tuple: a NamedTuple costs 0.6 µs to build, 5 % of a call.
SolveOptions = tuple[float, int, Method, int]


def check_options(tol: Any, max_iter: Any, method: Any, default: float) -> SolveOptions:
    """The options, checked, with one-line errors naming the option; ``tol=None`` is ``default``
    (:func:`default_tol` of the robot's units)."""
    code = _CODE.get(method) if isinstance(method, str) else None
    if tol is None:
        tol = default
    if type(tol) is float and type(max_iter) is int and 0.0 < tol < math.inf and max_iter >= 0 and code is not None:
        return tol, max_iter, method, code  # the common case, checked cheaply
    if isinstance(tol, bool) or not isinstance(tol, (int, float, np.integer, np.floating)) or not (math.isfinite(tol) and tol > 0):
        raise InputError(f"tol must be a positive number, got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 0:
        raise InputError(f"max_iter must be a non-negative integer, got {max_iter!r}")
    if code is None:
        raise InputError(f"unknown method {method!r} (one of {', '.join(METHODS)})")
    return float(tol), int(max_iter), method, code


def with_max_iter(opts: SolveOptions, max_iter: int) -> SolveOptions:
    """Checked options with another budget (``max_iter`` ≥ 0, a part of a checked one)."""
    return opts[0], max_iter, opts[2], opts[3]


def is_converged(position_error: Any, direction_error: Any, within_limits: Any, tol: float, orientation_error: Any = 0.0) -> Any:
    """The one convergence rule, for one solution (floats and a bool) or many (arrays):
    the tip within ``tol`` of the target, its direction within :data:`DIRECTION_TOL`
    (0 when the target has none), with a full pose the angle of R_tipᵀ R* within it too
    (0 otherwise), and every θ and length inside its limits."""
    return (position_error <= tol) & (direction_error <= DIRECTION_TOL) & (orientation_error <= DIRECTION_TOL) & within_limits


def converged_rows(info: np.ndarray, tol: float) -> np.ndarray:
    """:func:`is_converged` of the kernels' verified info rows (N, N_INFO): (N,) bool."""
    return np.asarray(is_converged(info[:, Info.POS_ERR], info[:, Info.DIR_ERR], info[:, Info.LIMITS_OK] != 0.0, tol, info[:, Info.ORI_ERR]))
