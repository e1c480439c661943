"""``--scheduler ADDRESS``: the command line's rows solved on a Dask cluster, in row order,
with a bounded number of chunks in flight."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

from ._batch import batch_result, target_rows
from ._cluster import iter_rows_on, warm_workers
from ._compiled import arrays_of
from ._core.layout import pack_params
from ._errors import InputError
from ._model import Robot
from ._options import check_options
from ._solver import initial_array
from ._stream import OUTPUT_CHUNK, Solved
from ._targets import ValidatedTargets

__all__ = ["connect", "solved_on_cluster"]


@contextlib.contextmanager
def connect(address: str) -> Iterator[Any]:
    """A ``distributed.Client`` of the scheduler at ``address``, or a one-line error."""
    try:
        from distributed import Client
    except ImportError:
        raise InputError("--scheduler needs the dask extra: pip install 'fabrikc[dask]'", location="--scheduler") from None
    try:
        client = Client(address, timeout="10s")  # type: ignore[no-untyped-call]
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"cannot reach the scheduler at {address}: {exc}", location="--scheduler") from None
    with client:
        yield client


@contextlib.contextmanager
def solved_on_cluster(address: str, robot: Robot, targets: ValidatedTargets, options: dict[str, Any]) -> Iterator[Iterator[Solved]]:
    """Every chunk of ``targets`` solved on the cluster at ``address``, in row order."""
    arrays = arrays_of(robot)
    tol, max_iter, method, code = check_options(options["tol"], options["max_iter"], options["method"], arrays.default_tol)
    initial = options["initial"]
    start = initial_array(robot, initial)
    with connect(address) as client:
        has_dir = targets.has_directions or targets.has_orientations
        params = pack_params(2 if targets.has_orientations else int(has_dir), tol, max_iter, code, initial is None)
        warm_workers(client, arrays.blob, start, params)

        def solved() -> Iterator[Solved]:
            meta = []

            def rows() -> Iterator[Any]:
                for chunk in targets.chunks(OUTPUT_CHUNK):
                    meta.append(chunk)
                    yield target_rows(chunk.positions, chunk.directions, chunk.orientations)

            for k, (cfg, info) in enumerate(iter_rows_on(client, arrays.blob, rows(), start, params)):
                yield meta[k], batch_result(robot, cfg, info, tol, method, has_dir, targets.has_orientations), ()

        yield solved()
