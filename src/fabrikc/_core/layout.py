"""Every flat form shared between Python and the kernels, each defined once here.

- the robot blob: the 4x4 base frame (rows 0–3, columns 0–3) over the robot table,
  one row per segment with the columns of :class:`Col`, then the shell band's K rows
  (``shell.shell_band``: columns 0 and 1; K in row 0, column 4);
- the solve parameters, indexed by :class:`Param`, and a clearing's, by :class:`ClearParam`;
- a solve's output: ``[info (Info) | configuration (n, 3) row-major | history]``;
- fault codes of the input checks (:class:`Fault`), with their messages beside them;
- a trace snapshot row: the joint chain ``[J (3m) | D (3(m+1)) | l (m) | L (m) | S (m+1)]``.

Each has its pack and unpack: Python's (numpy) here, the kernels' (``write_*`` /
``read_*``) compiled; the tests round-trip each of them.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np

from ._jit import inlined_kernel, kernel, leaf_kernel

__all__ = [
    "Kind",
    "Col",
    "N_COLS",
    "MethodCode",
    "Param",
    "N_PARAMS",
    "TargetKind",
    "TARGET_WIDTH",
    "ClearParam",
    "N_CLEAR_PARAMS",
    "ROLL_TOL",
    "Info",
    "N_INFO",
    "Unreachable",
    "UNREACHABLE_REASONS",
    "Fault",
    "FAULT_MESSAGES",
    "KernelInfo",
    "SolveOptions",
    "read_params",
    "SWITCH_FRACTION",
    "DIRECTION_TOL",
    "pack_blob",
    "unpack_blob",
    "pack_params",
    "pack_clear_params",
    "read_clear_params",
    "output_size",
    "output_configuration",
    "output_history",
    "split_output",
    "trace_width",
    "split_snapshot",
    "pack_snapshot",
    "fault_message",
    "write_info",
    "read_blob",
    "read_band",
    "write_snapshot",
    "read_snapshot",
]


class Kind(IntEnum):
    """Segment kinds in the robot table's ``KIND`` column."""

    CONTINUUM = 0
    RIGID = 1
    PRISMATIC = 2


class Col(IntEnum):
    """Columns of the robot table: one row per segment (angles in radians)."""

    KIND = 0
    LENGTH_MIN = 1
    LENGTH_MAX = 2
    BEND_WORK = 3  # the bend limit the solver works with: min(limit, LINK_CAP)
    BEND_LIMIT = 4  # the robot's own limit, as the solution check reads it


N_COLS = len(Col)


class MethodCode(IntEnum):
    """The solve methods as the kernels know them (``Method`` names them in Python)."""

    PAPER = 0
    FABRIKC = 1
    JACOBIAN = 2
    DLS = 3


class Param(IntEnum):
    """Solve parameters: one float array, as the batch and trace entries take them."""

    HAS_DIR = 0  # a TargetKind: 0 position, 1 and a direction, 2 a full pose
    TOL = 1  # position tolerance, robot units
    MAX_ITER = 2  # bound on all the work of a solve
    METHOD = 3  # a MethodCode
    SWITCH = 4  # fraction of the reach below which the Gauss–Newton finish is tried
    DEFAULT_START = 5  # 1: the start is the straight one, to be fitted to the target


N_PARAMS = len(Param)


class TargetKind(IntEnum):
    """What a target fixes (``Param.HAS_DIR``): the tip position, and its direction, and its roll."""

    POSITION = 0
    DIRECTION = 1
    POSE = 2  # the tip frame's whole rotation: ẑ* and the x axis x̂*


class ClearParam(IntEnum):
    """Parameters of clearing a solution off the obstacles (``clearing.clear_configuration``)."""

    KIND = 0  # the target's TargetKind
    GOAL = 1  # the clearance each segment's body is aimed to keep, robot units
    MARGIN = 2  # the clearance each segment's body must keep, robot units (≤ GOAL)
    TOL = 3  # position tolerance, robot units
    MAX_STEPS = 4  # bound on the Gauss–Newton steps


N_CLEAR_PARAMS = len(ClearParam)


#: Floats per target row, as the kernels take it: [p* (3) | ẑ* (3) | x̂* (3)] (zeros where unused).
TARGET_WIDTH = 9

#: Fraction of the robot's reach below which the Gauss–Newton finish is tried early.
SWITCH_FRACTION = 0.1
#: A solution's tip direction must be within this angle (radians) of the target's; with a full
#: pose, the rotation from the tip frame to the target's (the angle of R_tipᵀ R*) too.
DIRECTION_TOL = 1e-6
#: The roll the solver aims within (rad): half the tolerance, so that the rotation angle the
#: check measures (roll and direction errors together, by another computation) stays inside it.
ROLL_TOL = 0.5 * DIRECTION_TOL


