"""Forward kinematics against closed-form values (eqs. 1–7), and the θ → 0 limit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fabrikc
from fabrikc import Configuration, Robot, Segment
from .kernels import bend_frame, bend_of_direction, link_factor, one_minus_cos_over, segment_transform, sinc


def _one(length=40.0, bend=180.0) -> Robot:
    return Robot((Segment.continuum(length, bend),))


def _tip(robot, cfg):
    fk = fabrikc.forward(robot, np.asarray(cfg, dtype=float))
    return fk.tip_position, fk.tip_direction


@pytest.mark.parametrize(
    "delta, position, direction",
    [
        (0.0, (1.0, 0.0, 1.0), (1.0, 0.0, 0.0)),
        (math.pi / 2, (0.0, -1.0, 1.0), (0.0, -1.0, 0.0)),
        (math.pi, (-1.0, 0.0, 1.0), (-1.0, 0.0, 0.0)),
        (-math.pi / 2, (0.0, 1.0, 1.0), (0.0, 1.0, 0.0)),
    ],
)
def test_quarter_circle(delta, position, direction):
    # A quarter circle of length L has radius r = 2L/π: tip (r, 0, r) rotated by -δ about z (eq. 1).
    L = 40.0
    r = 2 * L / math.pi
    p, z = _tip(_one(L), [[math.pi / 2, delta, L]])
    np.testing.assert_allclose(p, r * np.array(position), atol=1e-12)
    np.testing.assert_allclose(z, direction, atol=1e-12)


def test_half_circle_points_back_down():
    L = 30.0
    p, z = _tip(_one(L), [[math.pi, 0.0, L]])
    np.testing.assert_allclose(p, [2 * L / math.pi, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(z, [0.0, 0.0, -1.0], atol=1e-12)


def test_straight_and_rigid_and_prismatic():
    robot = Robot((Segment.prismatic(0.0, 100.0), Segment.continuum(40.0), Segment.rigid(20.0)))
    p, z = _tip(robot, [[0, 0, 25.0], [0.0, 1.3, 40.0], [0, 0, 20.0]])
    np.testing.assert_allclose(p, [0, 0, 85.0], atol=1e-12)
    np.testing.assert_allclose(z, [0, 0, 1.0], atol=1e-15)


def test_rigid_segment_carries_the_bent_frame():
    # quarter circle then a rigid 10: the rigid segment continues along the end tangent.
    L = 40.0
    robot = Robot((Segment.continuum(L), Segment.rigid(10.0)))
    p, z = _tip(robot, [[math.pi / 2, 0.0, L], [0, 0, 10.0]])
    r = 2 * L / math.pi
    np.testing.assert_allclose(p, [r + 10.0, 0.0, r], atol=1e-12)


def test_two_quarter_circles_compose():
    # Two quarter circles in the same plane make a half circle of twice the length.
    L = 25.0
    robot = Robot((Segment.continuum(L), Segment.continuum(L)))
    p, z = _tip(robot, [[math.pi / 2, 0.3, L], [math.pi / 2, 0.3, L]])
    p_half, z_half = _tip(_one(2 * L), [[math.pi, 0.3, 2 * L]])
    np.testing.assert_allclose(p, p_half, atol=1e-12)
    np.testing.assert_allclose(z, z_half, atol=1e-12)


@given(
    # the paper's formula, evaluated directly, cancels badly below ~1e-3 (see the small-angle test)
    theta=st.just(0.0) | st.floats(1e-3, math.pi),
    delta=st.floats(-math.pi, math.pi),
)
@settings(max_examples=200, deadline=None)
def test_transform_matches_paper_equations(theta, delta):
    # eq. (1) position and eq. (2) rotation, written as in the paper.
    L = 37.0
    T = np.empty((4, 4))
    segment_transform(theta, delta, L, T)
    if theta > 0:
        expected_p = L / theta * np.array(
            [math.cos(delta) * (1 - math.cos(theta)), math.sin(delta) * (math.cos(theta) - 1), math.sin(theta)]
        )
    else:
        expected_p = np.array([0.0, 0.0, L])
    R_t1 = np.array([[0, math.cos(delta), math.sin(delta)], [0, -math.sin(delta), math.cos(delta)], [1, 0, 0]])
    Rz = np.array([[math.cos(theta), -math.sin(theta), 0], [math.sin(theta), math.cos(theta), 0], [0, 0, 1]])
    np.testing.assert_allclose(T[:3, 3], expected_p, atol=1e-9)
    np.testing.assert_allclose(T[:3, :3], R_t1 @ Rz @ R_t1.T, atol=1e-12)


@given(theta=st.floats(1e-3, math.pi * 0.99), delta=st.floats(-math.pi, math.pi), L=st.floats(1.0, 200.0))
@settings(max_examples=200, deadline=None)
def test_virtual_joint_eqs_3_to_7(theta, delta, L):
    # eqs. (4) and (5) give the same joint; eqs. (6), (7) recover δ and θ.
    T = np.empty((4, 4))
    segment_transform(theta, delta, L, T)
    l = L / theta * math.tan(theta / 2)  # eq. (3)
    assert link_factor(theta) * L == pytest.approx(l, rel=1e-12)
    j_from_base = l * np.array([0.0, 0.0, 1.0])
    j_from_end = T[:3, 3] - l * T[:3, 2]
    np.testing.assert_allclose(j_from_base, j_from_end, atol=1e-9 * max(1.0, l))
    x, y, _ = T[:3, 3]
    assert math.atan2(-y, x) == pytest.approx(math.atan2(math.sin(delta), math.cos(delta)), abs=1e-9)
    assert math.acos(np.clip(T[2, 2], -1, 1)) == pytest.approx(theta, abs=1e-6)


@pytest.mark.parametrize("theta", [0.0, 5e-324, 1e-300, 1e-16, 1e-12, 1e-8, 1e-5, 9.99e-5, 2e-4, 1e-3])
def test_small_angle_branches_are_finite_and_continuous(theta):
    assert sinc(theta) == pytest.approx(1 - theta**2 / 6, rel=1e-15)
    assert one_minus_cos_over(theta) == pytest.approx(theta / 2 - theta**3 / 24, rel=1e-12, abs=1e-320)
    assert link_factor(theta) == pytest.approx(0.5 + theta**2 / 24, rel=1e-12)
    T = np.empty((4, 4))
    segment_transform(theta, 0.7, 40.0, T)
    assert np.all(np.isfinite(T))
    # continuous with the straight segment: tip moves by about L·θ/2 sideways.
    assert math.hypot(T[0, 3], T[1, 3]) == pytest.approx(40.0 * theta / 2, rel=1e-6)
    assert T[2, 3] == pytest.approx(40.0, rel=1e-6)


@pytest.mark.parametrize("sxy", [0.0, 5e-324, 1e-300, 1e-16, 9e-16, 2e-15, 1e-12, 1e-6, 0.3, 1.0])
@pytest.mark.parametrize("wz_sign", [1.0, -1.0])
def test_bend_of_direction_near_straight_and_near_pi(sxy, wz_sign):
    # The bend that turns the base axis onto w, its cosines and sines taken from w itself:
    # consistent with θ, δ, finite at θ = 0 and π (δ kept there), and bend_frame maps z onto w.
    phi = 2.1
    wx, wy = sxy * math.cos(phi), -sxy * math.sin(phi)
    wz = wz_sign * math.sqrt(max(1.0 - sxy * sxy, 0.0))
    t, d, ct, st, cd, sd = bend_of_direction(wx, wy, wz, -0.4)
    assert all(math.isfinite(v) for v in (t, d, ct, st, cd, sd))
    assert t == pytest.approx(math.atan2(sxy, wz), abs=1e-15)
    assert (ct, st) == pytest.approx((math.cos(t), math.sin(t)), abs=1e-15)
    assert d == pytest.approx(phi if sxy > 1e-15 else -0.4, abs=1e-12)
    assert (cd, sd) == pytest.approx((math.cos(d), math.sin(d)), abs=1e-12)
    R = np.eye(3)
    bend_frame(R, ct, st, cd, sd)
    np.testing.assert_allclose(R[:, 2], [wx, wy, wz], atol=3e-15)  # below 1e-15 sideways, the kept plane
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)


def test_bend_of_direction_of_no_direction_is_no_bend():
    assert bend_of_direction(0.0, 0.0, 0.0, 0.5) == pytest.approx((0.0, 0.5, 1.0, 0.0, math.cos(0.5), math.sin(0.5)))


def test_base_frame_is_applied(case1):
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90° about z
    moved = Robot(case1.segments, base_position=(1.0, 2.0, 3.0), base_rotation=rot)
    cfg = np.array([[0.5, 0.3, 50], [0.8, -1.2, 40], [0.6, 2.0, 30]])
    p0, z0 = _tip(case1, cfg)
    p1, z1 = _tip(moved, cfg)
    np.testing.assert_allclose(p1, rot @ p0 + [1, 2, 3], atol=1e-12)
    np.testing.assert_allclose(z1, rot @ z0, atol=1e-12)


def test_forward_accepts_configuration_and_json_list(case2):
    cfg = Configuration(case2, [0, 0.4, 0, 0.9, 0], [0, 1.0, 0, -2.0, 0], [60.0, 40, 20, 60, 20])
    a = fabrikc.forward(case2, cfg).frames
    b = fabrikc.forward(case2, cfg.to_list()).frames
    assert a.shape == (6, 4, 4)
    np.testing.assert_array_equal(a, b)
    # every frame is a proper rigid transform
    for f in a:
        np.testing.assert_allclose(f[:3, :3] @ f[:3, :3].T, np.eye(3), atol=1e-12)


def test_forward_does_not_touch_callers_array(case1):
    cfg = np.array([[0.5, 0.3, 50], [0.8, -1.2, 40], [0.6, 2.0, 30]])
    before = cfg.copy()
    fabrikc.forward(case1, cfg)
    np.testing.assert_array_equal(cfg, before)
