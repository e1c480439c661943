"""The entries for many target rows: a batch in parallel, a path in order.

A batch runs in :func:`solve_many`, whose ``prange`` loop hands chunks of rows to
:func:`solve_range`, a separately compiled entry that it calls through a function pointer.
numba's parallel lowering optimizes and compiles the body of a ``prange`` loop four times
(the loop body, two wrappers around it, the kernel around them), each time with every
function the body calls linked in; called through a pointer, the solver is compiled once,
in ``solve_range``, and the parallel kernel is a loop of calls. :func:`solve_rows` is the
Python side: it compiles ``solve_many`` for its one signature and runs it.

A path runs in :func:`solve_chain`, one serial loop, each row from the last converged
solution before it.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple, cast

import numba
import numpy as np
from numba import prange, types

from ._jit import entry_kernel, inlined_kernel, parallel_kernel
from .arrays import copy2
from .entry import info_converged, path_row, path_space, solve_row
from .layout import Param
from .problem import Outputs, view_of

Array = np.ndarray

__all__ = ["solve_rows", "solve_range", "solve_many", "solve_chain", "chain_row", "path_loop", "PathLoop", "RANGE_SIGNATURE", "MANY_SIGNATURE", "ROW_CHUNK"]

#: The most rows per call of :func:`solve_range` (each call sets up its empty outputs once);
#: fewer when that would leave a thread without rows (``solve_all``'s rounds of 16).
ROW_CHUNK = 64

_F1 = types.Array(types.float64, 1, "C")
_F2 = types.Array(types.float64, 2, "C")
_F3 = types.Array(types.float64, 3, "C")
_BLOB = types.Array(types.float64, 2, "C", readonly=True)
#: solve_range(blob, targets, starts, params, cfg_out, info_out, lo, hi) -> 0.
RANGE_SIGNATURE = types.int64(_BLOB, _F2, _F3, _F1, _F3, _F2, types.int64, types.int64)
#: solve_many(solve_range, blob, targets, starts, params, cfg_out, info_out, chunk).
MANY_SIGNATURE = (types.FunctionType(RANGE_SIGNATURE), *RANGE_SIGNATURE.args[:6], types.int64)


@entry_kernel
def solve_range(blob: Array, targets: Array, starts: Array, params: Array, cfg_out: Array, info_out: Array, lo: int, hi: int) -> int:
    """Rows lo..hi-1 of a batch: target row j (TARGET_WIDTH,) from starts[j % S] (starts
    (S, n, 3): one start for all, or one per row as ``solve_all`` gives them) into cfg_out[j]
    (n, 3) and info_out[j] (N_INFO,), by the method that params (N_PARAMS,) name. Returns 0."""
    robot = view_of(blob)
    hist = np.empty(0)
    trace = np.empty((0, 1))
    steps = np.empty((0, robot.table.shape[0], 3))
    for j in range(lo, hi):
        solve_row(robot, targets[j], starts[j % starts.shape[0]], params, Outputs(cfg_out[j], hist, trace, steps), info_out[j])
    return 0


@parallel_kernel
def solve_many(solve: Any, blob: Array, targets: Array, starts: Array, params: Array, cfg_out: Array, info_out: Array, chunk: int) -> None:
    """All rows of a batch, in chunks of ``chunk`` rows over numba's threads: ``solve`` is
    :func:`solve_range`."""
    n = targets.shape[0]
    for c in prange((n + chunk - 1) // chunk):
        lo = np.int64(c) * chunk
        solve(blob, targets, starts, params, cfg_out, info_out, lo, np.int64(min(lo + chunk, n)))


def solve_rows(blob: Array, targets: Array, starts: Array, params: Array, cfg_out: Array, info_out: Array) -> None:
    """Solve checked target rows (N, TARGET_WIDTH) into cfg_out (N, n, 3) and info_out
    (N, N_INFO), in parallel; row j from starts[j % S] (S, n, 3). Rows are independent."""
    for out, ndim in ((cfg_out, 3), (info_out, 2)):
        if out.ndim != ndim or out.dtype != np.float64 or not (out.flags.c_contiguous and out.flags.writeable):
            raise ValueError(f"solve_rows writes into writable C-ordered float64 arrays of {ndim} dimensions, got {out.dtype} {out.shape}")
    run, pointer = _compiled_pair()  # its entry point reads arrays by the compiled signature, unchecked
    chunk = max(1, min(ROW_CHUNK, targets.shape[0] // (2 * numba.get_num_threads())))
    run(pointer, _frozen(blob), _c(targets, 2), _c(starts, 3), _c(params, 1), cfg_out, info_out, chunk)


class _Pointer(NamedTuple):
    """A compiled function's C-callable address, in the protocol by which numba passes it to
    another compiled function as an argument (``__wrapper_address__``)."""

    address: int

    def __wrapper_address__(self) -> int:
        return self.address


@functools.cache
def _compiled_pair() -> tuple[Any, _Pointer]:
    """solve_many compiled (or loaded) for its one signature, and solve_range's address: found
    once per process, as numba's own lookups of both cost about 75 µs a call (a third of a
    ``solve_all`` round of 16 rows)."""
    run = cast(Any, solve_many).compile(MANY_SIGNATURE)
    result = cast(Any, solve_range).get_compile_result(RANGE_SIGNATURE)
    return run, _Pointer(result.library.get_pointer_to_function(result.fndesc.llvm_cfunc_wrapper_name))


def _frozen(blob: Array) -> Array:
    """A read-only C-ordered float64 array of the blob's values (a robot's own blob is one already)."""
    if blob.ndim != 2:
        raise ValueError(f"solve_rows reads a robot blob of 2 dimensions, got shape {blob.shape}")
    if blob.flags.writeable or not blob.flags.c_contiguous or blob.dtype != np.float64:
        blob = np.array(blob, dtype=np.float64, order="C")
        blob.setflags(write=False)
    return blob


def _c(arr: Array, ndim: int) -> Array:
    """A writable C-ordered float64 array of arr's values (arr itself where it is one)."""
    if arr.ndim != ndim:
        raise ValueError(f"solve_rows reads arrays of {ndim} dimensions here, got shape {arr.shape}")
    if arr.dtype == np.float64 and arr.flags.c_contiguous and arr.flags.writeable:
        return arr
    return np.array(arr, dtype=np.float64, order="C")


