"""Every solution of a target (the paper's future work iii): :func:`solve_all`.

FABRIKc from many starts spread over the limits (a Halton sequence in the bend-vector disc
of every continuum segment and over every length range), in parallel, in rounds: a round
that finds no new solution ends the search. Every member is a verified solution (forward
kinematics, as any ``SolveResult``) and the members are distinct in bend-vector coordinates
(``_path.step_sizes`` > :data:`DISTINCT_TOL`: the δ wrap-around and the undefined δ of a
straight segment never make two of them). Where the solutions form a continuous family
(more variables than the target fixes: the self-motion), the members returned are spread
along it by farthest-point sampling.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ._avoid import ClearedResult, checked_margin
from ._batch import target_rows
from ._clearance import Clearance, clearance_rows
from ._compiled import arrays_of
from ._core._jit import compile_notice
from ._core.rows import solve_rows
from ._core.layout import N_INFO, Param, TargetKind, pack_params
from ._errors import InputError
from ._model import Robot, SegmentType
from ._options import DEFAULT_MAX_ITER, RANKS, Rank, check_options, converged_rows
from ._path import bend_coordinates, step_sizes
from ._results import SolveResult
from ._scene import Obstacle, Scene, as_scene
from ._solver import initial_array, pose_floats, target_floats, target_kind

__all__ = ["SolutionSet", "solve_all", "starts_for", "DISTINCT_TOL", "START_ROUND", "MAX_STARTS"]


#: Two solutions are distinct when they differ by more than this in some bend-vector
#: coordinate θ cos δ, θ sin δ (as a fraction of the segment's bending limit) or some
#: variable length (as a fraction of its range): ``_path.step_sizes``.
DISTINCT_TOL = 1e-3
#: Starts solved per round (in parallel); a round without a new solution ends the search.
START_ROUND = 16
#: At most this many starts in all.
MAX_STARTS = 1024
#: Each start's own iteration bound (a start in no solution's basin gives up early).
START_MAX_ITER = 60
#: A continuous family is sampled until this many times ``max_solutions`` members are found
#: (farthest-point sampling then picks ``max_solutions`` of them).
FAMILY_SAMPLES = 4


@dataclass(frozen=True)
class SolutionSet:
    """The distinct solutions :func:`solve_all` found, ranked.

    Attributes:
        robot: The robot.
        configurations: (k, n, 3) the solutions, best ranked first (read-only).
        results: The k solutions as :class:`SolveResult` objects (each converged).
        continuous: True when the solutions form a continuous family (the robot has more
            variables than the target fixes): the members are then spread along it.
        rank: How they are ranked: ``"start"`` (nearest ``initial``, in bend-vector
            coordinates), ``"least_bend"`` (smallest Σθ²).
        starts: Starts solved.
        last_new_start: The start (counted from 1) at which the last new solution appeared
            (0: none found).
        in_collision: With ``obstacles=``: the distinct solutions found whose body does not
            clear the scene by the margin (not members).
    """

    robot: Robot
    configurations: np.ndarray
    results: tuple[SolveResult, ...]
    continuous: bool
    rank: str
    starts: int
    last_new_start: int
    in_collision: int = 0

    def __len__(self) -> int:
        return len(self.results)

    def __iter__(self) -> Iterator[SolveResult]:
        return iter(self.results)

    def __getitem__(self, i: int) -> SolveResult:
        return self.results[i]

    def to_dict(self) -> dict[str, Any]:
        """The CLI's JSON: count, continuous, and the solution objects."""
        return {"count": len(self), "continuous": self.continuous, "rank": self.rank, "starts": self.starts,
                "last_new_start": self.last_new_start, "in_collision": self.in_collision, "solutions": [r.to_dict() for r in self.results]}


def _halton(count: int, dims: int) -> np.ndarray:
    """The first ``count`` points of the Halton sequence in [0, 1)^dims (count, dims)."""
    primes = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71, 73, 79, 83, 89, 97, 101, 103, 107]
    if dims > len(primes):
        raise InputError(f"solve_all spreads its starts over at most {len(primes)} variables, the robot has {dims}")
    out = np.zeros((count, dims))
    idx = np.arange(1, count + 1)
    for d in range(dims):
        base = primes[d]
        f = np.ones(count)
        i = idx.copy()
        while (i > 0).any():
            f /= base
            out[:, d] += f * (i % base)
            i //= base
    return out


def starts_for(robot: Robot, count: int, skip: int = 0) -> np.ndarray:
    """(count, n, 3) starts spread over the limits (:func:`_starts`): numbers skip .. skip + count - 1
    of the robot's MAX_STARTS, made once per robot and kept with its derived arrays."""
    bank = robot._derived.get("solve_all_starts")
    if bank is None or bank.shape[0] < skip + count:
        bank = _starts(robot, max(MAX_STARTS, skip + count))
        bank.setflags(write=False)
        robot._derived["solve_all_starts"] = bank
    return bank[skip : skip + count].copy()


