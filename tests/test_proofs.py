"""The proofs that a target is out of reach (``fabrikc._core.proofs``): a "no" only where no
configuration inside the limits meets the target, checked against configurations that do
(forward kinematics of random and limit configurations) and against a closed form."""

from __future__ import annotations

import cmath
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fabrikc
from fabrikc import Robot, Segment
from fabrikc._compiled import arrays_of
from fabrikc._orientation import rotation_rows
from tests import kernels


def _refused(robot: Robot, p, z) -> bool:
    a = arrays_of(robot)
    return bool(kernels.pair_unreachable(a.table, a.base, tuple(float(v) for v in p), tuple(float(v) for v in z), a.default_tol))


def _link_slope(theta: float) -> float:
    """d/dθ of tan(θ/2)/θ by the complex step (exact to rounding, no cancellation)."""
    h = 1e-30
    z = complex(theta, h)
    return (cmath.tan(z / 2) / z).imag / h


def test_link_slope_is_the_derivative_of_link_factor():
    for theta in (1e-3, 0.0099999, 0.01, 0.3, 1.0, 1.5, 2.5, 3.0):
        assert kernels.link_slope(theta) == pytest.approx(_link_slope(theta), rel=1e-9)
    for theta in (0.0, 5e-324, 1e-300, 1e-8):  # the series branch: finite, θ/12 to first order
        slope = kernels.link_slope(theta)
        assert math.isfinite(slope) and slope == pytest.approx(theta / 12, rel=1e-15, abs=0.0)
    below, at = kernels.link_slope(np.nextafter(0.01, 0.0)), kernels.link_slope(0.01)
    assert abs(below - at) < 1e-11 * at  # the branches meet
    grid = np.linspace(0.0, 3.1, 2000)
    assert np.all(np.diff([kernels.link_slope(t) for t in grid]) > 0)  # increasing: its value at a cell's end bounds the cell


def _rotation(draw) -> tuple[tuple[float, ...], ...]:
    q = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(4)])
    q = q / np.linalg.norm(q) if np.linalg.norm(q) > 0.1 else np.array([1.0, 0.0, 0.0, 0.0])
    return tuple(map(tuple, rotation_rows(q[None], 1)[0]))


@st.composite
def pair_robots(draw) -> Robot:
    """Two continuum segments of fixed length; before them a feed, a rigid segment or nothing,
    rigid segments after each or not; a random base frame."""
    segs = []
    first = draw(st.sampled_from(["feed", "rigid", "none"]))
    if first == "feed":
        lo = draw(st.floats(0.0, 30.0))
        segs.append(Segment.prismatic(lo, lo + draw(st.floats(10.0, 100.0))))
    elif first == "rigid":
        segs.append(Segment.rigid(draw(st.floats(5.0, 30.0))))
    for _ in range(2):
        segs.append(Segment.continuum(draw(st.floats(10.0, 80.0)), draw(st.floats(20.0, 179.0))))
        if draw(st.booleans()):
            segs.append(Segment.rigid(draw(st.floats(5.0, 40.0))))
    position = tuple(draw(st.floats(-100.0, 100.0)) for _ in range(3))
    return Robot(tuple(segs), base_position=position, base_rotation=_rotation(draw))


def _limit_configurations(robot: Robot, rng: np.random.Generator, count: int) -> np.ndarray:
    """Random configurations, some bends exactly on their limits and feeds at their ends."""
    cfgs = fabrikc.random_configurations(robot, count, rng)
    for c in cfgs:
        for i, s in enumerate(robot.segments):
            if s.type is fabrikc.SegmentType.CONTINUUM and rng.random() < 0.5:
                c[i, 0] = s.max_bend
            if s.type is fabrikc.SegmentType.PRISMATIC and rng.random() < 0.5:
                c[i, 2] = s.length_min if rng.random() < 0.5 else s.length_max
    return cfgs


