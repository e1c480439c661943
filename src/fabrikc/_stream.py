"""Streaming many rows through a solver: chunks in, JSON Lines or CSV out, a progress bar on a
terminal, and the summary line on stderr (``solve --targets`` and ``track``)."""

from __future__ import annotations

import sys
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import BinaryIO

import numpy as np

from ._model import Robot
from ._output import Extra, csv_chunk, csv_header, jsonl_chunk, summary_line
from ._results import BatchResult
from ._targets import TargetChunk, ValidatedTargets

__all__ = ["OUTPUT_CHUNK", "ChunkSolver", "Solved", "solved_locally", "stream_rows", "Progress"]

#: Rows solved and written at a time (bounded memory, batches big enough).
OUTPUT_CHUNK = 16384

#: Solves one chunk: its results and the extra columns to write with them.
ChunkSolver = Callable[[TargetChunk], tuple[BatchResult, Extra]]


#: A chunk with its results and extra columns, as the writer takes them.
Solved = tuple[TargetChunk, BatchResult, Extra]


def solved_locally(targets: ValidatedTargets, solve_chunk: ChunkSolver) -> Iterator[Solved]:
    """Every chunk of ``targets`` (of :data:`OUTPUT_CHUNK` rows) solved here, in order."""
    for chunk in targets.chunks(OUTPUT_CHUNK):
        batch, extra = solve_chunk(chunk)
        yield chunk, batch, extra


def stream_rows(robot: Robot, targets: ValidatedTargets, name: str, fmt: str, degrees: bool, sink: BinaryIO,
                solved: Iterable[Solved], extra_names: Sequence[str] = ()) -> None:
    """Write every solved chunk's rows; the summary goes to stderr (counting jumps when
    ``jump`` is one of the extra columns)."""
    if targets.rows == 0:
        sys.stderr.write(f"fabrikc: {name}: a header and no rows: nothing to solve\n")
        return
    progress = Progress(targets.rows) if sys.stderr.isatty() else None
    converged = 0
    jumps = 0
    reasons: Counter[str] = Counter()
    if fmt == "csv":
        sink.write(csv_header(robot, degrees, extra_names))
    for chunk, batch, extra in solved:
        write = csv_chunk if fmt == "csv" else jsonl_chunk
        sink.write(write(batch, chunk.first_row, degrees, extra))
        converged += int(batch.converged.sum())
        jumps += sum(int(np.count_nonzero(values)) for key, values in extra if key == "jump")
        reasons.update(batch.reason_counts())
        if progress is not None:
            progress.update(chunk.first_row + chunk.positions.shape[0] - 1)
    if progress is not None:
        progress.close()
    line = summary_line(targets.rows, converged, dict(reasons))
    sys.stderr.write(line + (f", {jumps} jumps" if "jump" in extra_names else "") + "\n")


class Progress:
    """A one-line progress bar on stderr (only when stderr is a terminal)."""

    def __init__(self, total: int) -> None:
        self.total = max(total, 1)

    def update(self, done: int) -> None:
        bar = "#" * int(30 * done / self.total)
        sys.stderr.write(f"\rfabrikc: [{bar:<30}] {done}/{self.total} targets")
        sys.stderr.flush()

    def close(self) -> None:
        sys.stderr.write("\n")
