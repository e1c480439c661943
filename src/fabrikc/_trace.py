"""Step-by-step record of a solve: the joint chain after every reaching phase (Fig. 3)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from ._avoid import DEFAULT_SEEDS, ClearedResult, solve_among
from ._compiled import arrays_of
from ._core._jit import compile_notice
from ._core.entry import snapshot_configurations, trace_one
from ._core.layout import Info, pack_params, pack_snapshot, split_snapshot, trace_width
from ._errors import InputError
from ._model import Configuration, Robot
from ._options import Method, check_options
from ._results import SolveResult
from ._scene import Obstacle, Scene
from ._solver import initial_array, raise_input_fault, target_values

__all__ = ["ChainSnapshot", "Trace", "trace"]

Phase = Literal["start", "forward", "backward"]


@dataclass(frozen=True)
class ChainSnapshot:
    """The virtual joint chain at one moment of the iteration.

    Attributes:
        phase: ``"start"``, or the phase just finished (``"forward"``, ``"backward"``).
        iteration: Reaching iteration the phase belongs to (0 for the start).
        joints: Virtual joints p_tj, (m, 3), one per continuum segment (eqs. 4, 5).
        directions: Unit line directions, (m+1, 3): the base axis, the normals
            between joints, the tip direction.
        links: Virtual link lengths l_t (eq. 3), (m,).
        lengths: Continuum segment lengths L_t, (m,).
        gaps: Straight lengths before, between and after the continuum segments, (m+1,).
    """

    phase: Phase
    iteration: int
    joints: np.ndarray
    directions: np.ndarray
    links: np.ndarray
    lengths: np.ndarray
    gaps: np.ndarray

    def points(self) -> np.ndarray:
        """The chain as a polyline (m+2, 3): base point, virtual joints, tip.

        After a forward phase the base point has drifted from the robot's base
        (Fig. 3f); after a backward phase it is back on it.
        """
        m = self.joints.shape[0]
        if m == 0:
            return np.zeros((0, 3))
        base = self.joints[0] - (self.links[0] + self.gaps[0]) * self.directions[0]
        tip = self.joints[-1] + (self.links[-1] + self.gaps[-1]) * self.directions[-1]
        return np.vstack([base, self.joints, tip])

    def arcs(self, samples: int = 24) -> list[np.ndarray]:
        """Each continuum segment's arc (samples, 3), from its base along the two virtual links' plane."""
        out = []
        for k in range(self.joints.shape[0]):
            d0, d1, lk, L = self.directions[k], self.directions[k + 1], self.links[k], self.lengths[k]
            start = self.joints[k] - lk * d0
            cross = np.cross(d0, d1)
            theta = float(np.arctan2(np.linalg.norm(cross), float(d0 @ d1)))
            s = np.linspace(0.0, 1.0, samples)
            if theta < 1e-9:
                out.append(start + np.outer(s * L, d0))
                continue
            w = d1 - float(d0 @ d1) * d0
            w /= np.linalg.norm(w)
            radius = L / theta
            out.append(start + radius * (np.outer(np.sin(s * theta), d0) + np.outer(1.0 - np.cos(s * theta), w)))
        return out


@dataclass(frozen=True)
class Trace:
    """A solve with its iteration recorded.

    Attributes:
        robot: The robot.
        result: The :class:`SolveResult` (verified as always).
        snapshots: The chain at the start and after every reaching phase, in order.
        target_position: (3,); target_direction: (3,) unit, or ``None``.
        steps: The configuration at the start and after every iteration (reaching
            iterations, Gauss–Newton steps, escape iterations), (iterations + 1, n, 3), as
            ``result.history`` holds the error; rows ``[theta, delta, length]``.
    """

    robot: Robot
    result: SolveResult
    snapshots: tuple[ChainSnapshot, ...]
    target_position: np.ndarray
    target_direction: np.ndarray | None
    steps: np.ndarray | None = None  # (iterations + 1, n, 3): the configuration at the start and after every iteration

    def configurations(self) -> list[Configuration]:
        """The configuration at the start and after every backward phase (θ, δ by eqs. 6, 7, 13)."""
        kept = [pack_snapshot(s.joints, s.directions, s.links, s.lengths, s.gaps) for s in self.snapshots if s.phase != "forward"]
        rows = np.array(kept).reshape(len(kept), trace_width(arrays_of(self.robot).m))
        out = np.empty((rows.shape[0], self.robot.n_segments, 3))
        if rows.shape[0]:
            snapshot_configurations(arrays_of(self.robot).blob, rows, out)
        return [Configuration._trusted(self.robot, cfg) for cfg in out]


def trace(
    robot: Robot,
    position: npt.ArrayLike,
    direction: npt.ArrayLike | None = None,
    *,
    initial: Any = None,
    tol: float | None = None,
    max_iter: int = 200,
    method: Method = "fabrikc",
    orientation: npt.ArrayLike | None = None,
    obstacles: Scene | Sequence[Obstacle] | None = None,
    margin: float = 0.0,
    seeds: int = DEFAULT_SEEDS,
) -> Trace:
    """Solve like :func:`solve` and record the joint chain after every reaching phase.

    The joint chain is recorded after every reaching phase (the methods ``"fabrikc"`` and
    ``"paper"``: ``snapshots``), the configuration and the error after every iteration,
    the Gauss–Newton and escape iterations included (``steps``, ``result.history``).

    With ``obstacles`` (and ``margin``, ``seeds``, as for :func:`solve`) the search among
    them runs as :func:`solve` runs it, and the record is that of its attempt whose solution is
    returned: from the caller's start, or from the seed it restarted from (the record's first
    step). ``result`` is the search's (a clearance, "in collision"), its iterations and
    restarts those of the whole search.
    """
    if obstacles is not None:
        return _traced_among(robot, (position, direction, orientation), (obstacles, margin, seeds),
                             {"initial": initial, "tol": tol, "max_iter": max_iter, "method": method})
    arrays = arrays_of(robot)
    tol, max_iter, method, code = check_options(tol, max_iter, method, arrays.default_tol)
    _check_method(method)
    target, kind = target_values(position, direction, orientation, method)
    values = np.array(target)
    params = pack_params(kind, tol, max_iter, code, initial is None)
    init = initial_array(robot, initial)
    rows = np.zeros((2 * max_iter + 1, trace_width(arrays.m)))
    hist = np.empty(max_iter + 1)
    steps = np.zeros((max_iter + 1, robot.n_segments, 3))
    with compile_notice("trace solver"):
        cfg, info = trace_one(arrays.blob, values, init, params, hist, rows, steps)
    if info[Info.ITER] < 0:
        raise_input_fault(int(info[Info.ITER]), values.tolist())
    n_hist = int(info[Info.NHIST])
    result = SolveResult(robot, np.concatenate((info, cfg.reshape(-1), hist[:n_hist])), tol, method, True, kind != 0, kind == 2)
    snapshots = []
    for r in range(int(info[Info.NTRACE])):
        joints, directions, links, lengths, gaps = split_snapshot(rows[r], arrays.m)
        phase: Phase = "start" if r == 0 else ("forward" if r % 2 == 1 else "backward")
        snapshots.append(ChainSnapshot(phase, (r + 1) // 2, joints, directions, links, lengths, gaps))
    target_dir = values[3:6] / np.linalg.norm(values[3:6]) if kind != 0 else None
    step_cfgs = steps[:n_hist]
    step_cfgs.setflags(write=False)
    return Trace(robot, result, tuple(snapshots), values[0:3].copy(), target_dir, step_cfgs)


def _traced_among(robot: Robot, goal: tuple[Any, Any, Any], among: tuple[Any, float, int], options: dict[str, Any]) -> Trace:
    """``trace`` with obstacles: the search (``_avoid.solve_among``), then its returned attempt
    traced from its start with its iterations (the same solve, so the same solution)."""
    position, direction, orientation = goal
    obstacles, margin, seeds = among
    _check_method(options["method"])
    cleared = solve_among(robot, position, direction, obstacles, margin, seeds, {**options, "orientation": orientation})
    attempt = cleared.attempt
    if attempt is None:  # solve_among names the attempt of every result it returns
        raise TypeError("solve_among returned a result without its attempt")
    start = options["initial"] if attempt.start is None else attempt.start
    traced = trace(robot, position, direction, initial=start, tol=options["tol"], max_iter=attempt.max_iter,
                   method=options["method"], orientation=orientation)
    result = ClearedResult(traced.result, cleared.clearance, cleared.margin, cleared.iterations, cleared.restarts, attempt)
    return replace(traced, result=result)


def _check_method(method: str) -> None:
    """The one-line error for a method whose phases trace cannot record."""
    if method not in ("fabrikc", "paper"):
        raise InputError(f"trace records the reaching phases: method must be 'fabrikc' or 'paper', got {method!r}")