def check_never_refused(robot: Robot, seed: int, refused: Callable[[Robot, Any, Any], bool]) -> None:
    """No target that a random or limit configuration meets, nor one just within the
    tolerances of it (0.9 tol, 0.9e-6 rad: a solve may still converge there), is refused."""
    rng = np.random.default_rng(seed)
    tol = arrays_of(robot).default_tol
    for cfg in _limit_configurations(robot, rng, 25):
        tip = fabrikc.forward(robot, cfg).tip
        p, z = tip[:3, 3], tip[:3, 2]
        assert not refused(robot, p, z), cfg
        step, axis = rng.normal(size=3), np.cross(z, rng.normal(size=3))
        turned = math.cos(0.9e-6) * z + math.sin(0.9e-6) * axis / np.linalg.norm(axis)
        assert not refused(robot, p + 0.9 * tol * step / np.linalg.norm(step), turned), cfg


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(robot=pair_robots(), seed=st.integers(0, 2**32 - 1))
def test_a_target_some_configuration_meets_is_never_refused(robot, seed):
    check_never_refused(robot, seed, _refused)


# Pointing straight back (-z0) with both bends limited to 90°, the robot is bent 90° twice in
# one plane: its tip then lies on a cylinder about the base axis, of radius L1·2/π + g1 + L2·2/π,
# at heights s + L1·2/π − L2·2/π − g2 for the feed s in [0, 50].
BACK = Robot((Segment.prismatic(0.0, 50.0), Segment.continuum(40.0, 90.0), Segment.rigid(20.0), Segment.continuum(60.0, 90.0), Segment.rigid(10.0)))
RADIUS = 40.0 * 2 / math.pi + 20.0 + 60.0 * 2 / math.pi
HEIGHT = 40.0 * 2 / math.pi - 60.0 * 2 / math.pi - 10.0


def _on_cylinder(radius: float, height: float, phi: float) -> np.ndarray:
    return np.array([radius * math.cos(phi), radius * math.sin(phi), height])


def test_pointing_back_is_refused_exactly_off_its_cylinder():
    back, tol = (0.0, 0.0, -1.0), arrays_of(BACK).default_tol
    for phi in np.linspace(0.1, 2 * math.pi, 7):
        for s in (0.0, 17.0, 50.0):
            assert not _refused(BACK, _on_cylinder(RADIUS, HEIGHT + s, phi), back)
            assert not _refused(BACK, _on_cylinder(RADIUS + 0.5 * tol, HEIGHT + s, phi), back)
            assert _refused(BACK, _on_cylinder(RADIUS + 0.05, HEIGHT + s, phi), back)
            assert _refused(BACK, _on_cylinder(RADIUS - 0.05, HEIGHT + s, phi), back)
        assert _refused(BACK, _on_cylinder(RADIUS, HEIGHT - 0.05, phi), back)  # below the feed's range
        assert _refused(BACK, _on_cylinder(RADIUS, HEIGHT + 50.05, phi), back)
        assert not _refused(BACK, _on_cylinder(RADIUS, HEIGHT + 50.0 + 0.5 * tol, phi), back)


def test_the_proof_applies_only_to_two_fixed_length_segments():
    target, direction = [0.0, 0.0, 500.0], [0.0, 0.0, -1.0]  # no configuration meets it
    assert _refused(Robot((Segment.continuum(40.0, 90.0), Segment.continuum(60.0, 90.0))), target, direction)
    for robot in (
        Robot((Segment.continuum(40.0, 90.0),) * 3),
        Robot((Segment.continuum((40.0, 60.0), 90.0), Segment.continuum(60.0, 90.0))),
        Robot((Segment.continuum(40.0, 90.0), Segment.prismatic(0.0, 20.0), Segment.continuum(60.0, 90.0))),
    ):
        assert not _refused(robot, target, direction)


def test_impossible_directions_are_answered_at_once(case2):
    rng = np.random.default_rng(4)
    positions, _ = fabrikc.random_targets(case2, 400, rng)
    directions = rng.normal(size=(400, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    refused = [i for i in range(400) if _refused(case2, positions[i], directions[i])]
    assert len(refused) > 40  # random directions: many are out of reach
    for i in refused[:40]:
        result = fabrikc.solve(case2, positions[i], directions[i])
        assert not result.converged and result.reason == "outside the bending limits"
        assert result.iterations < 200 and result.restarts == 1  # the first stall, not the whole budget
        for cfg in fabrikc.random_configurations(case2, 3, rng):  # nor does least squares from elsewhere
            assert not fabrikc.solve(case2, positions[i], directions[i], method="dls", initial=cfg).converged
