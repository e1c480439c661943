"""Batches on a Dask cluster (the ``dask`` extra): chunks of targets solved on the workers and
gathered in row order, bit-identical to the local run.

Each worker solves a chunk with the same compiled kernel as ``solve_batch`` locally (rows
are independent, so the split changes no bit). numba's parallel kernels must not be entered
by two threads of one process at once (its ``workqueue`` threading layer aborts the process),
so a chunk takes a process-wide lock and runs on one numba thread: use process workers with
one thread each, one per core (``LocalCluster(processes=True, threads_per_worker=1)``); a
worker with more threads is safe but runs its chunks one at a time.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np

from ._core.layout import N_INFO, TARGET_WIDTH

__all__ = ["CHUNK_ROWS", "solve_rows_on", "iter_rows_on", "warm_workers"]

#: Rows per task: big enough that a task's overhead (about a millisecond) is small.
CHUNK_ROWS = 65536

# One chunk at a time per worker process (see the module docstring): a process-wide lock is
# the only way to guard a process-wide resource, numba's thread pool.
_KERNEL_LOCK = threading.Lock()


def _solve_chunk(blob: np.ndarray, targets: np.ndarray, start: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The task a worker runs: (configurations, infos) of a chunk of target rows."""
    import numba

    from ._core.rows import solve_rows

    n_segments = start.shape[0]
    cfg = np.empty((targets.shape[0], n_segments, 3))
    info = np.empty((targets.shape[0], N_INFO))
    with _KERNEL_LOCK:
        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            solve_rows(blob, targets, start[None], params, cfg, info)
        finally:
            numba.set_num_threads(threads)
    return cfg, info


def _warm(blob: np.ndarray, start: np.ndarray, params: np.ndarray) -> bool:
    """Load (or compile) the kernels on a worker before the first chunk."""
    target = np.zeros((1, TARGET_WIDTH))
    target[0, 2] = 1.0
    _solve_chunk(blob, target, start, params)
    return True


def warm_workers(client: Any, blob: np.ndarray, start: np.ndarray, params: np.ndarray) -> None:
    """Run the kernels once on every worker (their machine code loaded before the timing starts)."""
    client.run(_warm, blob, start, params)


def iter_rows_on(client: Any, blob: np.ndarray, chunks: Iterable[np.ndarray], start: np.ndarray, params: np.ndarray,
                 window: int | None = None) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """(configurations, infos) of every chunk of target rows, in order, solved on the cluster
    with at most ``window`` chunks in flight (bounded memory; default: two per worker thread)."""
    if window is None:
        window = max(2, 2 * sum(client.nthreads().values()))
    # A fresh key per call (hash=False): a content-hashed key scattered again just after the
    # previous call released it can be dropped by the scheduler's late release ("lost
    # dependencies"), which is what two back-to-back batches of one robot do.
    blob_f, start_f = client.scatter([blob, start], broadcast=True, hash=False)
    pending: deque[Any] = deque()
    for rows in chunks:
        pending.append(client.submit(_solve_chunk, blob_f, rows, start_f, params, pure=False))
        if len(pending) >= window:
            yield pending.popleft().result()
    while pending:
        yield pending.popleft().result()


def solve_rows_on(client: Any, blob: np.ndarray, targets: np.ndarray, start: np.ndarray, params: np.ndarray,
                  chunk_rows: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(configurations (N, n, 3), infos (N, N_INFO)) of target rows (N, TARGET_WIDTH) solved on the cluster,
    in chunks of ``chunk_rows`` (default :data:`CHUNK_ROWS`)."""
    chunk_rows = CHUNK_ROWS if chunk_rows is None else chunk_rows
    warm_workers(client, blob, start, params)
    n = targets.shape[0]
    cfg = np.empty((n, start.shape[0], 3))
    info = np.empty((n, N_INFO))
    chunks = (targets[i : i + chunk_rows] for i in range(0, n, chunk_rows))
    row = 0
    for c, f in iter_rows_on(client, blob, chunks, start, params):
        cfg[row : row + c.shape[0]] = c
        info[row : row + c.shape[0]] = f
        row += c.shape[0]
    return cfg, info


def is_client(client: Any) -> bool:
    """Whether ``client`` is a ``distributed.Client`` (without importing distributed)."""
    import sys

    distributed = sys.modules.get("distributed")
    return distributed is not None and isinstance(client, distributed.Client)
