"""The one timing harness of the benchmarks: methods taking turns, medians, typed records.

The machines are shared and noisy, so whatever is compared is measured in the same run,
taking turns: per call in blocks of :data:`BLOCK` targets (each method runs warm, as in a
loop of calls, and a noisy spell falls on all of them alike), in rounds over the set with
each target's time the median of its rounds; whole runs (a batch) interleaved, the median
kept. Records are frozen dataclasses; ``asdict`` gives their JSON.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, is_dataclass
from typing import Any

import numpy as np

__all__ = ["BLOCK", "Stats", "stats", "Calls", "take_turns", "Runs", "interleave", "as_json"]

#: Per-call timing: the methods take turns in blocks of this many targets.
BLOCK = 20


@dataclass(frozen=True)
class Stats:
    """Summary of a set of values (µs, iterations, ...)."""

    median: float | None
    mean: float | None
    p99: float | None
    max: float | None


def stats(values: Sequence[float] | np.ndarray) -> Stats:
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return Stats(None, None, None, None)
    return Stats(float(np.median(a)), float(a.mean()), float(np.percentile(a, 99)), float(a.max()))


@dataclass(frozen=True)
class Calls:
    """One method's calls: the seconds of each (median over the rounds) and each one's result
    (of the last round)."""

    seconds: np.ndarray
    results: list[Any]


#: A call to time: given the index of a target, returns (function, args, kwargs); only the
#: function call itself is timed.
CallFactory = Callable[[int], tuple[Callable[..., Any], tuple[Any, ...], dict[str, Any]]]


def take_turns(
    calls: Mapping[str, CallFactory],
    count: int,
    *,
    rounds: int = 3,
    block: int = BLOCK,
    after: Callable[[str, int, Any], None] | None = None,
) -> dict[str, Calls]:
    """Time every method's call on every target index, the methods taking turns in blocks.

    ``after(name, i, result)`` runs after each call, untimed (a control loop's bookkeeping:
    the next start is this result). Each method is called once, untimed, before the clock
    starts (its machine code loaded).
    """
    secs = {name: np.empty((rounds, count)) for name in calls}
    results: dict[str, list[Any]] = {name: [None] * count for name in calls}
    for make in calls.values():
        fn, args, kwargs = make(0)
        fn(*args, **kwargs)
    for k in range(rounds):
        for start in range(0, count, block):
            for name, make in calls.items():
                for i in range(start, min(start + block, count)):
                    fn, args, kwargs = make(i)
                    t0 = time.perf_counter()
                    result = fn(*args, **kwargs)
                    secs[name][k, i] = time.perf_counter() - t0
                    results[name][i] = result
                    if after is not None:
                        after(name, i, result)
    return {name: Calls(np.median(secs[name], axis=0), results[name]) for name in calls}


@dataclass(frozen=True)
class Runs:
    """Whole runs of one method: the median wall time, every run's, and the last result."""

    median_s: float
    runs_s: list[float]
    result: Any


def interleave(runs: Mapping[str, Callable[[], Any]], *, rounds: int = 5, warm: Callable[[str], None] | None = None) -> dict[str, Runs]:
    """Run each of ``runs`` ``rounds`` times, taking turns (the order alternating by round)."""
    if warm is not None:
        for name in runs:
            warm(name)
    walls: dict[str, list[float]] = {name: [] for name in runs}
    last: dict[str, Any] = {}
    names = list(runs)
    for k in range(rounds):
        for name in names if k % 2 == 0 else names[::-1]:
            t0 = time.perf_counter()
            last[name] = runs[name]()
            walls[name].append(time.perf_counter() - t0)
    return {name: Runs(float(np.median(walls[name])), walls[name], last[name]) for name in runs}


def as_json(value: Any) -> Any:
    """A record (or a structure of them) as JSON-ready dicts, lists and floats."""
    if is_dataclass(value) and not isinstance(value, type):
        return {k: as_json(v) for k, v in asdict(value).items()}
    if isinstance(value, Mapping):
        return {str(k): as_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [as_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    return value
