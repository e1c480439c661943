"""Tendon actuation: configurations to tendon lengths and feeds, and back.

A tendon at radius r and angle σ around the backbone, through a continuum segment bent by θ
in the plane δ, runs along the arc at offset r: its length there is L − r θ cos(σ + δ)
(the arc at offset r of a circle of radius L/θ, the frames carried without twist by eq. (2);
``docs/conventions.md``). A tendon's length change (positive = shortening, as in Webster &
Jones) is the sum over the continuum segments it runs through; straight segments add no
change (a prismatic feed carries the tendons' actuators with it). Zero actuation is the
robot's straight configuration (``robot.straight()``).

In bend-vector coordinates u = θ cos δ, v = θ sin δ the map is linear:
Δl = u·(r cos σ) − v·(r sin σ) + (L⁰ − L), so batches are two matrix products.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from ._errors import InputError
from ._model import Configuration, Robot, SegmentType

__all__ = ["Actuation", "TendonColumn", "tendon_columns", "actuation", "configuration_from_actuation"]


class TendonColumn(NamedTuple):
    """One tendon: the segment it ends at, its number there (from 0), its angle σ (rad) and radius."""

    segment: int
    number: int
    angle: float
    radius: float


def tendon_columns(robot: Robot) -> tuple[TendonColumn, ...]:
    """Every tendon of the robot, segment by segment (the order of ``Actuation.tendons``)."""
    cols = []
    for k, seg in enumerate(robot.segments):
        if seg.tendons is not None:
            cols += [TendonColumn(k, i, float(a), seg.tendons.radius) for i, a in enumerate(seg.tendons.angles)]
    return tuple(cols)


class _Maps(NamedTuple):
    """The linear map of a robot: Δl = u @ cos_map + v @ sin_map + (L⁰ − L) @ route, each (n, T)."""

    cos_map: np.ndarray
    sin_map: np.ndarray
    route: np.ndarray
    rest_length: np.ndarray  # (n,) L⁰
    feeds: np.ndarray  # (P,) indices of the prismatic segments


def _maps(robot: Robot) -> _Maps:
    maps = robot._derived.get("actuation")
    if maps is None:
        cols = tendon_columns(robot)
        n = robot.n_segments
        route = np.zeros((n, len(cols)))
        continuum = [s.type is SegmentType.CONTINUUM for s in robot.segments]
        for t, col in enumerate(cols):
            routing = robot.segments[col.segment].tendons.routing  # type: ignore[union-attr]
            through = range(col.segment + 1) if routing == "base" else (col.segment,)
            for j in through:
                route[j, t] = 1.0 if continuum[j] else 0.0
        r = np.array([c.radius for c in cols])
        sigma = np.array([c.angle for c in cols])
        feeds = np.array([k for k, s in enumerate(robot.segments) if s.type is SegmentType.PRISMATIC], dtype=np.int64)
        maps = _Maps(route * r * np.cos(sigma), -route * r * np.sin(sigma), route, robot.straight().length.copy(), feeds)
        robot._derived["actuation"] = maps
    return maps


def _rows(robot: Robot, configuration: Any) -> np.ndarray:
    """(..., n, 3) rows [θ, δ, L] of one configuration or a batch of them."""
    if isinstance(configuration, Configuration):
        return configuration._rows
    arr = np.asarray(configuration, dtype=float)
    if arr.ndim < 2 or arr.shape[-2:] != (robot.n_segments, 3):
        raise InputError(f"configurations must have shape (..., {robot.n_segments}, 3), got {arr.shape}", location="configuration")
    if not np.isfinite(arr).all():
        raise InputError("values must be finite", location="configuration")
    return arr


@dataclass(frozen=True)
class Actuation:
    """Actuator values of one configuration or a batch.

    Attributes:
        tendons: (..., T) length change of every tendon (positive = shortening), robot units,
            in the order of :func:`tendon_columns`.
        feeds: (..., P) length of every prismatic segment (its feed), robot units.
        rows: (..., n, 3) the configuration rows [θ, δ, L] they are of.
    """

    robot: Robot
    tendons: np.ndarray
    feeds: np.ndarray
    rows: np.ndarray

    def jacobian(self) -> np.ndarray:
        """(..., T + P, n, 3): the derivative of [tendons, feeds] with respect to the rows [θ, δ, L]."""
        maps = _maps(self.robot)
        rows = self.rows
        theta, c, s = rows[..., 0], np.cos(rows[..., 1]), np.sin(rows[..., 1])
        n_t = maps.route.shape[1]
        jac = np.zeros(rows.shape[:-2] + (n_t + maps.feeds.size,) + rows.shape[-2:])
        # d/dθ = r cos(σ + δ), d/dδ = −r θ sin(σ + δ), d/dL = −1 on the tendon's route
        jac[..., :n_t, :, 0] = np.swapaxes(c[..., :, None] * maps.cos_map + s[..., :, None] * maps.sin_map, -1, -2)
        jac[..., :n_t, :, 1] = np.swapaxes(theta[..., :, None] * (c[..., :, None] * maps.sin_map - s[..., :, None] * maps.cos_map), -1, -2)
        jac[..., :n_t, :, 2] = -maps.route.T
        for p, k in enumerate(maps.feeds):
            jac[..., n_t + p, k, 2] = 1.0
        return jac

    def per_segment(self) -> dict[str, list[Any]]:
        """The JSON ``"actuation"`` of one configuration: ``{"tendons": [[...] per segment],
        "feeds": [...]}`` (an empty list for a segment without tendons)."""
        if self.tendons.ndim != 1:
            raise InputError("per_segment() is for one configuration, not a batch")
        out: list[list[float]] = [[] for _ in self.robot.segments]
        for col, value in zip(tendon_columns(self.robot), self.tendons.tolist()):
            out[col.segment].append(value)
        return {"tendons": out, "feeds": self.feeds.tolist()}


def actuation(robot: Robot, configuration: Configuration | npt.ArrayLike) -> Actuation:
    """Tendon length changes and feeds of a configuration ((n, 3) rows or a Configuration),
    or of a batch (..., n, 3); ``.jacobian()`` gives their derivative."""
    rows = _rows(robot, configuration)
    maps = _maps(robot)
    theta, delta, length = rows[..., 0], rows[..., 1], rows[..., 2]
    if rows.ndim == 2 or rows.shape[:-2] == (0,) or maps.route.shape[1] == 0:
        # segment by segment, in the batch kernel's order of operations: the same bits
        u, v, e = theta * np.cos(delta), theta * np.sin(delta), maps.rest_length - length
        tendons = np.zeros(rows.shape[:-2] + (maps.route.shape[1],))
        for j in range(robot.n_segments):
            tendons = tendons + (u[..., j, None] * maps.cos_map[j] + v[..., j, None] * maps.sin_map[j] + e[..., j, None] * maps.route[j])
    else:  # a batch: the compiled kernel on all cores (about 10x numpy's three array passes)
        from ._compiled import kernel_input
        from ._core._jit import compile_notice
        from ._core.tendons import tendon_batch

        flat = kernel_input(rows.reshape(-1, robot.n_segments, 3))
        out = np.empty((flat.shape[0], maps.route.shape[1]))
        with compile_notice("tendon kernel"):
            tendon_batch(maps.cos_map, maps.sin_map, maps.route, maps.rest_length, flat, out)
        tendons = out.reshape(rows.shape[:-2] + (maps.route.shape[1],))
    return Actuation(robot, tendons, length[..., maps.feeds], rows)


def _flat_tendons(robot: Robot, tendons: Any) -> np.ndarray:
    """Tendon readings as (T,): flat, or one list per segment (as the JSON ``actuation`` has them)."""
    cols = tendon_columns(robot)
    if isinstance(tendons, (list, tuple)) and len(tendons) == robot.n_segments and all(isinstance(t, (list, tuple)) for t in tendons):
        for k, (seg, given) in enumerate(zip(robot.segments, tendons)):
            want = 0 if seg.tendons is None else len(seg.tendons.angles_deg)
            if len(given) != want:
                raise InputError(f"segment {k} has {want} tendons, got {len(given)} values", location=f"tendons[{k}]")
        tendons = [v for given in tendons for v in given]
    arr = np.asarray(tendons, dtype=float)
    if arr.shape != (len(cols),):
        raise InputError(f"expected {len(cols)} tendon values (one per tendon, segment by segment), got shape {arr.shape}", location="tendons")
    if not np.isfinite(arr).all():
        raise InputError("values must be finite", location="tendons")
    return arr


def configuration_from_actuation(
    robot: Robot, tendons: npt.ArrayLike | list[list[float]], feeds: npt.ArrayLike | None = None, *, max_misfit: float = 1e-6
) -> Configuration:
    """The configuration that actuator readings put the robot in (forward kinematics from the motors).

    Args:
        tendons: Length change of every tendon, flat in :func:`tendon_columns` order or one
            list per segment, robot units.
        feeds: Length of every prismatic segment, in order (required when the robot has any).
        max_misfit: Largest tendon reading, robot units, that the fitted configuration may
            leave unexplained (least squares; noisy readings need a larger value).

    Raises InputError naming the segment when the readings cannot determine it: a segment
    bends only if tendons run through it at two angles not 0° or 180° apart; an extensible
    segment's extension needs a third (with two, it is the tendons' common mode).
    """
    values = _flat_tendons(robot, tendons)
    maps = _maps(robot)
    n = robot.n_segments
    cont = [k for k, s in enumerate(robot.segments) if s.type is SegmentType.CONTINUUM]
    ext = [k for k in cont if not robot.segments[k].fixed_length]
    # unknowns: u_k, v_k for every continuum segment, e_k = L⁰_k − L_k for the extensible ones
    M = np.hstack([maps.cos_map[cont].T, maps.sin_map[cont].T, maps.route[ext].T]) if cont else np.zeros((values.size, 0))
    _check_recoverable(M, cont, ext)
    x = np.linalg.lstsq(M, values, rcond=None)[0] if M.shape[1] else np.zeros(0)
    misfit = float(np.abs(M @ x - values).max()) if values.size else 0.0
    if misfit > max_misfit:
        raise InputError(f"no configuration explains the tendon readings: {misfit:.3g} robot units left over (max_misfit {max_misfit:g})",
                         location="tendons")
    rows = np.zeros((n, 3))
    rows[:, 2] = maps.rest_length
    nc = len(cont)
    for i, k in enumerate(cont):
        u, v = x[i], x[nc + i]
        rows[k, 0] = math.hypot(u, v)
        rows[k, 1] = math.atan2(v, u) if rows[k, 0] > 0.0 else 0.0
    for i, k in enumerate(ext):
        rows[k, 2] = maps.rest_length[k] - x[2 * nc + i]
    rows[maps.feeds, 2] = _feeds(robot, maps, feeds)
    return Configuration(robot, rows[:, 0], rows[:, 1], rows[:, 2])


def _unidentified(M: np.ndarray) -> np.ndarray:
    """(columns,) bool: the unknowns of ``M x = b`` that the readings leave undetermined
    (those the null space of M moves)."""
    if M.shape[1] == 0:
        return np.zeros(0, dtype=bool)
    _, sv, vt = np.linalg.svd(M, full_matrices=True)
    rank = int((sv > 1e-9 * max(1.0, float(sv[0]) if sv.size else 1.0)).sum())
    null = vt[rank:]
    return np.abs(null).max(axis=0) > 1e-9 if null.shape[0] else np.zeros(M.shape[1], dtype=bool)


def _check_recoverable(M: np.ndarray, cont: list[int], ext: list[int]) -> None:
    """An error naming the first segment whose variables the readings cannot determine: its
    bend (even with every length known), else its extension."""
    nc = len(cont)
    bend = _unidentified(M[:, : 2 * nc])
    for i, k in enumerate(cont):
        if bend[i] or bend[nc + i]:
            raise InputError(f"the bend of segment {k} cannot be recovered: tendons must run through it at two angles "
                             "not 0 or 180 degrees apart", location="tendons")
    full = _unidentified(M)
    for i, k in enumerate(ext):
        if full[2 * nc + i]:
            raise InputError(f"the extension of segment {k} cannot be recovered: it is its tendons' common mode "
                             "(a third tendon through it tells them apart)", location="tendons")


def _feeds(robot: Robot, maps: _Maps, feeds: npt.ArrayLike | None) -> np.ndarray:
    if maps.feeds.size == 0:
        if feeds is not None and np.asarray(feeds).size:
            raise InputError("the robot has no prismatic segment", location="feeds")
        return np.zeros(0)
    if feeds is None:
        raise InputError(f"missing: the robot has {maps.feeds.size} prismatic segment(s)", location="feeds")
    arr = np.asarray(feeds, dtype=float).reshape(-1)
    if arr.shape != (maps.feeds.size,) or not np.isfinite(arr).all():
        raise InputError(f"expected {maps.feeds.size} finite feed lengths, got {np.asarray(feeds).tolist()!r}", location="feeds")
    return arr
