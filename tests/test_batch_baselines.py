"""solve_batch and the Jacobian baselines, checked by independent forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

import fabrikc
from fabrikc import InputError


def test_solve_batch_matches_solve_and_verifies(case1, case2):
    for robot in (case1, case2):
        positions, directions = fabrikc.random_targets(robot, 200, np.random.default_rng(31))
        batch = fabrikc.solve_batch(robot, positions, directions)
        assert len(batch) == 200 and batch.converged.all()
        assert batch.configurations.shape == (200, robot.n_segments, 3)
        for i in range(0, 200, 20):
            single = fabrikc.solve(robot, positions[i], directions[i])
            assert single.converged == batch.converged[i]
            # the parallel kernel is compiled separately: equal up to rounding
            np.testing.assert_allclose(batch.configurations[i], single.configuration.as_array(), atol=1e-6)
            fk = fabrikc.forward(robot, batch.configurations[i])
            assert np.linalg.norm(fk.tip_position - positions[i]) <= 1e-3
            np.testing.assert_allclose(batch.tip_positions[i], fk.tip_position, atol=1e-12)


def test_solve_batch_position_only_and_empty(case1):
    positions, _ = fabrikc.random_targets(case1, 50, np.random.default_rng(32))
    batch = fabrikc.solve_batch(case1, positions)
    assert batch.converged.all() and np.all(batch.direction_error == 0.0)
    empty = fabrikc.solve_batch(case1, np.zeros((0, 3)))
    assert len(empty) == 0


def test_solve_batch_deterministic_and_inputs_untouched(case2):
    positions, directions = fabrikc.random_targets(case2, 100, np.random.default_rng(33))
    before = positions.copy(), directions.copy()
    a = fabrikc.solve_batch(case2, positions, directions)
    b = fabrikc.solve_batch(case2, positions, directions)
    np.testing.assert_array_equal(a.configurations, b.configurations)
    np.testing.assert_array_equal(positions, before[0])
    np.testing.assert_array_equal(directions, before[1])


def test_batch_result_is_read_only_and_its_configurations_match(case2):
    positions, directions = fabrikc.random_targets(case2, 20, np.random.default_rng(34))
    b = fabrikc.solve_batch(case2, positions, directions)
    for name in ("converged", "iterations", "position_error", "direction_error", "within_limits", "restarts",
                 "configurations", "tip_positions", "tip_directions"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(b, name).flat[0] = 0
    for i in (0, 7, 19):
        cfg = b.configuration(i)
        np.testing.assert_array_equal(cfg.as_array(), b.configurations[i])
        obj = b.to_dict(i)
        assert obj["configuration"] == cfg.to_list()
        assert [seg["length"] for seg in obj["configuration"]] == b.configurations[i, :, 2].tolist()


def test_solve_batch_bad_input(case1):
    with pytest.raises(InputError, match=r"^positions must have shape \(N, 3\), got \(4,\)$"):
        fabrikc.solve_batch(case1, np.zeros(4))
    bad = np.zeros((3, 3))
    bad[2, 1] = np.nan
    with pytest.raises(InputError, match=r"^positions row 2: values must be finite$"):
        fabrikc.solve_batch(case1, bad)
    with pytest.raises(InputError, match=r"^directions row 1: must be non-zero$"):
        fabrikc.solve_batch(case1, np.ones((2, 3)), np.array([[0, 0, 1.0], [0, 0, 0]]))
    with pytest.raises(InputError, match=r"^directions has 1 rows but positions has 2$"):
        fabrikc.solve_batch(case1, np.ones((2, 3)), np.array([[0, 0, 1.0]]))


@pytest.mark.parametrize("method", ["jacobian", "dls"])
def test_baselines_are_honest(case1, case2, method):
    for robot in (case1, case2):
        positions, directions = fabrikc.random_targets(robot, 60, np.random.default_rng(34))
        ok = 0
        for p, z in zip(positions, directions):
            result = fabrikc.solve(robot, p, z, method=method, max_iter=300)
            assert result.method == method and result.within_limits
            fk = fabrikc.forward(robot, result.configuration)
            assert result.position_error == pytest.approx(np.linalg.norm(fk.tip_position - p), abs=1e-9)
            if result.converged:
                assert np.linalg.norm(fk.tip_position - p) <= 1e-3
            ok += result.converged
        assert ok >= 30  # they do solve most targets: a fair rival, not a strawman


def test_dls_solves_position_only(case1):
    positions, _ = fabrikc.random_targets(case1, 30, np.random.default_rng(35))
    assert all(fabrikc.solve(case1, p, method="dls").converged for p in positions)
