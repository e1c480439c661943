"""The shell proof (``fabrikc._core.shell``): the band holds every end of a three-segment
robot's first two segments (forward kinematics of random and limit configurations), a
target some configuration meets is never refused, and the targets it refuses are answered
at the first stall and missed by least squares from elsewhere too."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fabrikc
from fabrikc import Robot, Segment
from fabrikc._compiled import arrays_of
from fabrikc._core import layout, shell
from tests import kernels
from tests.test_proofs import _limit_configurations, _rotation, check_never_refused


def _pair(p, z) -> tuple[tuple[float, ...], tuple[float, ...]]:
    return tuple(float(v) for v in p), tuple(float(v) for v in z)


def _refused(robot: Robot, p, z) -> bool:
    a = arrays_of(robot)
    return bool(kernels.shell_unreachable(a.blob, *_pair(p, z), a.default_tol))


def _band(robot: Robot) -> np.ndarray:
    return layout.unpack_blob(arrays_of(robot).blob)[2]


@st.composite
def shell_robots(draw) -> Robot:
    """Three continuum segments of fixed length, any bend limits, a random base frame (at
    times orthonormal only to the 1e-6 a robot accepts)."""
    segs = tuple(Segment.continuum(draw(st.floats(5.0, 100.0)), draw(st.floats(5.0, 180.0))) for _ in range(3))
    position = tuple(draw(st.floats(-100.0, 100.0)) for _ in range(3))
    rotation = np.array(_rotation(draw))
    if draw(st.booleans()):
        rotation = rotation + 3e-7 * np.array([[draw(st.floats(-1.0, 1.0)) for _ in range(3)] for _ in range(3)])
    return Robot(segs, base_position=position, base_rotation=tuple(map(tuple, rotation)))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(robot=shell_robots(), seed=st.integers(0, 2**32 - 1))
def test_the_band_holds_every_end_of_the_first_two_segments(robot, seed):
    band = _band(robot)
    assert band.shape == (shell.BAND_BINS, 2)
    base = fabrikc.forward(robot, robot.straight()).frames[0]
    for cfg in _limit_configurations(robot, np.random.default_rng(seed), 200):
        end = fabrikc.forward(robot, cfg).frames[2][:3, 3]
        local = base[:3, :3].T @ (end - base[:3, 3])  # in the base frame
        r = float(np.linalg.norm(local))
        k = min(shell.BAND_BINS - 1, int(math.acos(max(-1.0, min(1.0, local[2] / r))) * shell.BAND_BINS / math.pi))
        assert band[k, 0] <= r <= band[k, 1], (cfg, r, band[k])


def test_the_band_of_straight_and_full_bends_in_one_plane():
    # Straight, the first two segments end at L1 + L2 on the base axis; nothing lies farther.
    # Both bent by 90° in one plane, the end lies at polar angle π/4 + (π/4 + π/2)… in the
    # plane: the first chord 2 L1/π·√2 at 45°, the second 2 L2/π·√2 at 135° from the axis.
    robot = Robot((Segment.continuum(50.0, 90.0), Segment.continuum(40.0, 90.0), Segment.continuum(30.0, 90.0)))
    band, radius = _band(robot), shell.BAND_RADIUS * 90.0
    assert band[0, 0] <= 90.0 <= band[0, 1] <= 90.0 + radius
    assert np.all(band[np.isfinite(band[:, 1]), 1] <= 90.0 + radius)
    c1, c2 = 2 * 50.0 * math.sqrt(2) / math.pi, 2 * 40.0 * math.sqrt(2) / math.pi
    end = np.array([c1 * math.sin(math.pi / 4) + c2 * math.sin(3 * math.pi / 4), c1 * math.cos(math.pi / 4) + c2 * math.cos(3 * math.pi / 4)])
    r, gamma = float(np.hypot(*end)), math.atan2(end[0], end[1])
    k = int(gamma * shell.BAND_BINS / math.pi)
    assert band[k, 0] <= r <= band[k, 1]
    far = int((gamma + 2 * radius / r) * shell.BAND_BINS / math.pi) + 1
    assert np.all(np.isinf(band[far:, 0]))  # no end of the two lies farther from the axis


def test_a_cell_s_points_lie_within_its_covering_radius():
    # shell_band's cells: α, β, ω within half-widths h of a centre; every point of the cell
    # within (L1/2 + L2) h_α + (L2/2) h_β + L2 sin(β_hi/2) h_ω of the centre's (forward kinematics).
    robot = Robot((Segment.continuum(20.0, 170.0), Segment.continuum(70.0, 170.0), Segment.continuum(30.0, 90.0)))
    rng = np.random.default_rng(2)

    def end(alpha, beta, omega):
        cfg = np.array([[alpha, 0.0, 20.0], [beta, omega, 70.0], [0.0, 0.0, 30.0]])
        return fabrikc.forward(robot, cfg).frames[2][:3, 3]

    worst = 0.0
    for _ in range(300):
        h = rng.uniform(0.0, 0.3, 3)
        centre = rng.uniform([h[0], h[1], h[2] - math.pi], [math.radians(170) - h[0], math.radians(170) - h[1], math.pi - h[2]])
        radius = (10.0 + 70.0) * h[0] + 35.0 * h[1] + 70.0 * math.sin(min(centre[1] + h[1], math.pi) / 2) * h[2]
        for corner in rng.uniform(-1.0, 1.0, (8, 3)):
            point = centre + np.sign(corner) * h if rng.random() < 0.5 else centre + corner * h
            worst = max(worst, float(np.linalg.norm(end(*point) - end(*centre))) / radius)
    assert 0.5 < worst <= 1.0  # the bound holds, and is not loose by more than a factor of two


def test_the_margin_keeps_a_base_within_the_tolerance_of_the_band():
    # A band that is a ball of radius R about the base: the proof then refuses exactly where
    # every base of the last segment lies farther than R (and its cells resolve the gap).
    # Pointing radially outwards from (0, 0, P), bent by at most 0.006° (a few cells then
    # resolve a tolerance), the nearest base is the straight one, at P − L3.
    robot = Robot((Segment.continuum(50.0, 90.0), Segment.continuum(40.0, 90.0), Segment.continuum(30.0, 0.006)))
    a = arrays_of(robot)
    base, table, _band_of = layout.unpack_blob(a.blob)
    nearest = 200.0 - 30.0
    for gap, refused in ((0.9 * a.default_tol, False), (0.0, False), (-0.5, False), (2.0 * a.default_tol, True), (0.5, True)):
        ball = np.column_stack([np.zeros(shell.BAND_BINS), np.full(shell.BAND_BINS, nearest - gap)])
        blob = layout.pack_blob(base, table, ball)
        blob.setflags(write=False)
        assert bool(kernels.shell_unreachable(blob, (0.0, 0.0, 200.0), (0.0, 0.0, 1.0), a.default_tol)) is refused, gap


def test_the_band_applies_only_to_three_fixed_length_continuum_segments(case1, case2):
    assert _band(case1).shape == (shell.BAND_BINS, 2)
    for robot in (
        case2,
        Robot((Segment.continuum(40.0, 90.0),) * 2),
        Robot((Segment.continuum(40.0, 90.0),) * 4),
        Robot((Segment.continuum((40.0, 60.0), 90.0), Segment.continuum(60.0, 90.0), Segment.continuum(60.0, 90.0))),
        Robot((Segment.continuum(40.0, 90.0), Segment.rigid(10.0), Segment.continuum(60.0, 90.0), Segment.continuum(60.0, 90.0))),
    ):
        assert _band(robot).shape == (0, 2)
        assert not _refused(robot, [0.0, 0.0, 500.0], [0.0, 0.0, -1.0])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(robot=shell_robots(), seed=st.integers(0, 2**32 - 1))
def test_a_target_some_configuration_meets_is_never_refused(robot, seed):
    check_never_refused(robot, seed, _refused)


def test_directions_the_wrist_cannot_refuse_are_answered_at_the_first_stall(case1):
    rng = np.random.default_rng(12)
    positions, _ = fabrikc.random_targets(case1, 600, rng)
    directions = rng.normal(size=(600, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    blob, tol = arrays_of(case1).blob, arrays_of(case1).default_tol
    only = [i for i in range(600) if _refused(case1, positions[i], directions[i]) and not kernels.wrist_unreachable(blob, *_pair(positions[i], directions[i]), tol)]
    assert len(only) >= 10  # refused by the shell, not by the wrist before it
    for i in only[:10]:
        result = fabrikc.solve(case1, positions[i], directions[i])
        assert not result.converged and result.reason == "outside the bending limits"
        assert result.restarts == 1  # the first stall, not the whole budget
        for cfg in fabrikc.random_configurations(case1, 3, rng):  # nor does least squares from elsewhere
            assert not fabrikc.solve(case1, positions[i], directions[i], method="dls", initial=cfg).converged
