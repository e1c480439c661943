"""Target files (CSV): one target per row, read in chunks with bounded memory.

Headers: ``x,y,z`` (position only), ``x,y,z,dx,dy,dz`` (with the tip direction) or
``x,y,z,qw,qx,qy,qz`` (a full pose: the tip frame's quaternion, scalar first). A chunk
of plain numbers is parsed as one JSON array by orjson (3-4x faster than numpy's loadtxt,
which took a fifth of ``solve --targets``), anything else (blank lines, ``+1``, ``.5``) by
loadtxt, and a chunk with a bad cell is read again row by row to name the row and the column. Rows are numbered from 1, the header and blank lines not counted. ``-`` reads
standard input. :func:`validated_targets` checks a whole file before anything is solved.
"""

from __future__ import annotations

import contextlib
import csv
import difflib
import io
import itertools
import math
import os
import sys
import tempfile
from collections.abc import Iterator
from typing import BinaryIO, NamedTuple

import numpy as np
import orjson

from ._errors import InputError

__all__ = ["TargetHeader", "TargetChunk", "iter_target_chunks", "ValidatedTargets", "validated_targets"]

#: Rows per chunk: memory stays bounded (and a chunk is a good batch for the solver).
CHUNK_ROWS = 65536


class TargetHeader:
    """The accepted CSV headers."""

    POSE = ("x", "y", "z", "dx", "dy", "dz")
    POSITION = ("x", "y", "z")
    ORIENTED = ("x", "y", "z", "qw", "qx", "qy", "qz")
    ALL = (POSE, POSITION, ORIENTED)


class TargetChunk(NamedTuple):
    positions: np.ndarray  # (k, 3)
    directions: np.ndarray | None  # (k, 3), or None for position-only targets
    first_row: int  # the row number of positions[0]
    orientations: np.ndarray | None = None  # (k, 4) quaternions (w, x, y, z) of full poses, or None


def _header(first: list[str] | None, source: str) -> tuple[str, ...]:
    if first is None:
        raise InputError("empty file (expected header x,y,z,dx,dy,dz)", source=source)
    header = tuple(c.strip().lower() for c in first)
    if header in TargetHeader.ALL:
        return header
    known = TargetHeader.POSE + TargetHeader.ORIENTED[3:]
    for col in header:
        if col not in known:
            near = difflib.get_close_matches(col, known, n=1, cutoff=0.5)
            if near:
                raise InputError(f"unknown column {col!r} (did you mean {near[0]}?)", source=source, location="header")
    raise InputError(f"header must be x,y,z,dx,dy,dz or x,y,z or x,y,z,qw,qx,qy,qz, got {','.join(first)}", source=source, location="header")


def _parse_row(row: list[str], header: tuple[str, ...], rowno: int, source: str) -> list[float]:
    """One row, checked cell by cell (the slow path that names what is wrong)."""
    if len(row) != len(header):
        raise InputError(f"expected {len(header)} columns ({','.join(header)}), got {len(row)}", source=source, location=f"row {rowno}")
    values = []
    for name, cell in zip(header, row):
        try:
            v = float(cell)
        except ValueError:
            raise InputError(f"column {name}: not a number: {cell.strip()!r}", source=source, location=f"row {rowno}") from None
        if not math.isfinite(v):
            raise InputError(f"column {name}: must be finite, got {cell.strip()}", source=source, location=f"row {rowno}")
        values.append(v)
    if len(header) == 6 and not math.sqrt(values[3] ** 2 + values[4] ** 2 + values[5] ** 2) > 1e-12:
        raise InputError("direction (dx, dy, dz) is zero", source=source, location=f"row {rowno}")
    if len(header) == 7 and not math.sqrt(sum(v * v for v in values[3:])) > 1e-12:
        raise InputError("quaternion (qw, qx, qy, qz) is zero", source=source, location=f"row {rowno}")
    return values


def _as_json(lines: list[bytes], width: int) -> np.ndarray | None:
    """The chunk as a (k, width) array if every line is ``width`` JSON numbers (a line as a
    JSON array: a ragged or blank line makes the array inhomogeneous); None otherwise."""
    body = b"".join(lines).rstrip(b"\r\n")
    if b"t" in body or b"f" in body:  # true, false: JSON, not numbers
        return None
    try:
        rows = orjson.loads(b"[[" + body.replace(b"\n", b"],[") + b"]]")
        values = np.array(rows, dtype=float)
    except (orjson.JSONDecodeError, OverflowError, ValueError, TypeError):
        return None
    return values if values.shape == (len(lines), width) else None


