"""Solving among obstacles: a solution counts only if the whole body clears the scene.

A step toward obstacle-aware FABRIKc: the reaching phases and the finish do not yet see the
obstacles. What knows about them is the acceptance, the restarts and the clearing. The solve from
the caller's start is accepted if its body clears the scene by ``margin``. Otherwise the solver
restarts from the robot's seed bank (``BANK`` random configurations inside the limits, the same
for every call, with their tip poses, built once per robot; among spheres grown to up to
MAX_BLOCKS times that until ``seeds`` of them clear the scene): the ``seeds`` whose tips lie
nearest the target, the target's direction counted too, and whose bodies clear the scene. The
solve from the caller's start may use FIRST_SHARE of ``max_iter`` when seeds follow it. A start
bent and near the target goes straight to the finish (``solve``'s rule), so it lands on a solution
near itself, clear as it is. Among spheres, a full pose whose solution from the caller's start
misses the margin by at most EARLY_CLEAR of the reach is cleared at once, before any seed (near
the start, and cheaper there than the seeds: a full pose's seed costs twice a direction's). The
nearest miss (of the solutions that meet the target but collide, the one of most clearance, the
caller's start's included) is cleared (``_core.clearing``: moved along the self-motion until every
segment keeps the margin, the target kept; then polished by ``solve`` from there), once
CLEAR_AFTER seeds' solutions have met the target or CLEAR_SHARE of the budget is spent (or when
the seeds run out first), and again whenever a nearer miss comes, up to CLEAR_TRIES times per
query and only while no clear solution is found (a seed that converges clear costs a few
iterations, a clearing tens of µs a step). All within the one ``max_iter`` budget, a clearing's
steps counted as iterations; a query whose every converged solution collides ends as "in
collision" with the one of most clearance.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._clearance import Clearance, clearance, clearance_rows, spheres_clearance
from ._compiled import arrays_of
from ._core.clearing import clear_configuration
from ._core.entry import forward_tips
from ._core.layout import Info, TargetKind, output_configuration, pack_clear_params
from ._errors import InputError
from ._options import PREFER, Prefer, SolveOptions, check_options, with_max_iter
from ._orientation import row_target
from ._model import Configuration, Robot
from ._results import IN_COLLISION, SolveResult
from ._sampling import random_configurations
from ._scene import Obstacle, Scene, as_scene

__all__ = ["Attempt", "ClearedResult", "solve_among", "checked_margin", "DEFAULT_SEEDS", "Prefer", "PREFER"]

#: Restarts tried after the caller's start when its solution collides.
DEFAULT_SEEDS = 256
#: The share of ``max_iter`` the solve from the caller's start may use when seeds follow it: a
#: start that has not converged by then is caught on the limits (random reachable targets
#: converge in p99 8–11 iterations), and seeds near the target do better with the rest.
FIRST_SHARE = 0.25
#: The iterations a restart from the bank may use: a start near the target converges in a few
#: (random reachable targets: p99 8–11 from the straight start), and one that does not should
#: leave the budget to the next seeds.
SEED_MAX_ITER = 50
#: The most colliding solutions a query clears (``_cleared``): each costs up to CLEAR_STEPS
#: Gauss–Newton steps of tens of µs.
CLEAR_TRIES = 4
#: Clearing begins after this many seeds' solutions: a seed near the target that converges
#: clear costs a few iterations, a clearing tens of µs a step.
CLEAR_AFTER = 8
#: ... or once the search has used this share of ``max_iter``.
CLEAR_SHARE = 0.1
#: A first solution of a full pose that misses the margin by at most this share of the reach
#: is cleared at once, before any seed (0: never): shallow misses are mostly cleared, deeper
#: ones mostly fail and the seeds do better there.
EARLY_CLEAR = 0.05
#: Bound on the steps of one clearing.
CLEAR_STEPS = 60
#: A clearing aims at the margin plus this share of the reach, so that the polish after it
#: (``solve`` from its configuration) keeps the body clear.
CLEAR_EXTRA = 1e-3
#: Configurations in a block of a robot's seed bank.
BANK = 4096
#: The most blocks the bank grows to in a cluttered scene (``_clear_bank``).
MAX_BLOCKS = 16
_SEED = 20261217  # the bank is the same for every call: a query's answer is repeatable


@dataclass(frozen=True)
class Attempt:
    """The solve among a search's attempts whose solution was returned: its start (``None``:
    the caller's own ``initial``) and the iterations it was given. Solving again from there
    gives that solution again (``trace(obstacles=)`` records it so)."""

    start: np.ndarray | None
    max_iter: int


class ClearedResult(SolveResult):
    """A :class:`SolveResult` among obstacles: ``converged`` also requires
    ``clearance.distance >= margin``, and ``reason`` is "in collision" when the tip meets the
    target but the body does not clear the scene."""

    __slots__ = ("_clearance", "_margin", "_attempt")

    def __init__(self, base: SolveResult, clear: Clearance, margin: float, iterations: int, restarts: int,
                 attempt: Attempt | None = None) -> None:
        out = base._out.copy()
        out[Info.ITER], out[Info.RESTARTS] = iterations, restarts
        super().__init__(base._robot, out, base._tol, base._method, base._has_history, base._has_dir, base._has_pose)
        self._clearance = clear
        self._margin = margin
        self._attempt = attempt

    @property
    def clearance(self) -> Clearance:
        return self._clearance

    @property
    def margin(self) -> float:
        """The clearance the body was required to keep, robot units."""
        return self._margin

    @property
    def attempt(self) -> Attempt | None:
        """The attempt of the search among obstacles whose solution this is (its start and its
        iterations); None for a result not found by that search (``solve_all``'s members)."""
        return self._attempt

    @property
    def converged(self) -> bool:
        return SolveResult.converged.fget(self) and self._clearance.distance >= self._margin  # type: ignore[attr-defined]

    @property
    def reason(self) -> str | None:
        if SolveResult.converged.fget(self) and not self.converged:  # type: ignore[attr-defined]
            return IN_COLLISION
        return SolveResult.reason.fget(self)  # type: ignore[attr-defined, no-any-return]

    def to_dict(self) -> dict[str, Any]:
        obj = super().to_dict()
        obj["clearance"] = self._clearance.to_dict()
        return obj


def solve_among(robot: Robot, position: Any, direction: Any, obstacles: Scene | Sequence[Obstacle], margin: float,
                seeds: int, options: dict[str, Any], prefer: Prefer = "start") -> ClearedResult:
    """:func:`fabrikc.solve` with ``obstacles=`` (module docstring). ``prefer="start"`` returns
    the first clear solution (the caller's start first); ``"clearance"`` and ``"least_bend"``
    go on through every seed within the budget and return the clear solution of most clearance,
    or of least bending (Σθ²)."""
    from ._solver import solve_checked, solve_values, target_values

    checked_margin(margin)
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 0:
        raise InputError(f"seeds must be an integer >= 0, got {seeds!r}", location="seeds")
    if prefer not in PREFER:
        raise InputError(f"prefer must be one of {', '.join(PREFER)}, got {prefer!r}", location="prefer")
    scene = as_scene(obstacles, robot.units)
    opts = check_options(options.get("tol"), options["max_iter"], options["method"], arrays_of(robot).default_tol)
    target = target_values(position, direction, options.get("orientation"), opts[2])  # checked once: the seeds and the clearings solve it too
    budget = opts[1]
    first = Attempt(None, budget if seeds == 0 else max(int(FIRST_SHARE * budget), min(budget, SEED_MAX_ITER)))
    history = bool(options.get("history"))
    result = solve_values(robot, target, with_max_iter(opts, first.max_iter), options.get("initial"), history)
    used, restarts = result.iterations, result.restarts
    best, best_clear, best_attempt = result, _clearance_of(result, scene), first
    chosen: tuple[float, SolveResult, Clearance, Attempt] | None = None  # (the preference's cost, the solution, its clearance, its attempt)
    if result.converged and best_clear.distance >= margin:
        chosen = (_cost(prefer, result, best_clear), result, best_clear, first)
        if prefer == "start":
            return ClearedResult(result, best_clear, margin, used, restarts, first)
    if result.reason in ("beyond reach", "outside the bending limits"):
        return ClearedResult(best, best_clear, margin, used, restarts, first)
    clearings = CLEAR_TRIES if scene.only_spheres() else 0
    met = 0  # the seeds' solutions that met the target
    best_converged = result.converged
    untried = best_converged and best_clear.distance < margin  # the nearest miss so far is not yet cleared
    early = seeds > 0 and target[1] == TargetKind.POSE.value and best_clear.distance >= margin - EARLY_CLEAR * robot.reach
    before: list[None] = [None] if early else []  # a round of clearing alone before the seeds (the first solution's)
    after: list[None] = [None] if seeds > 0 else []  # and after them: the nearest miss, if they ran out before the clearings began
    for start in itertools.chain(before, _nearest_clear_seeds(robot, scene, target, margin, seeds), after):
        if used >= budget:
            break
        found: tuple[SolveResult, Clearance, Attempt] | None = None  # a clear solution
        if start is not None:  # a seed (None: a round of clearing alone, the first or the last)
            attempt = Attempt(start, min(budget - used, SEED_MAX_ITER))
            trial = solve_checked(robot, start, target, with_max_iter(opts, attempt.max_iter), history)
            used, restarts = used + trial.iterations, restarts + trial.restarts + 1
            if trial.converged:
                clear = _clearance_of(trial, scene)
                met += 1
                if clear.distance >= margin:
                    found = (trial, clear, attempt)
                elif not best_converged or clear.distance > best_clear.distance:
                    best, best_clear, best_converged, best_attempt = trial, clear, True, attempt
                    untried = True
        due = start is None or met > CLEAR_AFTER or used >= CLEAR_SHARE * budget
        if found is None and chosen is None and untried and clearings > 0 and due and used < budget:
            clearings, untried = clearings - 1, False
            found, steps, polish_restarts = _cleared(robot, scene, margin, target, best, (opts, history), budget - used)
            used, restarts = used + steps, restarts + polish_restarts
        if found is not None and prefer == "start":
            return ClearedResult(*found[:2], margin, used, restarts, found[2])
        chosen = _preferred(prefer, chosen, found)
    if chosen is not None:
        return ClearedResult(chosen[1], chosen[2], margin, used, restarts, chosen[3])
    return ClearedResult(best, best_clear, margin, used, restarts, best_attempt)


def _cleared(robot: Robot, scene: Scene, margin: float, target: tuple[tuple[float, ...], int], met: SolveResult, query: tuple[SolveOptions, bool],
             left: int) -> tuple[tuple[SolveResult, Clearance, Attempt] | None, int, int]:
    """A solution ``met`` that meets the target but collides, cleared off the scene's spheres
    (``_core.clearing``) within ``left`` iterations, then polished by a solve from there (a
    start that meets the target comes back as it is). Returns ((the polished solution, its
    clearance, its Attempt) if it converged clear, else None; the steps and iterations used;
    the polish's restarts). A clearing that stopped short of clear is polished all the same: from
    near the target the polish often finishes it. ``target``: ``_solver.target_values`` of the
    query; ``query``: its checked options (``check_options``) and whether it records history."""
    from ._solver import solve_checked

    opts, history = query
    arrays = arrays_of(robot)
    values, kind = target
    params = pack_clear_params(kind, margin + CLEAR_EXTRA * robot.reach, margin, met.tol, min(CLEAR_STEPS, left))
    start = np.empty((len(robot.segments), 3))
    steps = abs(int(clear_configuration(arrays.blob, met.configuration.as_array(), np.array(values), params, scene.spheres()[1], arrays.body, start)))
    if steps >= left:
        return None, steps, 0
    start.setflags(write=False)
    attempt = Attempt(start, min(left - steps, SEED_MAX_ITER))
    polished = solve_checked(robot, start, target, with_max_iter(opts, attempt.max_iter), history)
    used = steps + polished.iterations
    if not polished.converged:
        return None, used, polished.restarts
    clear = _clearance_of(polished, scene)
    return ((polished, clear, attempt) if clear.distance >= margin else None), used, polished.restarts


def _clearance_of(result: SolveResult, scene: Scene) -> Clearance:
    """The clearance of a solution's body to the scene (the robot's units): the compiled one,
    straight from the result's rows, for a scene of spheres (every solution of a search is
    checked: the Configuration and the general path cost more than the check itself)."""
    if scene.only_spheres() and scene.obstacles:
        return spheres_clearance(result._robot, output_configuration(result._out, result._robot.n_segments), scene)
    return clearance(result._robot, result.configuration, scene)


def checked_margin(margin: Any) -> float:
    """A clearance margin as a float, or the one-line error naming ``margin``."""
    if isinstance(margin, bool) or not isinstance(margin, (int, float)) or not math.isfinite(margin):
        raise InputError(f"margin must be a finite number, got {margin!r}", location="margin")
    return float(margin)


def _preferred(prefer: Prefer, chosen: tuple[float, SolveResult, Clearance, Attempt] | None,
               found: tuple[SolveResult, Clearance, Attempt] | None) -> tuple[float, SolveResult, Clearance, Attempt] | None:
    """Of the clear solution chosen so far and the one found (or None), the preferred, with its cost first."""
    if found is None:
        return chosen
    cost = _cost(prefer, found[0], found[1])
    return (cost, *found) if chosen is None or cost < chosen[0] else chosen


def _cost(prefer: Prefer, result: SolveResult, clear: Clearance) -> float:
    """What ``prefer`` minimises among clear solutions."""
    if prefer == "clearance":
        return -clear.distance
    return float(np.sum(result.configuration.theta**2))  # least_bend (start never compares)


def _bank_block(robot: Robot, b: int) -> tuple[np.ndarray, np.ndarray]:
    """Block ``b`` of the robot's seed bank: BANK configurations (BANK, n, 3) inside the limits,
    random but the same for every call (block 0 is the bank of a scene with room), and their
    tip poses (BANK, 6), kept on the robot."""
    blocks: list[tuple[np.ndarray, np.ndarray]] = robot._derived.setdefault("seed_blocks", [])
    while len(blocks) <= b:
        cfgs = random_configurations(robot, BANK, np.random.default_rng(_SEED + len(blocks)))
        tips = np.empty((BANK, 6))
        forward_tips(arrays_of(robot).blob, cfgs, tips)
        cfgs.setflags(write=False)  # the same array type as a Configuration's rows: one compiled clearance
        tips.setflags(write=False)
        blocks.append((cfgs, tips))
    return blocks[b]


def _seed_bank(robot: Robot, count: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The first ``count`` blocks of the seed bank, configurations and tip poses, kept joined."""
    kept = robot._derived.get("seed_bank")
    if kept is None or kept[0] != count:
        parts = [_bank_block(robot, b) for b in range(count)]
        joined = (np.concatenate([c for c, _t in parts]), np.concatenate([t for _c, t in parts])) if count > 1 else parts[0]
        kept = (count, *joined)
        robot._derived["seed_bank"] = kept
    return kept[1], kept[2]


def _bank_clearances(robot: Robot, scene: Scene, count: int) -> np.ndarray:
    """The clearance of the first ``count`` blocks' configurations to the scene's spheres
    (count·BANK,), kept on the robot for the last scene it met (a control loop among fixed
    obstacles checks the bank once)."""
    kept = robot._derived.get("bank_clearances")
    if kept is None or kept[0] is not scene:
        kept = (scene, [])
        robot._derived["bank_clearances"] = kept
    per_block: list[np.ndarray] = kept[1]
    while len(per_block) < count:
        per_block.append(clearance_rows(robot, _bank_block(robot, len(per_block))[0], scene)[:, 0].copy())
    return np.concatenate(per_block[:count]) if count > 1 else per_block[0]


def _clear_bank(robot: Robot, scene: Scene, margin: float, want: int) -> tuple[np.ndarray, np.ndarray]:
    """The bank's configurations that clear an all-sphere scene by ``margin`` and their tip poses
    in :func:`_ranking`'s form. The bank grows, doubling up to MAX_BLOCKS blocks, until it has
    ``want`` of them (a cluttered scene leaves few of the first block clear). Kept on the robot
    for the last scene, margin and want it met."""
    kept = robot._derived.get("clear_bank")
    if kept is not None and kept[0] is scene and kept[1] == margin and kept[2] == want:
        return kept[3], kept[4]
    count = 1
    clear = np.flatnonzero(_bank_clearances(robot, scene, count) >= margin)
    while clear.size < want and count < MAX_BLOCKS:
        count = min(2 * count, MAX_BLOCKS)
        clear = np.flatnonzero(_bank_clearances(robot, scene, count) >= margin)
    cfgs, tips = _seed_bank(robot, count)
    chosen = cfgs[clear]
    chosen.setflags(write=False)  # its rows are handed out as seeds (``Attempt.start``): the kept bank stays as it is
    ranking = _ranking(tips[clear], robot.reach)
    robot._derived["clear_bank"] = (scene, margin, want, chosen, ranking)
    return chosen, ranking


def _ranking(tips: np.ndarray, reach: float) -> np.ndarray:
    """Tip poses (k, 6) [p, ẑ] as the rows (k, 7) [|p|²/reach², −2p/reach², −ẑ]: the score
    |p − p*|²/reach² + 1 − ẑ·ẑ* of every pose, less |p*|²/reach² + 1 (the same for all of
    them), is then one product with [1, p*, ẑ*] (a quarter turn off weighs as a reach away)."""
    p = tips[:, :3] / reach
    return np.ascontiguousarray(np.hstack([(p * p).sum(axis=1, keepdims=True), -2.0 * p / reach, -tips[:, 3:]]))


def _nearest_clear_seeds(robot: Robot, scene: Scene, target: tuple[tuple[float, ...], int], margin: float, count: int) -> Iterator[np.ndarray]:
    """Up to ``count`` bank configurations, nearest the target first (a full pose: by its position
    and direction, the roll left to the finish), whose bodies clear the scene. ``target``:
    ``_solver.target_values`` of the query (its direction not yet normalized)."""
    spheres_only = scene.only_spheres()
    if spheres_only:
        cfgs, ranking = _clear_bank(robot, scene, margin, count)
    else:
        cfgs, tips = _seed_bank(robot)
        kept: np.ndarray | None = robot._derived.get("bank_ranking")
        if kept is None:
            kept = robot._derived["bank_ranking"] = _ranking(tips, robot.reach)
        ranking = kept
    (x, y, z, zx, zy, zz, *_roll), kind = target
    size = math.sqrt(zx * zx + zy * zy + zz * zz) if kind else 0.0
    unit = 1.0 / size if size > 0.0 else 0.0  # a position: its direction is not counted
    score = ranking @ np.array((1.0, x, y, z, zx * unit, zy * unit, zz * unit))  # one product: a sum over the bank's columns costs four times more
    if spheres_only:
        yield from (cfgs[k] for k in _smallest(score, count))
        return
    given = 0  # other obstacles: the numpy clearance, seed by seed, nearest first
    for k in np.argsort(score):
        if given == count:
            return
        if clearance(robot, Configuration._trusted(robot, cfgs[k]), scene).distance >= margin:
            given += 1
            yield cfgs[k]


def _smallest(values: np.ndarray, count: int) -> np.ndarray:
    """Indices of the ``count`` smallest values, smallest first: a partition, then a sort of
    those only, where they are fewer than half (the whole bank's sort cost more than the solves
    it orders); else one sort (a cluttered scene's few clear seeds: the partition costs more)."""
    if count <= 0 or values.size == 0:
        return np.zeros(0, dtype=np.int64)
    if 2 * count < values.size:
        part = np.argpartition(values, count - 1)[:count]
        return part[np.argsort(values[part], kind="stable")]
    return np.argsort(values, kind="stable")[:count]


def clear_batch(robot: Robot, targets: np.ndarray, kind: int, cfg: np.ndarray, info: np.ndarray, tol: float,
                among: tuple[Scene | Sequence[Obstacle], float, int], options: dict[str, Any]) -> np.ndarray:
    """``solve_batch`` with ``obstacles=``: the batch's configurations (N, n, 3) and infos (N,
    N_INFO) of target rows (N, TARGET_WIDTH) of a TargetKind ``kind`` are kept where they clear
    the scene by the margin; the other rows that met their target are solved again, one by one, as ``solve(..., obstacles=)`` would (rows replaced in
    place). Returns the clearance rows (N, 4): distance, segment, s, obstacle."""
    from ._core.layout import N_INFO
    from ._options import converged_rows

    obstacles, margin, seeds = among
    scene = as_scene(obstacles, robot.units)
    met = converged_rows(info, tol)
    clear = clearance_rows(robot, cfg, scene)
    for k in np.flatnonzero(met & (clear[:, 0] < margin)):
        z, orientation = row_target(targets[k], kind)
        r = solve_among(robot, targets[k, :3], z, scene, margin, seeds, {**options, "orientation": orientation})
        info[k] = r._out[:N_INFO]
        cfg[k] = r.configuration.as_array()
        clear[k] = r.clearance.as_row()
    return clear