@entry_kernel
def solve_chain(blob: Array, targets: Array, start: Array, params: Array, cfg_out: Array, info_out: Array) -> None:
    """A path: checked target rows (N, TARGET_WIDTH) in order into cfg_out (N, n, 3) and
    info_out (N, N_INFO), each from the last converged solution before it (until one
    converges, from start (n, 3) as params say), as a control loop follows it."""
    robot = view_of(blob)
    loop = path_loop(robot.table, start, params)
    for j in range(targets.shape[0]):
        chain_row(robot, targets[j], loop, cfg_out[j], info_out[j])


class PathLoop(NamedTuple):
    """A path's loop as it goes: a waypoint's empty records (history, trace, steps), the last
    converged solution (n, 3), the path's params as they stand (N_PARAMS,), the tracker's space
    (``entry.path_space``)."""

    hist: Array
    trace: Array
    steps: Array
    current: Array
    given: Array
    ts: Any


@inlined_kernel
def path_loop(table, start, params):
    """The PathLoop of a path from ``start`` (n, 3) by ``params`` (copies of both)."""
    return PathLoop(np.empty(0), np.empty((0, 1)), np.empty((0, table.shape[0], 3)), start.copy(), params.copy(), path_space(table))


@inlined_kernel
def chain_row(robot, target, loop, cfg, info):
    """One waypoint of a path (``entry.path_row``) for a robot (problem.RobotView) from ``loop.current``, the last converged
    solution, into cfg (n, 3) and info (N_INFO,); where it converges, its solution becomes
    ``loop.current`` and ``loop.given`` no longer asks for the default start."""
    path_row(robot, target, loop.current, loop.given, Outputs(cfg, loop.hist, loop.trace, loop.steps), info, loop.ts)
    if info_converged(info, loop.given[Param.TOL]):
        copy2(loop.current, cfg)
        loop.given[Param.DEFAULT_START] = 0.0