def _fast(lines: list[bytes], width: int) -> np.ndarray | None:
    """The chunk as a (k, width) array if every cell is a finite number and every direction
    non-zero; None otherwise (the slow path then names the problem)."""
    arr = _as_json(lines, width)
    if arr is None:
        try:
            text = b"".join(line for line in lines if line.strip()).decode("utf-8")
            arr = np.loadtxt(io.StringIO(text), delimiter=",", ndmin=2, dtype=float)
        except ValueError:  # UnicodeDecodeError included
            return None
    if arr.shape[1] != width or not np.isfinite(arr).all():
        return None
    if width in (6, 7) and not (np.einsum("ij,ij->i", arr[:, 3:], arr[:, 3:]) > 1e-24).all():
        return None
    return arr


def _slow(lines: list[bytes], header: tuple[str, ...], first_row: int, source: str) -> np.ndarray:
    rows = [r for r in csv.reader(line.decode("utf-8") for line in lines) if r and any(c.strip() for c in r)]
    return np.array([_parse_row(r, header, first_row + i, source) for i, r in enumerate(rows)], dtype=float).reshape(-1, len(header))


def _chunk(arr: np.ndarray, first_row: int) -> TargetChunk:
    """The chunk of a (k, width) array of a header's columns."""
    width = arr.shape[1]
    return TargetChunk(arr[:, :3], arr[:, 3:6] if width == 6 else None, first_row, arr[:, 3:7] if width == 7 else None)


@contextlib.contextmanager
def _opened(path: str | os.PathLike[str]) -> Iterator[BinaryIO]:
    """The file's bytes (standard input for ``-``), or the error naming it."""
    if str(path) == "-":
        yield sys.stdin.buffer
        return
    try:
        handle = open(path, "rb")
    except OSError as exc:
        raise InputError(f"cannot read targets file: {exc.strerror or exc}", source=str(path)) from None
    with handle:
        yield handle


def iter_target_chunks(path: str | os.PathLike[str], chunk_rows: int = CHUNK_ROWS) -> Iterator[TargetChunk]:
    """Yield the targets of a CSV file (``-``: standard input) in chunks, as they are read.

    Bad rows raise :class:`InputError` naming the row when the chunk holding them is read:
    :func:`validated_targets` reads the whole file first, to fail before any output.
    """
    source = str(path)
    with _opened(path) as handle:
        try:
            first = handle.readline().decode("utf-8").removeprefix("\ufeff")
            header = _header(next(csv.reader([first]), []) if first else None, source)
            row = 1
            while True:
                lines = list(itertools.islice(handle, chunk_rows))
                if not lines:
                    return
                arr = _fast(lines, len(header))
                if arr is None:
                    arr = _slow(lines, header, row, source)
                if arr.shape[0]:  # (a chunk of blank lines has none)
                    yield _chunk(arr, row)
                row += arr.shape[0]
        except (csv.Error, UnicodeDecodeError) as exc:
            raise InputError(f"unreadable CSV: {exc}", source=source) from None


class ValidatedTargets:
    """A whole targets file, every row checked, its numbers kept in a temporary binary file
    (bounded memory; the text is parsed once)."""

    def __init__(self, spool: BinaryIO, rows: int, width: int) -> None:
        self._spool = spool
        self.rows = rows
        self._width = width

    @property
    def has_directions(self) -> bool:
        """Whether the targets carry directions (the header x,y,z,dx,dy,dz)."""
        return self._width == 6

    @property
    def has_orientations(self) -> bool:
        """Whether the targets are full poses (the header x,y,z,qw,qx,qy,qz)."""
        return self._width == 7

    def chunks(self, chunk_rows: int = CHUNK_ROWS) -> Iterator[TargetChunk]:
        """The targets in chunks of ``chunk_rows``, rows numbered from 1."""
        self._spool.seek(0)
        for first in range(0, self.rows, chunk_rows):
            k = min(chunk_rows, self.rows - first)
            arr = np.fromfile(self._spool, dtype=np.float64, count=k * self._width).reshape(k, self._width)
            yield _chunk(arr, first + 1)


@contextlib.contextmanager
def validated_targets(path: str | os.PathLike[str]) -> Iterator[ValidatedTargets]:
    """Read and check a whole targets CSV (``-``: standard input) before anything is solved."""
    rows, width = 0, 6
    with tempfile.TemporaryFile() as spool:
        for chunk in iter_target_chunks(path):
            arr = np.hstack([chunk.positions, *(a for a in (chunk.directions, chunk.orientations) if a is not None)])
            width = arr.shape[1]
            spool.write(np.ascontiguousarray(arr).tobytes())
            rows += arr.shape[0]
        yield ValidatedTargets(spool, rows, width)
