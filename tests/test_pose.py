"""Full-pose targets (``orientation=``) and every solution (``solve_all``), checked by a tip frame
composed here from eqs. (1)–(2) (not the library's forward kinematics)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fabrikc
from fabrikc import Robot, Segment
from fabrikc.cli import main
from fabrikc._orientation import quaternion_of, quaternions_of, rotation_of


def _rot(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K  # Rodrigues


def _tip_frame(robot, cfg):
    """Tip position and rotation: each continuum segment turns its frame by θ about the base-frame
    axis (sin δ, cos δ, 0) (eq. 2) after moving L/θ·[cos δ (1 − cos θ), sin δ (cos θ − 1), sin θ]
    (eq. 1); straight segments move along z."""
    R = np.asarray(robot.base_rotation, dtype=float)
    p = np.asarray(robot.base_position, dtype=float)
    for seg, (th, de, ln) in zip(robot.segments, np.asarray(cfg)):
        if seg.type is not fabrikc.SegmentType.CONTINUUM or th == 0.0:
            p = p + ln * R[:, 2]
            continue
        p = p + R @ (ln / th * np.array([math.cos(de) * (1 - math.cos(th)), math.sin(de) * (math.cos(th) - 1), math.sin(th)]))
        R = R @ _rot([math.sin(de), math.cos(de), 0.0], th)
    return p, R


def _angle_between(R, S):
    """The angle of Rᵀ S: sin from its skew part, cos from its trace (acos alone is ~1e-8 off near 0)."""
    M = R.T @ S
    sin = np.linalg.norm([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]]) / 2.0
    return math.atan2(sin, (np.trace(M) - 1.0) / 2.0)


def _pose_of(robot, rng):
    cfg = fabrikc.random_configuration(robot, rng).as_array()
    return _tip_frame(robot, cfg)


def _check(robot, result, p, R):
    tp, tR = _tip_frame(robot, result.configuration.as_array())
    assert np.linalg.norm(tp - p) <= result.tol
    assert _angle_between(tR, R) <= 1e-6
    assert result.within_limits and result.orientation_error <= 1e-6
    assert result.orientation_error == pytest.approx(_angle_between(tR, R), abs=1e-12)


FIVE = Robot(tuple(Segment.continuum(L, 90.0) for L in (60.0, 50.0, 40.0, 30.0, 20.0)), name="five-segment")


@pytest.mark.parametrize("name", ["case1", "case2", "five"])
@given(seed=st.integers(0, 2**32 - 1), quaternion=st.booleans())
@settings(max_examples=60, deadline=None)
def test_reachable_full_poses_are_solved(name, seed, quaternion, request):
    robot = FIVE if name == "five" else request.getfixturevalue(name)
    p, R = _pose_of(robot, np.random.default_rng(seed))
    orientation = quaternion_of(R) if quaternion else R
    result = fabrikc.solve(robot, p, orientation=orientation)
    assert result.converged, (seed, result.position_error, result.orientation_error, result.reason)
    _check(robot, result, p, R)
    assert np.allclose(result.tip_orientation, _tip_frame(robot, result.configuration.as_array())[1], atol=1e-12)


def test_batch_and_path_of_full_poses_match_the_single_solve(case1):
    rng = np.random.default_rng(3)
    poses = [_pose_of(case1, rng) for _ in range(40)]
    P = np.array([p for p, _ in poses])
    Rs = np.array([R for _, R in poses])
    batch = fabrikc.solve_batch(case1, P, orientations=Rs)
    assert batch.converged.all() and batch.has_orientation
    quat = fabrikc.solve_batch(case1, P, orientations=np.array([quaternion_of(R) for R in Rs]))
    assert quat.converged.all()
    for i in range(0, 40, 7):
        single = fabrikc.solve(case1, P[i], orientation=Rs[i])
        assert np.allclose(batch.configurations[i], single.configuration.as_array(), atol=1e-9)
        row, one = batch.to_dict(i), single.to_dict()  # equal up to rounding: the batch kernel is compiled apart
        assert row.keys() == one.keys() and row["orientation_error"] <= 1e-6 and one["orientation_error"] <= 1e-6
        assert np.allclose(row["tip"]["quaternion"], one["tip"]["quaternion"], atol=1e-9)
        assert np.allclose(batch.tip_orientations[i], _tip_frame(case1, batch.configurations[i])[1], atol=1e-12)
    path = fabrikc.solve_path(case1, P[:5], orientations=Rs[:5])
    assert path.converged.all() and path.orientation_error.max() <= 1e-6


def test_a_pose_of_a_five_variable_robot_it_does_not_reach_is_not_converged(case2):
    p, R = _pose_of(case2, np.random.default_rng(8))
    rolled = R @ _rot([0, 0, 1], 0.7)  # the same position and direction, another roll
    result = fabrikc.solve(case2, p, orientation=rolled, max_iter=300)
    assert not result.converged and result.reason == "not converged"
    assert result.orientation_error > 1e-3
    assert fabrikc.solve(case2, p, orientation=R).converged  # the roll it reaches


def test_direction_and_orientation_must_agree(case1):
    p, R = _pose_of(case1, np.random.default_rng(2))
    assert fabrikc.solve(case1, p, R[:, 2] * 3.0, orientation=R).converged  # agreeing (any length)
    with pytest.raises(fabrikc.InputError, match=r"^target direction and orientation disagree: the orientation's z axis is 0\.1 rad from the direction$"):
        fabrikc.solve(case1, p, _rot(R[:, 0], 0.1) @ R[:, 2], orientation=R)


@pytest.mark.parametrize(("orientation", "message"), [
    ([1.0, 0.0, 0.0], r"^target orientation must be a 3x3 rotation matrix or a quaternion \(w, x, y, z\), got shape \(3,\)$"),
    ([0.0, 0.0, 0.0, 0.0], r"^target orientation quaternion must be non-zero, got \[0\.0, 0\.0, 0\.0, 0\.0\]$"),
    ([1.0, float("nan"), 0.0, 0.0], r"^target orientation must be finite, got \[1\.0, nan, 0\.0, 0\.0\]$"),
    (np.diag([1.0, 1.0, -1.0]), r"^target orientation must be a rotation matrix \(orthonormal, determinant \+1\): \|RᵀR - I\| = 0, det = -1$"),
    (2.0 * np.eye(3), r"^target orientation must be a rotation matrix \(orthonormal, determinant \+1\): \|RᵀR - I\| = 3, det = 8$"),
    ("abc", r"^target orientation must be a 3x3 rotation matrix or a quaternion \(w, x, y, z\)$"),
])
def test_bad_orientations_are_one_line_errors(case1, orientation, message):
    with pytest.raises(fabrikc.InputError, match=message):
        fabrikc.solve(case1, [0.0, 0.0, 100.0], orientation=orientation)


def test_orientation_needs_the_fabrikc_method(case1):
    with pytest.raises(fabrikc.InputError, match=r"^orientation targets are solved by method 'fabrikc' only, got 'dls'$"):
        fabrikc.solve(case1, [0.0, 0.0, 100.0], orientation=np.eye(3), method="dls")
    with pytest.raises(fabrikc.InputError, match=r"^orientations row 1: quaternion must be non-zero$"):
        fabrikc.solve_batch(case1, np.zeros((2, 3)), orientations=[[1.0, 0, 0, 0], [0.0, 0, 0, 0]])


def test_quaternions_round_trip_against_the_matrix():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(500, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    q[q[:, 0] < 0] *= -1
    R = np.array([np.array(rotation_of(v)).reshape(3, 3) for v in q])
    for v, M in zip(q, R):
        assert np.allclose(M, _rot(v[1:], 2 * math.atan2(np.linalg.norm(v[1:]), v[0])), atol=1e-12)  # axis-angle
    assert np.abs(quaternions_of(R[:, :, 0], R[:, :, 2]) - q).max() < 1e-12
    assert quaternion_of(np.eye(3)) == [1.0, 0.0, 0.0, 0.0]
    assert np.allclose(quaternion_of(_rot([1, 0, 0], math.pi)), [0.0, 1.0, 0.0, 0.0], atol=1e-15)  # a half turn: w = 0


def _exhaustive(robot, p, R, starts=400):
    """Every solution a dense search finds: fabrikc.solve from many random starts (not
    solve_all's Halton starts), each checked here, deduplicated by step_sizes."""
    rng = np.random.default_rng(99)
    found = []
    for _ in range(starts):
        r = fabrikc.solve(robot, p, orientation=R, initial=fabrikc.random_configuration(robot, rng), max_iter=60)
        if not r.converged:
            continue
        c = r.configuration.as_array()
        if not found or fabrikc.step_sizes(robot, np.array(found), c).min() > fabrikc.DISTINCT_TOL:
            found.append(c)
    return found


def test_solve_all_finds_the_solutions_of_full_poses(case1):
    rng = np.random.default_rng(21)
    for _ in range(4):
        p, R = _pose_of(case1, rng)
        sols = fabrikc.solve_all(case1, p, orientation=R)
        assert not sols.continuous and 1 <= len(sols) and sols.starts >= 1 and 1 <= sols.last_new_start <= sols.starts
        for r in sols:
            _check(case1, r, p, R)
        cfgs = np.asarray(sols.configurations)
        for a in range(len(cfgs)):
            for b in range(a):
                assert fabrikc.step_sizes(case1, cfgs[a], cfgs[b]) > fabrikc.DISTINCT_TOL
        for c in _exhaustive(case1, p, R):
            assert fabrikc.step_sizes(case1, cfgs, c).min() <= 1e-2


def test_solve_all_ranks_and_limits(case1):
    p, R = _pose_of(case1, np.random.default_rng(5))
    by_bend = fabrikc.solve_all(case1, p, orientation=R, rank="least_bend")
    bends = [float((c[:, 0] ** 2).sum()) for c in by_bend.configurations]
    assert bends == sorted(bends)
    start = np.asarray(by_bend.configurations[-1])
    near = fabrikc.solve_all(case1, p, orientation=R, initial=start)
    assert fabrikc.step_sizes(case1, start, near.configurations[0]) <= fabrikc.DISTINCT_TOL
    assert len(fabrikc.solve_all(case1, p, orientation=R, max_solutions=1)) == 1
    with pytest.raises(fabrikc.InputError, match=r"^unknown rank 'most' \(one of start, least_bend, clearance\)$"):
        fabrikc.solve_all(case1, p, orientation=R, rank="most")
    with pytest.raises(fabrikc.InputError, match=r"^max_solutions must be a positive integer, got 0$"):
        fabrikc.solve_all(case1, p, orientation=R, max_solutions=0)


def test_solve_all_of_a_self_motion_spreads_members_along_the_family():
    p, z = np.array([10.0, 30.0, 150.0]), np.array([0.0, 0.5, 1.0])
    sols = fabrikc.solve_all(FIVE, p, z, max_solutions=8)
    assert sols.continuous and len(sols) == 8
    cfgs = np.asarray(sols.configurations)
    gaps = [fabrikc.step_sizes(FIVE, np.delete(cfgs, i, axis=0), cfgs[i]).min() for i in range(8)]
    assert min(gaps) > 0.05  # spread out, not 8 near-copies of one shape
    for r in sols:
        tp, tR = _tip_frame(FIVE, r.configuration.as_array())
        assert np.linalg.norm(tp - p) <= r.tol and math.acos(min(1.0, tR[:, 2] @ z / np.linalg.norm(z))) <= 1.05e-6


def test_micsolver_demo_has_exactly_two_solutions_within_180_degrees():
    robot = Robot(tuple(Segment.continuum(1.0, 180.0) for _ in range(3)), units="m")
    q = (0.0980171403, 0.4776886688, 0.1723710510, -0.8558588649)
    sols = fabrikc.solve_all(robot, [-0.4, 1.1, 0.8], orientation=q)
    assert len(sols) == 2 and not sols.continuous
    R = np.array(rotation_of(q)).reshape(3, 3)
    for r in sols:
        _check(robot, r, np.array([-0.4, 1.1, 0.8]), R)


def test_cli_solves_full_poses_and_every_solution(tmp_path, capsys, case1):
    p, R = _pose_of(case1, np.random.default_rng(4))
    q = quaternion_of(R)
    robot_file = "examples/case1.toml"
    assert main(["solve", robot_file, "--target", *map(str, p), "--orientation", *map(str, q)]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["converged"] and obj["orientation_error"] <= 1e-6
    assert np.allclose(obj["tip"]["quaternion"], q, atol=1e-6)
    assert main(["solve", robot_file, "--target", *map(str, p), "--orientation", *map(str, q), "--all", "--rank", "least_bend"]) == 0
    every = json.loads(capsys.readouterr().out)
    assert every["count"] == len(every["solutions"]) >= 1 and every["continuous"] is False
    assert all(s["converged"] for s in every["solutions"])
    assert main(["solve", robot_file, "--target", *map(str, p), "--orientation", *map(str, q), "--all", "--max-solutions", "1"]) == 0
    assert json.loads(capsys.readouterr().out)["count"] == 1
    csv_file = tmp_path / "poses.csv"
    csv_file.write_text("x,y,z,qw,qx,qy,qz\n" + ",".join(map(str, [*p, *q])) + "\n")
    assert main(["solve", robot_file, "--targets", str(csv_file), "--format", "csv"]) == 0
    header, row = capsys.readouterr().out.splitlines()
    cells = dict(zip(header.split(","), row.split(",")))
    assert cells["converged"] == "true" and float(cells["orientation_error"]) <= 1e-6
    csv_file.write_text("x,y,z,qw,qx,qy,qz\n1,2,3,0,0,0,0\n")
    assert main(["solve", robot_file, "--targets", str(csv_file)]) == 2
    assert capsys.readouterr().err == f"fabrikc: {csv_file}: row 1: quaternion (qw, qx, qy, qz) is zero\n"
    assert main(["solve", robot_file, "--targets", str(csv_file), "--all"]) == 2
    assert "--all goes with --target" in capsys.readouterr().err
    assert main(["solve", robot_file, "--target", *map(str, p), "--rank", "least_bend"]) == 2
    assert capsys.readouterr().err == "fabrikc solve: --max-solutions and --rank go with --all\n"
    scene = tmp_path / "scene.toml"
    scene.write_text('units = "mm"\n[[obstacles]]\ntype = "sphere"\ncenter = [100.0, 100.0, 0.0]\nradius = 5.0\n')
    assert main(["solve", robot_file, "--target", *map(str, p), "--orientation", *map(str, q), "--scene", str(scene)]) == 0
    among = json.loads(capsys.readouterr().out)
    assert among["converged"] and among["orientation_error"] <= 1e-6 and among["clearance"]["distance"] > 0.0
    assert main(["plot", robot_file, "--target", *map(str, p), "--orientation", *map(str, q), "--all", "--out", str(tmp_path / "all.png")]) == 0
    assert json.loads(capsys.readouterr().out)["count"] >= 1 and (tmp_path / "all.png").stat().st_size > 10_000


def test_full_poses_among_obstacles_clear_the_scene():
    from pathlib import Path

    from tests.test_obstacles import sampled_clearance

    data = Path(__file__).resolve().parents[1] / "benchmarks" / "data" / "crsolver"
    robot = fabrikc.load_robot(data / "robots" / "cr4x.toml")
    scene = fabrikc.load_scene(data / "scenes" / "octahedron.toml")
    targets = np.loadtxt(data / "cr4x_octahedron.pose.csv", delimiter=",", skiprows=1)[:12]
    for row in targets:
        r = fabrikc.solve(robot, row[:3], orientation=row[3:], obstacles=scene, tol=1e-5)
        assert r.converged, r.reason
        R = np.array(rotation_of(row[3:])).reshape(3, 3)
        tp, tR = _tip_frame(robot, r.configuration.as_array())
        assert np.linalg.norm(tp - row[:3]) <= 1e-5 and _angle_between(tR, R) <= 1e-6
        assert r.clearance.distance >= 0.0 and sampled_clearance(robot, r.configuration, scene.obstacles) >= r.clearance.distance - 1e-12
    batch = fabrikc.solve_batch(robot, targets[:, :3], orientations=targets[:, 3:], obstacles=scene, tol=1e-5)
    assert batch.converged.all() and batch.has_orientation and (batch.clearance[:, 0] >= 0.0).all()
    assert batch.orientation_error.max() <= 1e-6


def test_solve_all_among_obstacles_keeps_the_clear_solutions(capsys):
    from pathlib import Path

    from tests.test_obstacles import sampled_clearance

    data = Path(__file__).resolve().parents[1] / "benchmarks" / "data" / "crsolver"
    robot = fabrikc.load_robot(data / "robots" / "cr3.toml")  # six variables: finitely many solutions of a full pose
    scene = fabrikc.load_scene(data / "scenes" / "octahedron.toml")
    row = np.loadtxt(data / "cr3_octahedron.pose.csv", delimiter=",", skiprows=1)[0]
    blind = fabrikc.solve_all(robot, row[:3], orientation=row[3:], tol=1e-5)
    among = fabrikc.solve_all(robot, row[:3], orientation=row[3:], tol=1e-5, obstacles=scene, rank="clearance")
    assert 1 <= len(among) and len(among) + among.in_collision == len(blind)
    distances = [r.clearance.distance for r in among]
    assert distances == sorted(distances, reverse=True) and all(r.converged for r in among)
    for r in among:
        assert sampled_clearance(robot, r.configuration, scene.obstacles) >= r.clearance.distance - 1e-12 >= -1e-12
    for r in blind:  # every blind solution is a member exactly when it clears the scene
        clear = fabrikc.clearance(robot, r.configuration, scene).distance >= 0.0
        assert clear == any(fabrikc.step_sizes(robot, r.configuration.as_array(), c) <= fabrikc.DISTINCT_TOL for c in among.configurations)
    with pytest.raises(fabrikc.InputError, match=r"^rank 'clearance' ranks solutions among obstacles: give obstacles=$"):
        fabrikc.solve_all(robot, row[:3], orientation=row[3:], rank="clearance")
    robot_file = str(data / "robots" / "cr3.toml")
    args = ["--target", *map(str, row[:3]), "--orientation", *map(str, row[3:]), "--tol", "1e-5", "--all"]
    assert main(["solve", robot_file, *args, "--scene", str(data / "scenes" / "octahedron.toml"), "--rank", "clearance"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["count"] == len(among) and obj["in_collision"] == among.in_collision
    assert [s["clearance"]["distance"] for s in obj["solutions"]] == pytest.approx(distances)


def test_trace_records_a_full_pose_solve(case1):
    p, R = _pose_of(case1, np.random.default_rng(6))
    rec = fabrikc.trace(case1, p, orientation=R)
    assert rec.result.converged and rec.result.orientation_error <= 1e-6
    _check(case1, rec.result, p, R)
    assert np.allclose(rec.target_direction, R[:, 2]) and len(rec.snapshots) >= 3
