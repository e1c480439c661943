"""Step-by-step record of a solve: the joint chain after every reaching phase (Fig. 3)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from ._driver import I_ITER, I_NHIST, trace_one
from ._kernels import angles_from_chain, cfg_from_params, chain_layout
from ._model import Configuration, Robot
from ._solver import DEFAULT_TOL, Method, SolveResult, _check_options, _initial_array, _pack_inputs, _raise_input_fault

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
        snapshots: The chain at the start and after every phase, in order.
        target_position: (3,); target_direction: (3,) unit, or ``None``.
    """

    robot: Robot
    result: SolveResult
    snapshots: tuple[ChainSnapshot, ...]
    target_position: np.ndarray
    target_direction: np.ndarray | None

    def configurations(self) -> list[Configuration]:
        """The configuration at the start and after every backward phase (θ, δ by eqs. 6, 7, 13)."""
        robot = self.robot
        m, cidx, gap_of, gmin, gmax = chain_layout(robot.table)
        init = robot.straight_array
        out = []
        for snap in self.snapshots:
            if snap.phase == "forward":
                continue
            th = np.zeros(m)
            de = np.zeros(m)
            angles_from_chain(robot.base, np.ascontiguousarray(snap.directions), th, de, np.empty((3, 3)))
            cfg = np.empty_like(init)
            cfg_from_params(robot.table, cidx, gap_of, gmin, gmax, th, de, snap.lengths.copy(), snap.gaps.copy(), cfg)
            out.append(Configuration._trusted(robot, cfg))
        return out


def trace(
    robot: Robot,
    position: npt.ArrayLike,
    direction: npt.ArrayLike | None = None,
    *,
    initial: Any = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = 200,
    method: Method = "fabrikc",
) -> Trace:
    """Solve like :func:`solve` and record the joint chain after every reaching phase.

    Only the reaching phases are recorded (the methods ``"fabrikc"`` and
    ``"paper"``); a Gauss–Newton finish or a restart shows as the jump from the
    last snapshot to ``result.configuration``.
    """
    code = _check_options(tol, max_iter, method)
    if method not in ("fabrikc", "paper"):
        from ._errors import InputError

        raise InputError(f"trace records the reaching phases: method must be 'fabrikc' or 'paper', got {method!r}")
    inputs = _pack_inputs(position, direction, tol, max_iter, code, initial is None)
    init = _initial_array(robot, initial)
    m = int(np.sum(robot.table[:, 0] == 0))
    width = 9 * m + 4
    rows = np.zeros((2 * max_iter + 1, width))
    hist = np.empty(max_iter + 1)
    cfg, info = trace_one(robot.table, robot.base, inputs, init, hist, rows)
    if info[I_ITER] < 0:
        _raise_input_fault(int(info[I_ITER]), inputs[:6].tolist())

    n_hist = int(info[I_NHIST])
    result = SolveResult(robot, np.concatenate((info, cfg.reshape(-1), hist[:n_hist])), tol, method, True)
    n_rows = 1 + 2 * (n_hist - 1)
    snapshots = []
    for r in range(n_rows):
        row = rows[r]
        o = 0
        joints = row[o : o + 3 * m].reshape(m, 3)
        o += 3 * m
        directions = row[o : o + 3 * (m + 1)].reshape(m + 1, 3)
        o += 3 * (m + 1)
        links = row[o : o + m]
        o += m
        lengths = row[o : o + m]
        o += m
        gaps = row[o : o + m + 1]
        phase: Phase = "start" if r == 0 else ("forward" if r % 2 == 1 else "backward")
        snapshots.append(ChainSnapshot(phase, (r + 1) // 2, joints, directions, links, lengths, gaps))
    target_dir = inputs[3:6] / np.linalg.norm(inputs[3:6]) if direction is not None else None
    return Trace(robot, result, tuple(snapshots), inputs[0:3].copy(), target_dir)