class Info(IntEnum):
    """What a solve reports, at the head of its output array."""

    ITER = 0  # iterations: reaching, Gauss–Newton steps and escapes (or a Fault code < 0)
    RESTARTS = 1
    POLISH = 2  # Gauss–Newton steps among the iterations
    NHIST = 3  # entries of the history written (the start and every iteration, as far as there was room)
    POS_ERR = 4  # |p_tip - p*| by independent forward kinematics
    DIR_ERR = 5  # angle between tip and target directions (0 without a direction)
    LIMITS_OK = 6  # 1: every θ and length inside the robot's limits
    TIP = 7  # 7..9 tip position
    TIP_DIR = 10  # 10..12 tip direction
    UNREACHABLE = 13  # an Unreachable code: why no configuration can meet the target, where provable
    NTRACE = 14  # rows of the trace written
    ORI_ERR = 15  # angle of R_tipᵀ R* (rad) with a full-pose target (0 otherwise)
    TIP_X = 16  # 16..18 the tip frame's x axis


N_INFO = len(Info) + 6  # TIP, TIP_DIR and TIP_X hold three values each


class Unreachable(IntEnum):
    """Targets no configuration can meet, provably (``proofs``)."""

    NO = 0  # not proven unreachable
    BEYOND_REACH = 1  # farther from the base than the robot is long
    OUTSIDE_BENDING_LIMITS = 2  # a direction turned from the base axis by more than all bends together


#: The reason a result gives for each Unreachable code (NO: "not converged", when it did not converge).
UNREACHABLE_REASONS = {
    Unreachable.NO: "not converged",
    Unreachable.BEYOND_REACH: "beyond reach",
    Unreachable.OUTSIDE_BENDING_LIMITS: "outside the bending limits",
}


class Fault(IntEnum):
    """Input faults found by the compiled entry (reported in ``Info.ITER``)."""

    NONE = 0
    POSITION_NOT_FINITE = -1
    DIRECTION_NOT_FINITE = -2
    DIRECTION_ZERO = -3
    START_NOT_FINITE = -4
    ORIENTATION_NOT_FINITE = -5
    ORIENTATION_PARALLEL = -6


#: The message of each fault; ``{position}`` and ``{direction}`` are the target's values.
FAULT_MESSAGES = {
    Fault.POSITION_NOT_FINITE: "target position must be finite, got {position}",
    Fault.DIRECTION_NOT_FINITE: "target direction must be finite, got {direction}",
    Fault.DIRECTION_ZERO: "target direction must be non-zero, got {direction}",
    Fault.START_NOT_FINITE: "values must be finite",
    Fault.ORIENTATION_NOT_FINITE: "target orientation must be finite",
    Fault.ORIENTATION_PARALLEL: "target orientation's x axis must not be parallel to its direction",
}


class KernelInfo(NamedTuple):
    """What a solver kernel reports besides its configuration."""

    iterations: int
    restarts: int
    polish_steps: int
    n_hist: int  # entries of the history (and of the steps) written
    n_trace: int  # rows of the trace written
    proof: int  # an Unreachable code the solve found (NO when it found none)


class SolveOptions(NamedTuple):
    """The kernels' view of the solve parameters (Param)."""

    tol: float
    max_iter: int
    method: int  # a MethodCode
    switch: float


# ---------------------------------------------------------------------------
# Python side
# ---------------------------------------------------------------------------


def pack_blob(base: np.ndarray, table: np.ndarray, band: np.ndarray) -> np.ndarray:
    """The robot blob (4+n+K, N_COLS): the 4x4 base frame over the (n, N_COLS) table over the (K, 2) band."""
    n, k = table.shape[0], band.shape[0]
    blob = np.zeros((4 + n + k, N_COLS))
    blob[:4, :4] = base
    blob[0, 4] = k
    blob[4 : 4 + n] = table
    blob[4 + n :, :2] = band
    return blob