def _starts(robot: Robot, count: int) -> np.ndarray:
    """(count, n, 3) starts spread over the limits: θ = θ_max √u, δ = 2π v - π (uniform over
    the bend-vector disc), each variable length uniform over its range (Halton points)."""
    segs = robot.segments
    u = _halton(count, max(variable_count(robot), 1))
    cfg = np.zeros((count, len(segs), 3))
    d = 0
    for i, s in enumerate(segs):
        if s.type is SegmentType.CONTINUUM:
            cfg[:, i, 0] = s.max_bend * np.sqrt(u[:, d])
            cfg[:, i, 1] = 2.0 * np.pi * u[:, d + 1] - np.pi
            d += 2
        if s.fixed_length:
            cfg[:, i, 2] = s.length_min
        else:
            cfg[:, i, 2] = s.length_min + u[:, d] * (s.length_max - s.length_min)
            d += 1
    return cfg


def variable_count(robot: Robot) -> int:
    """The robot's variables: two per continuum segment (its bend), one per variable length."""
    return sum(2 if s.type is SegmentType.CONTINUUM else 0 for s in robot.segments) + sum(0 if s.fixed_length else 1 for s in robot.segments)


def solve_all(
    robot: Robot,
    position: npt.ArrayLike,
    direction: npt.ArrayLike | None = None,
    *,
    orientation: npt.ArrayLike | None = None,
    max_solutions: int = 32,
    rank: Rank = "start",
    initial: Any = None,
    tol: float | None = None,
    max_starts: int = MAX_STARTS,
    obstacles: Scene | Sequence[Obstacle] | None = None,
    margin: float = 0.0,
) -> SolutionSet:
    """Every solution of a target (position; with a direction; or a full pose), as far as
    FABRIKc from starts spread over the limits finds them.

    Args:
        robot: The robot.
        position, direction, orientation: The target, as for :func:`~fabrikc.solve`.
        max_solutions: At most this many solutions (≥ 1): the best ranked of the distinct
            ones found, or for a continuous family members spread along it.
        rank: ``"start"``: nearest ``initial`` first (bend-vector coordinates, as ``_path.step_sizes``);
            ``"least_bend"``: smallest Σθ² first; ``"clearance"`` (with ``obstacles``): most clearance first.
        initial: The start of the ranking (default straight); it is also the first start.
        tol: Position tolerance, as for :func:`~fabrikc.solve`.
        max_starts: At most this many starts (rounds of ``START_ROUND``).
        obstacles, margin: As for :func:`~fabrikc.solve`: only the solutions whose body clears the
            scene by ``margin`` are members (each result carries its ``clearance``); the distinct
            solutions found in collision are counted in ``in_collision``.
    """
    if isinstance(max_solutions, bool) or not isinstance(max_solutions, (int, np.integer)) or max_solutions < 1:
        raise InputError(f"max_solutions must be a positive integer, got {max_solutions!r}")
    if isinstance(max_starts, bool) or not isinstance(max_starts, (int, np.integer)) or max_starts < 1:
        raise InputError(f"max_starts must be a positive integer, got {max_starts!r}")
    if rank not in RANKS:
        raise InputError(f"unknown rank {rank!r} (one of {', '.join(RANKS)})")
    if rank == "clearance" and obstacles is None:
        raise InputError("rank 'clearance' ranks solutions among obstacles: give obstacles=")
    checked_margin(margin)
    arrays = arrays_of(robot)
    tol, _max_iter, method, code = check_options(tol, DEFAULT_MAX_ITER, "fabrikc", arrays.default_tol)
    kind = target_kind(direction, orientation)
    row = _target_row(position, direction, orientation)
    origin = initial_array(robot, initial)
    constraints = {TargetKind.POSITION.value: 3, TargetKind.DIRECTION.value: 5, TargetKind.POSE.value: 6}[kind]
    continuous = variable_count(robot) > constraints
    params = pack_params(kind, tol, START_MAX_ITER, code, False)
    found, infos, used, last_new = _search(robot, row, origin, params, max_starts, FAMILY_SAMPLES * max_solutions if continuous else None)
    every = np.array(found).reshape(-1, robot.n_segments, 3)
    clear = None
    keep = list(range(len(found)))
    if obstacles is not None:
        clear = clearance_rows(robot, every, as_scene(obstacles, robot.units))
        keep = [i for i in keep if clear[i, 0] >= margin]
    order = [keep[j] for j in _ranked(robot, every[keep], origin, rank, max_solutions, continuous, None if clear is None else clear[keep, 0])]
    cfgs = np.array([found[i] for i in order]).reshape(-1, robot.n_segments, 3)
    cfgs.setflags(write=False)
    results = []
    for i in order:
        result = SolveResult(robot, np.concatenate((infos[i], found[i].reshape(-1))), tol, method, False, kind != 0, kind == 2)
        if clear is not None:
            result = ClearedResult(result, Clearance.of_row(clear[i]), margin, result.iterations, result.restarts)
        results.append(result)
    return SolutionSet(robot, cfgs, tuple(results), continuous, rank, used, last_new, len(found) - len(keep))


