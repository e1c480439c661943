"""Beyond the paper: limits inside the iteration, stalls, degenerate shapes, honest flags."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fabrikc
from fabrikc import Robot, Segment


def _fk(robot, cfg):
    fk = fabrikc.forward(robot, cfg)
    return fk.tip_position, fk.tip_direction


def _angle(a, b):
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b)))


def _assert_solved(robot, result, p, z):
    """Independent check of a claimed solution: FK of the returned configuration, its limits
    (z None: a position-only target)."""
    assert result.converged
    tip, direction = _fk(robot, result.configuration)
    assert np.linalg.norm(tip - p) <= 1e-3 and (z is None or _angle(direction, z) <= 1e-6)
    assert result.configuration.within_limits()


@st.composite
def robots(draw):
    """Random serial topologies: 1–5 segments, at least one continuum segment."""
    n = draw(st.integers(1, 5))
    segs = []
    for _ in range(n):
        kind = draw(st.sampled_from(["continuum", "continuum", "continuum", "rigid", "prismatic"]))
        if kind == "continuum":
            length = draw(st.floats(10.0, 80.0))
            bend = draw(st.floats(30.0, 170.0))
            if draw(st.booleans()) and draw(st.booleans()):
                segs.append(Segment.continuum((length, length * draw(st.floats(1.1, 1.8))), bend))
            else:
                segs.append(Segment.continuum(length, bend))
        elif kind == "rigid":
            segs.append(Segment.rigid(draw(st.floats(5.0, 40.0))))
        else:
            lo = draw(st.floats(0.0, 30.0))
            segs.append(Segment.prismatic(lo, lo + draw(st.floats(10.0, 100.0))))
    if not any(s.type is fabrikc.SegmentType.CONTINUUM for s in segs):
        segs.append(Segment.continuum(40.0, 90.0))
    return Robot(tuple(segs))


@given(robot=robots(), seed=st.integers(0, 2**32 - 1), with_direction=st.booleans())
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_random_robots_limits_honesty_determinism(robot, seed, with_direction):
    rng = np.random.default_rng(seed)
    p, z = _fk(robot, fabrikc.random_configuration(robot, rng))
    d = z if with_direction else None
    result = fabrikc.solve(robot, p, d, max_iter=400)
    cfg = result.configuration
    assert result.iterations <= 400
    # never NaN, always inside every limit (the limits are enforced in the phases, not checked after)
    assert np.all(np.isfinite(cfg.as_array()))
    assert result.within_limits
    for seg, th, ln in zip(robot.segments, cfg.theta, cfg.length):
        assert seg.length_min - 1e-9 <= ln <= seg.length_max + 1e-9
        if seg.max_bend_deg is not None:
            assert -1e-12 <= th <= math.radians(seg.max_bend_deg) + 1e-9
    # the flag is honest: independent FK of the returned configuration
    tip_p, tip_z = _fk(robot, cfg.as_array())
    err = np.linalg.norm(tip_p - p)
    assert result.position_error == pytest.approx(err, abs=1e-9)
    assert result.converged == (err <= 1e-3 and (d is None or _angle(tip_z, d) <= fabrikc.DIRECTION_TOL))
    # deterministic
    again = fabrikc.solve(robot, p, d, max_iter=400)
    np.testing.assert_array_equal(again.configuration.as_array(), cfg.as_array())


@given(robot=robots(), seed=st.integers(0, 2**32 - 1), with_direction=st.booleans(), size=st.floats(0.001, 0.1))
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_random_robots_from_a_start_near_the_solution(robot, seed, with_direction, size):
    # A control loop's start: the solution of a nearby target (each θ, δ moved by up to
    # `size` rad, each length by up to `size` of its range, inside the limits).
    rng = np.random.default_rng(seed)
    solution = fabrikc.random_configuration(robot, rng)
    p, z = _fk(robot, solution)
    start = solution.as_array().copy()
    lo = np.array([s.length_min for s in robot.segments])
    hi = np.array([s.length_max for s in robot.segments])
    bend = np.array([s.max_bend if s.max_bend is not None else 0.0 for s in robot.segments])
    n = robot.n_segments
    start[:, 0] = np.clip(start[:, 0] + rng.uniform(-size, size, n), 0.0, bend)
    start[:, 1] += rng.uniform(-size, size, n)
    start[:, 2] = np.clip(start[:, 2] + rng.uniform(-size, size, n) * (hi - lo), lo, hi)
    d = z if with_direction else None
    result = fabrikc.solve(robot, p, d, initial=start, max_iter=400)
    assert result.iterations <= 400
    _assert_solved(robot, result, p, d)


def test_random_robot_family_success_rate():
    # One family of random topologies (as the benchmark's): 200 seeded targets, both kinds.
    rng = np.random.default_rng(99)
    ok = total = 0
    for _ in range(100):
        robot = _random_family_robot(rng)
        for with_dir in (True, False):
            p, z = _fk(robot, fabrikc.random_configuration(robot, rng))
            ok += fabrikc.solve(robot, p, z if with_dir else None).converged
            total += 1
    assert ok / total >= 0.99, ok


def _random_family_robot(rng):
    segs = []
    for _ in range(rng.integers(2, 5)):
        segs.append(Segment.continuum(float(rng.uniform(20, 60)), float(rng.uniform(45, 120))))
        if rng.random() < 0.3:
            segs.append(Segment.rigid(float(rng.uniform(5, 25))))
    if rng.random() < 0.5:
        segs.insert(0, Segment.prismatic(0.0, float(rng.uniform(50, 150))))
    return Robot(tuple(segs))


@pytest.mark.perf_regression
def test_regression_straight_middle_segment_stall(case1):
    # The plain paper method stalls here with the middle segment (almost) exactly straight
    # (a random reachable target found once; written out so the sampler's stream may change).
    p = np.array([-79.19123257886272, -17.650301189025477, 81.28064673934863])
    z = np.array([-0.8824414664892397, 0.005398939435091482, 0.47039123043834064])
    paper = fabrikc.solve(case1, p, z, method="paper", max_iter=300)
    assert not paper.converged and paper.position_error > 0.1
    assert paper.configuration.theta[1] < 1e-4
    result = fabrikc.solve(case1, p, z)
    assert result.converged and result.iterations < 100


def test_regression_exactly_straight_start_and_target():
    # θ = 0 everywhere: straight target, straight start, a fixed point of the phases.
    robot = Robot((Segment.continuum(50.0, 90.0), Segment.continuum(40.0, 90.0), Segment.continuum(30.0, 90.0)))
    result = fabrikc.solve(robot, [0, 0, 120.0], [0, 0, 1])
    assert result.converged and result.iterations == 0
    # and a target whose solution bends only the middle segment, from straight
    cfg = np.array([[0.0, 0.0, 50.0], [1.2, 0.4, 40.0], [0.0, 0.0, 30.0]])
    p, z = _fk(robot, cfg)
    result = fabrikc.solve(robot, p, z)
    assert result.converged


@pytest.mark.parametrize("theta_deg", [150.0, 170.0, 175.0, 178.5])
def test_regression_near_half_circle(theta_deg):
    # l = L/θ·tan(θ/2) grows without bound as θ → 180°: no NaN, honest result.
    robot = Robot((Segment.continuum(40.0, 180.0), Segment.continuum(30.0, 180.0)))
    cfg = np.array([[math.radians(theta_deg), 0.3, 40.0], [math.radians(20.0), -1.0, 30.0]])
    p, z = _fk(robot, cfg)
    for method in ("fabrikc", "paper"):
        result = fabrikc.solve(robot, p, z, method=method, max_iter=300)
        assert np.all(np.isfinite(result.configuration.as_array()))
        assert math.isfinite(result.position_error)
    assert fabrikc.solve(robot, p, z).converged


def test_between_the_caps_the_finish_meets_it():
    # θ = 179.9° lies beyond the reaching phases' 179° cap (LINK_CAP) but inside the
    # least-squares steps' (FIT_CAP = π − 1e-3): the finish carries the shape there.
    robot = Robot((Segment.continuum(40.0, 180.0),))
    p, z = _fk(robot, np.array([[math.radians(179.9), 0.0, 40.0]]))
    result = fabrikc.solve(robot, p, z, max_iter=200)
    assert result.converged and result.configuration.theta[0] == pytest.approx(math.radians(179.9), abs=1e-9)


def test_beyond_the_fit_cap_is_not_claimed():
    # θ = 179.99° lies beyond both caps: closest shape, finite, not converged.
    robot = Robot((Segment.continuum(40.0, 180.0),))
    p, z = _fk(robot, np.array([[math.radians(179.99), 0.0, 40.0]]))
    result = fabrikc.solve(robot, p, z, max_iter=200)
    assert not result.converged
    assert math.isfinite(result.position_error) and result.position_error < 1.0


def test_default_bend_limit_applies(tmp_path):
    path = tmp_path / "r.toml"
    path.write_text('[[segments]]\ntype = "continuum"\nlength = 40.0\n')
    robot = fabrikc.load_robot(path)
    assert robot.segments[0].max_bend_deg == fabrikc.DEFAULT_MAX_BEND_DEG == 160.0
    p, z = _fk(robot, np.array([[math.radians(170.0), 0.0, 40.0]]))
    result = fabrikc.solve(robot, p, z)
    assert not result.converged and result.configuration.theta[0] <= math.radians(160.0) + 1e-12


def test_extensible_segment_uses_its_range():
    robot = Robot((Segment.continuum((30.0, 60.0), 120.0), Segment.continuum(30.0, 90.0)))
    rng = np.random.default_rng(4)
    for _ in range(50):
        cfg = fabrikc.random_configuration(robot, rng)
        p, z = _fk(robot, cfg)
        result = fabrikc.solve(robot, p, z)
        assert result.converged
        assert 30.0 <= result.configuration.length[0] <= 60.0
    # beyond the longest shape: stops at the range's end
    result = fabrikc.solve(robot, [0, 0, 200.0], [0, 0, 1], max_iter=100)
    assert not result.converged
    assert result.configuration.length[0] == pytest.approx(60.0)


def test_unreachable_targets_are_bounded_in_time_and_finite(case2):
    rng = np.random.default_rng(8)
    for _ in range(20):
        p = rng.uniform(-400, 400, 3)
        z = rng.normal(size=3)
        result = fabrikc.solve(case2, p, z, max_iter=200)
        assert result.iterations <= 200  # every reaching iteration, Gauss-Newton step and escape iteration
        assert np.all(np.isfinite(result.configuration.as_array()))
        if result.converged:
            tip_p, _ = _fk(case2, result.configuration.as_array())
            assert np.linalg.norm(tip_p - p) <= 1e-3


def test_position_only_targets(case1, case2):
    for robot in (case1, case2):
        positions, _ = fabrikc.random_targets(robot, 100, np.random.default_rng(21))
        for p in positions:
            result = fabrikc.solve(robot, p)
            assert result.converged and result.direction_error == 0.0


@pytest.mark.parametrize(("distance", "feed"), [(100.0, 0.0), (200.0, 60.0), (250.0, 110.0), (400.0, 150.0)])
def test_default_start_fits_the_feed_to_the_target_distance(case2, distance, feed):
    # case 2: fixed lengths 40 + 20 + 60 + 20 = 140 mm, feed [0, 150]: the straight start is
    # as long as the target is far from the base, within the feed's range
    target = distance * np.array([0.6, 0.0, 0.8])
    start = fabrikc.trace(case2, target, max_iter=1).snapshots[0]
    assert start.phase == "start"
    assert start.gaps[0] == pytest.approx(feed, abs=1e-12)
    # a start the caller gives is used as it is
    given_start = fabrikc.trace(case2, target, initial=case2.straight(), max_iter=1).snapshots[0]
    assert given_start.gaps[0] == pytest.approx(75.0, abs=1e-12)


@pytest.mark.perf_regression
def test_default_start_avoids_the_long_feed_basin(case2):
    # A target near the base (feed almost retracted): from a mid-range feed the limited
    # reaching phases ran the feed out to 150 mm with the bends pinned at 90° and needed
    # the least-squares escape; the fitted default start solves it directly.
    cfg = np.array([[0.0, 0.0, 0.35], [0.074, -1.264, 40.0], [0.0, 0.0, 20.0], [0.706, -1.264, 60.0], [0.0, 0.0, 20.0]])
    p, _ = _fk(case2, cfg)
    for batch in (False, True):
        if batch:
            b = fabrikc.solve_batch(case2, p[None])
            converged, restarts, iterations = bool(b.converged[0]), int(b.restarts[0]), int(b.iterations[0])
        else:
            r = fabrikc.solve(case2, p)
            converged, restarts, iterations = r.converged, r.restarts, r.iterations
        assert converged and restarts == 0 and iterations <= 10


@pytest.mark.perf_regression
def test_restarts_finish_their_own_run_not_the_stuck_chain(case2):
    # Both bends of the solution lie just inside their 90° limits. From the default
    # start every method stops on a limit-made minimum (the last bend pinned at 90°,
    # 0.016 mm off); the restarts used to finish that same stuck chain again and again
    # (34 restarts, 1000 iterations, not solved). Each restart now finishes its own run.
    cfg = np.array([[0.0, 0.0, 111.9667], [1.546119, 1.061424, 40.0], [0.0, 0.0, 20.0], [1.506754, 0.663625, 60.0], [0.0, 0.0, 20.0]])
    p, z = _fk(case2, cfg)
    assert not fabrikc.solve(case2, p, z, method="dls").converged
    result = fabrikc.solve(case2, p, z)
    assert result.restarts >= 1 and result.iterations < 300
    _assert_solved(case2, result, p, z)


@pytest.mark.perf_regression
def test_gauss_newton_leaves_a_last_bend_pinned_on_its_limit(case1):
    # The solution's last bend is on its 90° limit, so after the first reaching iteration
    # the chain starts the Gauss-Newton finish with θ_last exactly on the limit. Every
    # step then curved θ_last past it, halving could not bring it back, and the finish
    # gave up after 8 steps; the linear reaching tail took 23 more iterations (31 in
    # all). Pulling the trial step back onto the limit along θ_last's gradient solves it in a few steps.
    cfg = np.array([[0.357, -2.894, 50.0], [1.273, -2.448, 40.0], [math.pi / 2, -1.803, 30.0]])
    p, z = _fk(case1, cfg)
    result = fabrikc.solve(case1, p, z)
    assert result.iterations <= 8 and result.restarts == 0
    _assert_solved(case1, result, p, z)
    assert result.configuration.theta[2] <= math.pi / 2


@pytest.mark.perf_regression
def test_gauss_newton_leaves_the_limit_when_another_bend_is_pinned_too():
    # Five segments, the last two bends both on their 90° limits at the solution: pulling
    # θ_last back inside along its plain gradient pushed the fourth bend past its own limit,
    # where the projection undid the pull (39 iterations, most of them linear reaching).
    robot = Robot(tuple(Segment.continuum(length, 90.0) for length in (60.0, 50.0, 40.0, 30.0, 20.0)))
    cfg = np.array([[0.636, -1.2, 60.0], [0.194, -1.296, 50.0], [0.422, -0.7, 40.0], [math.pi / 2, 0.286, 30.0], [math.pi / 2, 0.642, 20.0]])
    p, z = _fk(robot, cfg)
    result = fabrikc.solve(robot, p, z)
    assert result.iterations <= 12 and result.restarts == 0
    _assert_solved(robot, result, p, z)


@pytest.mark.parametrize("max_iter", [0, 1, 3, 10, 30, 100])
def test_max_iter_bounds_all_the_work(case2, max_iter):
    # Targets that need the least-squares escape, pull-ins and restarts (case 2, both bends
    # near their limits with the feed far out; 1 and 21 restarts, ~100 and ~670 iterations
    # with the default bound). The Gauss-Newton attempts and the escape used to run to their
    # own step budgets: max_iter=1 took 17 and 33 iterations, max_iter=30 took 103 and 104.
    configs = [
        [[0.0, 0.0, 126.979], [1.55, -2.033, 40.0], [0.0, 0.0, 20.0], [1.464, -2.074, 60.0], [0.0, 0.0, 20.0]],
        [[0.0, 0.0, 146.095], [1.566, -2.505, 40.0], [0.0, 0.0, 20.0], [1.491, -2.472, 60.0], [0.0, 0.0, 20.0]],
    ]
    for cfg in configs:
        p, z = _fk(case2, np.array(cfg))
        result = fabrikc.solve(case2, p, z, max_iter=max_iter)
        assert result.iterations <= max_iter
        batch = fabrikc.solve_batch(case2, p[None], z[None], max_iter=max_iter)
        assert batch.iterations[0] <= max_iter


@pytest.mark.perf_regression
def test_every_restart_tries_least_squares_from_its_own_start(case2):
    # Both bends near their 90° limits and the feed almost at its end: the reaching phases
    # stall from the default start and from most seeded starts. Least squares from a
    # run's start often finds the way in; it used to be tried from the first start only
    # (21 restarts, 674 iterations).
    cfg = np.array([[0.0, 0.0, 146.095], [1.566, -2.505, 40.0], [0.0, 0.0, 20.0], [1.491, -2.472, 60.0], [0.0, 0.0, 20.0]])
    p, z = _fk(case2, cfg)
    result = fabrikc.solve(case2, p, z)
    assert 1 <= result.restarts <= 5 and result.iterations <= 400
    _assert_solved(case2, result, p, z)


def test_a_pose_that_needs_a_bend_past_the_reaching_cap():
    # three sections bent up to 179.9° (CR-Solver's robots): a full pose whose only shapes
    # bend the first section 179.34°, past the reaching phases' 179°, is met by the finish
    robot = Robot((Segment.continuum(1.0, 179.9),) * 3)
    cfg = np.array([[math.radians(179.342), 0.4, 1.0], [math.radians(55.7), -1.2, 1.0], [math.radians(102.1), 2.0, 1.0]])
    tip = fabrikc.forward(robot, cfg).tip
    result = fabrikc.solve(robot, tip[:3, 3], orientation=tip[:3, :3], tol=1e-5)
    assert result.converged and result.configuration.theta.max() > math.radians(179.0)
