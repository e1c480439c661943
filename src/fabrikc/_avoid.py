"""Solving among obstacles: a solution counts only if the whole body clears the scene.

A first step toward obstacle-aware FABRIKc: the reaching phases and the finish do not yet see
the obstacles. What knows about them is the acceptance and the restarts: the solve from the
caller's start is accepted if its body clears the scene by ``margin``; otherwise the solver
restarts from seeded random configurations inside the limits (the same seeds every call),
within the one ``max_iter`` budget, and returns the first solution that clears. A query whose
every converged solution collides ends as "in collision" with the one of most clearance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ._clearance import Clearance, clearance
from ._errors import InputError
from ._model import Robot
from ._results import SolveResult
from ._sampling import random_configurations
from ._scene import Obstacle, Scene, as_scene

__all__ = ["ClearedResult", "solve_among", "DEFAULT_SEEDS"]

#: Seeded restarts tried after the caller's start when its solution collides.
DEFAULT_SEEDS = 64
_SEED = 20261217  # the seeds are the same for every call: a query's answer is repeatable


class ClearedResult(SolveResult):
    """A :class:`SolveResult` among obstacles: ``converged`` also requires
    ``clearance.distance >= margin``, and ``reason`` is "in collision" when the tip meets the
    target but the body does not clear the scene."""

    __slots__ = ("_clearance", "_margin")

    def __init__(self, base: SolveResult, clear: Clearance, margin: float, iterations: int, restarts: int) -> None:
        out = base._out.copy()
        from ._core.layout import Info

        out[Info.ITER], out[Info.RESTARTS] = iterations, restarts
        super().__init__(base._robot, out, base._tol, base._method, base._has_history, base._has_dir)
        self._clearance = clear
        self._margin = margin

    @property
    def clearance(self) -> Clearance:
        return self._clearance

    @property
    def margin(self) -> float:
        """The clearance the body was required to keep, robot units."""
        return self._margin

    @property
    def converged(self) -> bool:
        return SolveResult.converged.fget(self) and self._clearance.distance >= self._margin  # type: ignore[attr-defined]

    @property
    def reason(self) -> str | None:
        if SolveResult.converged.fget(self) and not self.converged:  # type: ignore[attr-defined]
            return "in collision"
        return SolveResult.reason.fget(self)  # type: ignore[attr-defined, no-any-return]

    def to_dict(self) -> dict[str, Any]:
        obj = super().to_dict()
        obj["clearance"] = self._clearance.to_dict()
        return obj


def solve_among(robot: Robot, position: Any, direction: Any, obstacles: Scene | Sequence[Obstacle], margin: float,
                seeds: int, options: dict[str, Any]) -> ClearedResult:
    """:func:`fabrikc.solve` with ``obstacles=`` (module docstring)."""
    from ._solver import solve

    if isinstance(margin, bool) or not isinstance(margin, (int, float)) or not math.isfinite(margin):
        raise InputError(f"margin must be a finite number, got {margin!r}", location="margin")
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 0:
        raise InputError(f"seeds must be an integer >= 0, got {seeds!r}", location="seeds")
    scene = as_scene(obstacles, robot.units)
    budget = int(options.pop("max_iter"))
    result = solve(robot, position, direction, max_iter=budget, **options)
    used, restarts = result.iterations, result.restarts
    best, best_clear = result, clearance(robot, result.configuration, scene)
    if result.converged and best_clear.distance >= margin or result.reason in ("beyond reach", "outside the bending limits"):
        return ClearedResult(best, best_clear, margin, used, restarts)
    options.pop("initial", None)
    starts = random_configurations(robot, seeds, np.random.default_rng(_SEED))
    best_converged = result.converged
    for start in starts:
        if used >= budget:
            break
        trial = solve(robot, position, direction, initial=start, max_iter=budget - used, **options)
        used, restarts = used + trial.iterations, restarts + trial.restarts + 1
        if not trial.converged:
            continue
        clear = clearance(robot, trial.configuration, scene)
        if clear.distance >= margin:
            return ClearedResult(trial, clear, margin, used, restarts)
        if not best_converged or clear.distance > best_clear.distance:
            best, best_clear, best_converged = trial, clear, True
    return ClearedResult(best, best_clear, margin, used, restarts)