def unpack_blob(blob: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(base (4, 4), table (n, N_COLS), band (K, 2)) of a robot blob."""
    end = blob.shape[0] - int(blob[0, 4])
    return blob[:4, :4], blob[4:end], blob[end:, :2]


def pack_params(kind: int, tol: float, max_iter: int, method: int, default_start: bool) -> np.ndarray:
    """The parameter array (N_PARAMS,) of the batch and trace entries; kind: a TargetKind
    (a bool stands for POSITION or DIRECTION)."""
    params = np.empty(N_PARAMS)
    params[Param.HAS_DIR] = float(int(kind))
    params[Param.TOL] = tol
    params[Param.MAX_ITER] = max_iter
    params[Param.METHOD] = method
    params[Param.SWITCH] = SWITCH_FRACTION
    params[Param.DEFAULT_START] = 1.0 if default_start else 0.0
    return params


def pack_clear_params(kind: int, goal: float, margin: float, tol: float, max_steps: int) -> np.ndarray:
    """The parameter array (N_CLEAR_PARAMS,) of ``clearing.clear_configuration``; kind: a TargetKind."""
    params = np.empty(N_CLEAR_PARAMS)
    params[ClearParam.KIND] = float(int(kind))
    params[ClearParam.GOAL] = goal
    params[ClearParam.MARGIN] = margin
    params[ClearParam.TOL] = tol
    params[ClearParam.MAX_STEPS] = max_steps
    return params


def output_size(n: int, history: int = 0) -> int:
    """Length of a solve's output array for n segments and ``history`` history entries."""
    return N_INFO + 3 * n + history


def output_configuration(out: np.ndarray, n: int) -> np.ndarray:
    """The configuration (n, 3) view of a solve's output array."""
    return out[N_INFO : N_INFO + 3 * n].reshape(n, 3)


def output_history(out: np.ndarray, n: int) -> np.ndarray:
    """The history view of a solve's output array (as long as it had room for)."""
    return out[N_INFO + 3 * n :]


def split_output(out: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(info (N_INFO,), configuration (n, 3), history) views of a solve's output array."""
    return out[:N_INFO], output_configuration(out, n), output_history(out, n)


def trace_width(m: int) -> int:
    """Floats per trace snapshot row for m continuum segments."""
    return 9 * m + 4


def split_snapshot(row: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(J (m, 3), D (m+1, 3), l (m,), L (m,), S (m+1,)) views of a trace snapshot row."""
    d0 = 3 * m
    l0 = d0 + 3 * (m + 1)
    return row[:d0].reshape(m, 3), row[d0:l0].reshape(m + 1, 3), row[l0 : l0 + m], row[l0 + m : l0 + 2 * m], row[l0 + 2 * m : l0 + 3 * m + 1]


def pack_snapshot(J: np.ndarray, D: np.ndarray, l: np.ndarray, L: np.ndarray, S: np.ndarray) -> np.ndarray:
    """A trace snapshot row from the joint chain's arrays (the inverse of :func:`split_snapshot`)."""
    return np.concatenate((np.ravel(J), np.ravel(D), l, L, S)).astype(float)


def fault_message(code: int, position: list[float], direction: list[float]) -> str:
    """The message of a fault code (``Fault``), with the target's values filled in."""
    return FAULT_MESSAGES[Fault(code)].format(position=position, direction=direction)


# ---------------------------------------------------------------------------
# Kernel side
# ---------------------------------------------------------------------------


@inlined_kernel
def read_blob(blob):
    """(base (4, 4), table (n, N_COLS)) copies of a robot blob, as the solvers take them."""
    n = blob.shape[0] - 4 - int(blob[0, 4])
    base = np.empty((4, 4))
    table = np.empty((n, N_COLS))
    for r in range(4):
        for c in range(4):
            base[r, c] = blob[r, c]
    for i in range(n):
        for c in range(N_COLS):
            table[i, c] = blob[4 + i, c]
    return base, table


@inlined_kernel
def read_band(blob):
    """The shell band (K, 2) of a robot blob: a view, not a copy."""
    return blob[blob.shape[0] - int(blob[0, 4]) :, 0:2]


@leaf_kernel
def read_params(params):
    """(target kind (a TargetKind value), default_start, SolveOptions) of a parameter array (Param)."""
    opts = SolveOptions(params[Param.TOL], int(params[Param.MAX_ITER]), int(params[Param.METHOD]), params[Param.SWITCH])
    return int(params[Param.HAS_DIR]), params[Param.DEFAULT_START] != 0.0, opts


@leaf_kernel
def read_clear_params(params):
    """(kind (a TargetKind value), goal, margin, tol, max_steps) of a ClearParam array."""
    return (int(params[ClearParam.KIND]), params[ClearParam.GOAL], params[ClearParam.MARGIN], params[ClearParam.TOL],
            int(params[ClearParam.MAX_STEPS]))


@leaf_kernel
def write_info(info, kinfo, unreachable):
    """The solver's counts and the Unreachable code (``unreachable``, known before the solve,
    or the one the solve found) into the output's info (the check fills the rest)."""
    info[Info.ITER] = kinfo.iterations
    info[Info.RESTARTS] = kinfo.restarts
    info[Info.POLISH] = kinfo.polish_steps
    info[Info.NHIST] = kinfo.n_hist
    info[Info.NTRACE] = kinfo.n_trace
    info[Info.UNREACHABLE] = max(unreachable, kinfo.proof)


@leaf_kernel
def write_snapshot(trace, row, chain):
    """The joint chain into ``trace[row]`` (layout: :func:`split_snapshot`)."""
    m = chain.l.shape[0]
    o = 0
    for k in range(m):
        for c in range(3):
            trace[row, o] = chain.J[k, c]
            o += 1
    for k in range(m + 1):
        for c in range(3):
            trace[row, o] = chain.D[k, c]
            o += 1
    for k in range(m):
        trace[row, o] = chain.l[k]
        o += 1
    for k in range(m):
        trace[row, o] = chain.L[k]
        o += 1
    for g in range(m + 1):
        trace[row, o] = chain.S[g]
        o += 1


@kernel
def read_snapshot(trace, row, m):
    """(J (m, 3), D (m+1, 3), l (m,), L (m,), S (m+1,)) views of ``trace[row]`` (as split_snapshot)."""
    d0 = 3 * m
    l0 = d0 + 3 * (m + 1)
    r = trace[row]
    return (r[:d0].reshape((m, 3)), r[d0:l0].reshape((m + 1, 3)), r[l0 : l0 + m], r[l0 + m : l0 + 2 * m], r[l0 + 2 * m : l0 + 3 * m + 1])