def _search(robot: Robot, row: np.ndarray, origin: np.ndarray, params: np.ndarray, max_starts: int,
            enough: int | None) -> tuple[list[np.ndarray], list[np.ndarray], int, int]:
    """Rounds of START_ROUND starts (the first of them ``origin``) solved in parallel until a round
    finds no new distinct solution, ``max_starts`` are used, or (a family) ``enough`` are found.
    Returns (solutions, their infos, starts used, the start number of the last new one)."""
    arrays = arrays_of(robot)
    tol = float(params[Param.TOL])
    found: list[np.ndarray] = []
    infos: list[np.ndarray] = []
    used = last_new = 0
    while used < max_starts and not (enough is not None and len(found) >= enough):
        k = min(START_ROUND, max_starts - used)
        starts = starts_for(robot, k, used)
        if used == 0:
            starts[0] = origin
        cfg = np.empty((k, robot.n_segments, 3))
        info = np.empty((k, N_INFO))
        with compile_notice("batch solver"):
            solve_rows(arrays.blob, np.repeat(row, k, axis=0), starts, params, cfg, info)
        new = _add_distinct(robot, found, infos, cfg, info, tol, used)
        used += k
        if not new:
            break
        last_new = new
    return found, infos, used, last_new


def _target_row(position: Any, direction: Any, orientation: Any) -> np.ndarray:
    """The target as one checked kernel row (1, TARGET_WIDTH), with ``solve``'s messages."""
    if orientation is None:
        p = target_floats(position, direction)
        return target_rows(np.array([p[:3]]), None if direction is None else np.array([p[3:6]]))
    p = pose_floats(position, direction, orientation, "fabrikc")
    return np.array([p])


def _add_distinct(robot: Robot, found: list[np.ndarray], infos: list[np.ndarray], cfg: np.ndarray, info: np.ndarray,
                  tol: float, offset: int) -> int:
    """Append the converged rows of a round that are distinct from every one found (L∞ in
    ``bend_coordinates`` > DISTINCT_TOL); returns the start number (from 1) of the last one
    added, 0 if none."""
    ok = converged_rows(info, tol)
    rows = np.flatnonzero(ok)
    if rows.size == 0:
        return 0
    coords = bend_coordinates(robot, cfg[rows])
    if found:
        old = bend_coordinates(robot, np.array(found))
        fresh = np.abs(coords[:, None, :] - old[None, :, :]).max(axis=2).min(axis=1) > DISTINCT_TOL
        rows, coords = rows[fresh], coords[fresh]
    # among the round's own: each row is new unless an earlier new row of the round is within the tolerance
    close = np.abs(coords[:, None, :] - coords[None, :, :]).max(axis=2) <= DISTINCT_TOL
    last = 0
    kept: list[int] = []
    for a in range(rows.size):
        if any(close[a, b] for b in kept):
            continue
        kept.append(a)
        found.append(cfg[rows[a]].copy())
        infos.append(info[rows[a]].copy())
        last = offset + int(rows[a]) + 1
    return last


def _ranked(robot: Robot, cfgs: np.ndarray, origin: np.ndarray, rank: str, limit: int, continuous: bool,
            clearances: np.ndarray | None) -> list[int]:
    """Indices of the members to return, best first: the ``limit`` best ranked, or for a
    continuous family ``limit`` members by farthest-point sampling from the best ranked."""
    if cfgs.shape[0] == 0:
        return []
    if rank == "clearance" and clearances is not None:
        key = -clearances
    else:
        key = step_sizes(robot, origin, cfgs) if rank == "start" else (cfgs[:, :, 0] ** 2).sum(axis=1)
    by_rank = [int(i) for i in np.argsort(key, kind="stable")]
    if not continuous or len(by_rank) <= limit:
        return by_rank[:limit]
    chosen = [by_rank[0]]
    nearest = step_sizes(robot, cfgs[by_rank[0]], cfgs)
    while len(chosen) < limit:
        far = int(np.argmax(nearest))
        chosen.append(far)
        nearest = np.minimum(nearest, step_sizes(robot, cfgs[far], cfgs))
    return sorted(chosen, key=lambda i: float(key[i]))
