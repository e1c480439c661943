"""FABRIKc solutions checked by independent forward kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fabrikc
from fabrikc import Robot, Segment, UnreachableTarget

from .conftest import EXAMPLES



def _fk_tip(robot, configuration):
    fk = fabrikc.forward(robot, configuration)
    return fk.tip_position, fk.tip_direction


def _angle(a, b):
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b)))


def _check_solution(robot, result, p, z, tol=1e-3):
    """Independent check of a claimed solution: FK, direction, limits, no NaN."""
    cfg = result.configuration
    assert np.all(np.isfinite(cfg.as_array()))
    tip_p, tip_z = _fk_tip(robot, cfg.as_array())
    if result.converged:
        assert np.linalg.norm(tip_p - p) <= tol
        if z is not None:
            assert _angle(tip_z, z) <= 1e-9
        for seg, th, ln in zip(robot.segments, cfg.theta, cfg.length):
            assert seg.length_min - 1e-9 <= ln <= seg.length_max + 1e-9
            if seg.max_bend_deg is not None:
                assert 0.0 <= th <= math.radians(seg.max_bend_deg) + 1e-9
    assert result.position_error == pytest.approx(np.linalg.norm(tip_p - p), abs=1e-12)


config_seeds = st.integers(0, 2**32 - 1)


@pytest.mark.parametrize("robot_name", ["case1", "case2"])
@given(seed=config_seeds, with_direction=st.booleans())
@settings(max_examples=150, deadline=None)
def test_solutions_of_reachable_targets(robot_name, seed, with_direction, request):
    robot = request.getfixturevalue(robot_name)
    rng = np.random.default_rng(seed)
    target_cfg = fabrikc.random_configuration(robot, rng)
    p, z = _fk_tip(robot, target_cfg)
    d = z if with_direction else None
    result = fabrikc.solve(robot, p, d)
    _check_solution(robot, result, p, d)
    assert result.converged, (seed, result.position_error)


def test_success_rate_case1_case2_seeded(case1, case2):
    # 400 targets each, made by FK of random configurations inside the limits.
    rng = np.random.default_rng(7)
    for robot in (case1, case2):
        positions, directions = fabrikc.random_targets(robot, 400, rng)
        ok = 0
        for p, z in zip(positions, directions):
            result = fabrikc.solve(robot, p, z)
            _check_solution(robot, result, p, z)
            ok += result.converged
        assert ok == 400


def test_tip_direction_is_exact_after_every_iteration_count(case1, rng):
    # even a solve stopped after a few iterations points exactly along ẑ*
    p, z = fabrikc.random_targets(case1, 1, rng)
    for max_iter in (1, 2, 5, 50):
        result = fabrikc.solve(case1, p[0], z[0], max_iter=max_iter)
        assert _angle(result.tip_direction, z[0] / np.linalg.norm(z[0])) <= 1e-9


def test_direction_is_normalized_on_input(case1):
    cfg = np.array([[0.5, 0.3, 50], [0.8, -1.2, 40], [0.6, 2.0, 30]])
    p, z = _fk_tip(case1, cfg)
    a = fabrikc.solve(case1, p, z)
    b = fabrikc.solve(case1, p, 7.5 * z)
    np.testing.assert_array_equal(a.configuration.as_array(), b.configuration.as_array())


def test_paper_case1_twelve_iterations_class(case1):
    # Fig. 5: from a straight start the paper's method reduces the error to ~1 mm after the first
    # iteration. Here: the plain paper method, straight start, a target inside the limits.
    cfg = np.array([[math.radians(40), 0.5, 50], [math.radians(50), 2.0, 40], [math.radians(30), -1.0, 30]])
    p, z = _fk_tip(case1, cfg)
    result = fabrikc.solve(case1, p, z, method="paper", history=True)
    assert result.converged
    assert result.history[0] > 10.0
    assert result.history[1] < 0.1 * result.history[0]
    assert np.all(np.diff(result.history) < 0)  # monotone here
    assert len(result.history) == result.iterations + 1


def test_the_history_holds_every_iteration(case1, case2):
    # reaching iterations, Gauss-Newton steps and escape iterations alike: iterations + 1 values,
    # the first the start's error, the last the returned configuration's (checked by its FK)
    rng = np.random.default_rng(77)
    for robot in (case1, case2):
        for method in ("fabrikc", "paper", "dls", "jacobian"):
            p, z = fabrikc.random_targets(robot, 1, rng)
            result = fabrikc.solve(robot, p[0], z[0], method=method, history=True, max_iter=300)
            assert len(result.history) == result.iterations + 1
            assert result.history[-1] == pytest.approx(result.position_error, rel=1e-9, abs=1e-12)
            rec = fabrikc.trace(robot, p[0], z[0], max_iter=300) if method in ("fabrikc", "paper") else None
            if rec is not None:
                assert rec.steps.shape == (rec.result.iterations + 1, robot.n_segments, 3)
                np.testing.assert_allclose(rec.steps[-1], rec.result.configuration.as_array(), atol=1e-12)
                for cfg, err in zip(rec.steps, rec.result.history):  # each step's error is its configuration's
                    assert np.linalg.norm(_fk_tip(robot, cfg)[0] - p[0]) == pytest.approx(err, rel=1e-6, abs=1e-9)


def test_initial_configuration_is_used(case1):
    cfg = np.array([[0.5, 0.3, 50], [0.8, -1.2, 40], [0.6, 2.0, 30]])
    p, z = _fk_tip(case1, cfg)
    result = fabrikc.solve(case1, p, z, initial=cfg)
    assert result.converged and result.iterations == 0
    np.testing.assert_allclose(result.configuration.as_array(), cfg, rtol=0, atol=1e-12)


@pytest.mark.perf_regression
def test_a_bent_start_near_the_target_is_finished_by_gauss_newton_at_once(case1, case2, rng):
    # In a control loop the start is the previous solution: no reaching iteration is
    # spent on it (the trace holds the start's chain only), two or three steps finish it.
    for robot in (case1, case2):
        for _ in range(25):
            solution = fabrikc.random_configuration(robot, rng)
            p, z = _fk_tip(robot, solution)
            start = solution.as_array().copy()
            start[:, 0] *= 0.98
            start[:, 1] += 0.01
            for d in (z, None):
                result = fabrikc.solve(robot, p, d, initial=start, history=True)
                _check_solution(robot, result, p, d)
                assert result.converged
                assert 1 <= result.iterations <= 3 and len(result.history) == result.iterations + 1
                assert [s.phase for s in fabrikc.trace(robot, p, d, initial=start).snapshots] == ["start"]


def test_a_straight_start_near_the_target_reaches_first(case1):
    # From a straight start Gauss–Newton is poor (the tip's shortening is second order in
    # the bends): the reaching phases go first, even with the target within the switch.
    cfg = np.array([[0.05, 0.3, 50.0], [0.04, -1.2, 40.0], [0.06, 2.0, 30.0]])
    p, _ = _fk_tip(case1, cfg)
    assert np.linalg.norm(p - [0.0, 0.0, 120.0]) < 0.1 * 120.0
    result = fabrikc.solve(case1, p, history=True)
    _check_solution(case1, result, p, None)
    assert result.converged and len(result.history) > 1


def test_unreachable_target_is_bounded_and_honest(case1):
    result = fabrikc.solve(case1, [0.0, 0.0, 500.0], [0, 0, 1], max_iter=300)
    assert not result.converged
    assert result.iterations <= 300 + 20
    assert result.position_error == pytest.approx(500.0 - 120.0, abs=1e-6)  # straight up is closest
    assert np.all(np.isfinite(result.configuration.as_array()))
    with pytest.raises(UnreachableTarget, match=r"^target not reached: closest configuration is 380 robot units away$") as info:
        fabrikc.solve(case1, [0.0, 0.0, 500.0], [0, 0, 1], max_iter=300, strict=True)
    assert info.value.error == pytest.approx(380.0, abs=1e-6)
    assert info.value.best.configuration.robot is case1


def test_deterministic(case2, rng):
    positions, directions = fabrikc.random_targets(case2, 20, rng)
    for p, z in zip(positions, directions):
        a = fabrikc.solve(case2, p, z)
        b = fabrikc.solve(case2, p, z)
        np.testing.assert_array_equal(a.configuration.as_array(), b.configuration.as_array())
        assert a.iterations == b.iterations


def test_prismatic_feed_stays_in_range(case2, rng):
    positions, directions = fabrikc.random_targets(case2, 50, rng)
    for p, z in zip(positions, directions):
        result = fabrikc.solve(case2, p, z)
        feed = result.configuration.length[0]
        assert 0.0 <= feed <= 150.0
        assert result.converged


def test_only_straight_segments():
    robot = Robot((Segment.rigid(10.0), Segment.prismatic(0.0, 50.0)))
    result = fabrikc.solve(robot, [0.0, 0.0, 35.0], [0, 0, 1])
    assert result.converged
    assert result.configuration.length.tolist() == [10.0, 25.0]
    result = fabrikc.solve(robot, [0.0, 0.0, 80.0])
    assert not result.converged and result.position_error == pytest.approx(20.0)


def test_caller_arrays_untouched(case1):
    p = np.array([30.0, 20.0, 90.0])
    z = np.array([0.3, 0.2, 0.9])
    init = np.array([[0.1, 0.2, 50.0], [0.1, 0.2, 40.0], [0.1, 0.2, 30.0]])
    copies = (p.copy(), z.copy(), init.copy())
    fabrikc.solve(case1, p, z, initial=init)
    for a, b in zip((p, z, init), copies):
        np.testing.assert_array_equal(a, b)


def test_result_configuration_is_read_only(case1):
    result = fabrikc.solve(case1, [30.0, 20.0, 90.0])
    with pytest.raises(ValueError):
        result.configuration.theta[0] = 1.0


def test_one_compiled_version_serves_every_call(case1, case2):
    # a start given by the user must not compile a second version of the kernel
    from fabrikc._core.entry import SOLVE_PACKED
    from fabrikc._core.layout import MethodCode

    cfg = np.array([[0.5, 0.3, 50], [0.8, -1.2, 40], [0.6, 2.0, 30]])
    p, z = _fk_tip(case1, cfg)
    fabrikc.solve(case1, p, z)
    fabrikc.solve(case1, p, z, initial=cfg)
    fabrikc.solve(case1, p, z, initial=fabrikc.Configuration.from_array(case1, cfg))
    fabrikc.solve(case2, [0, 0, 200.0], initial=case2.straight().to_list(), history=True)
    # nor do integer or float32 targets, an integer tolerance or a numpy integer bound
    fabrikc.solve(case1, np.array([30, 20, 90]), np.array([0, 0, 1]), tol=1, max_iter=np.int64(50))
    fabrikc.solve(case1, p.astype(np.float32), tuple(z), method="dls")
    # nor does a warm start from a previous result (the control-loop pattern)
    first = fabrikc.solve(case1, p, z)
    fabrikc.solve(case1, p + 0.5, z, initial=first.configuration)
    for code in (MethodCode.FABRIKC, MethodCode.DLS):
        assert len(SOLVE_PACKED[code].signatures) == 1


def test_every_form_of_a_start_gives_the_same_solve(case1):
    # a result's configuration, a Configuration, an (n, 3) array and the JSON list are one start
    rng = np.random.default_rng(61)
    p, z = _fk_tip(case1, fabrikc.random_configuration(case1, rng).as_array())
    prev = fabrikc.solve(case1, p + np.array([2.0, -1.0, 1.5]), z).configuration
    arr = prev.as_array()
    forms = (prev, fabrikc.Configuration.from_array(case1, arr), arr, prev.to_list())
    outs = [fabrikc.solve(case1, p, z, initial=f) for f in forms]
    assert outs[0].converged
    for other in outs[1:]:
        np.testing.assert_array_equal(other.configuration.as_array(), outs[0].configuration.as_array())
        assert other.iterations == outs[0].iterations


def test_configuration_values_are_one_read_only_copy(case1):
    src = np.array([[0.1, 0.2, 50.0], [0.3, -0.4, 40.0], [0.5, 0.6, 30.0]])
    cfg = fabrikc.Configuration.from_array(case1, src)
    src[0, 0] = 9.0  # the caller's array is copied, not aliased
    assert cfg.theta[0] == 0.1
    for values in (cfg.theta, cfg.delta, cfg.length):
        with pytest.raises(ValueError):
            values[0] = 1.0
    out = cfg.as_array()
    out[0, 0] = 7.0  # as_array gives a new array
    assert cfg.theta[0] == 0.1 and cfg.as_array()[0, 0] == 0.1


def test_configuration_within_limits_agrees_with_the_solver(case2):
    rng = np.random.default_rng(51)
    cfg = fabrikc.random_configuration(case2, rng)
    assert cfg.within_limits()
    bent = cfg.as_array()
    bent[1, 0] = np.radians(95.0)  # past the 90° limit
    assert not fabrikc.Configuration.from_array(case2, bent).within_limits()
    longer = cfg.as_array()
    longer[0, 2] = 151.0  # past the feed's range
    assert not fabrikc.Configuration.from_array(case2, longer).within_limits()
    p, z = _fk_tip(case2, cfg)
    result = fabrikc.solve(case2, p, z)
    assert result.within_limits == result.configuration.within_limits() is True


@settings(max_examples=30, deadline=None)
@given(seed=config_seeds, turn=st.floats(3e-6, 3e-5))
def test_a_start_on_the_target_position_but_turned_from_its_direction_is_solved(seed, turn):
    """A control loop's last solution, the target turned a little and not moved: the start's tip
    is within tol of p* but its direction misses ẑ* by more than 1e-6 rad (the last bend changed
    by ``turn``: the tip moves by about L₃·turn/2 ≤ 5e-4 mm). It used to come back unsolved
    after 0 iterations: the start's error counted its position only."""
    robot = fabrikc.load_robot(EXAMPLES / "case1.toml")
    cfg = fabrikc.random_configurations(robot, 1, np.random.default_rng(seed))[0]
    cfg[:, 0] = np.minimum(cfg[:, 0], np.radians(80.0))
    p, z = _fk_tip(robot, cfg)
    start = cfg.copy()
    start[2, 0] += turn
    sp, sz = _fk_tip(robot, start)
    assert np.linalg.norm(sp - p) <= 1e-3 and _angle(sz, z) > 1e-6
    result = fabrikc.solve(robot, p, z, initial=start)
    assert result.converged
    _check_solution(robot, result, p, z)
