"""Following a path: solve_path against one solve per waypoint, steps and jumps, the track
command streamed in chunks, and the path's pictures (issue 15)."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fabrikc
import fabrikc._stream
from fabrikc._steps import bend_coordinates, from_bend_coordinates
from benchmarks._reference import tip_poses
from fabrikc import InputError
from fabrikc.cli import main

from .conftest import EXAMPLES

CASE1 = str(EXAMPLES / "case1.toml")
CASE2 = str(EXAMPLES / "case2.toml")


def smooth_path(robot, n_waypoints, steps, rng):
    """Configurations along a smooth path (bending vectors and lengths interpolated between
    random configurations, ``steps`` poses apart) and their tip poses."""
    cont = np.array([s.type is fabrikc.SegmentType.CONTINUUM for s in robot.segments])
    ways = fabrikc.random_configurations(robot, n_waypoints, rng)
    cfgs = []
    for a, b in zip(ways[:-1], ways[1:]):
        va = a[:, 0:1] * np.stack([np.cos(a[:, 1]), np.sin(a[:, 1])], 1)
        vb = b[:, 0:1] * np.stack([np.cos(b[:, 1]), np.sin(b[:, 1])], 1)
        for s in np.arange(steps) / steps:
            v = (1 - s) * va + s * vb
            cfgs.append(np.stack([np.where(cont, np.hypot(v[:, 0], v[:, 1]), 0.0), np.arctan2(v[:, 1], v[:, 0]), (1 - s) * a[:, 2] + s * b[:, 2]], 1))
    cfgs = np.array(cfgs)
    p, z = tip_poses(robot, cfgs)
    return cfgs, p, z


def _csv(path, positions, directions):
    rows = ["x,y,z,dx,dy,dz"] + [",".join(map(repr, [*p, *d])) for p, d in zip(positions.tolist(), directions.tolist())]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_a_smooth_path_is_followed_without_jumps(case2):
    cfgs, P, Z = smooth_path(case2, 6, 100, np.random.default_rng(1))
    res = fabrikc.solve_path(case2, P, Z, initial=cfgs[0])
    assert res.converged.all() and not res.jump.any() and res.restarts.max() == 0
    p, z = tip_poses(case2, res.configurations)
    assert np.abs(p - P).max() <= 1e-3
    # case 2 has five variables for a five-number pose: the solution is the path's own shape
    own = fabrikc.step_sizes(case2, cfgs[:-1], cfgs[1:])
    assert res.step.max() <= 2 * own.max()
    assert res.step[0] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("seed", [13, 32, 107])
def test_a_robot_without_self_motion_stays_on_the_paths_own_solutions(case2, seed):
    """Case 2's solutions of a pose are isolated, and these paths pass near singular shapes
    where two of them lie close: the tracker alone (no look-ahead) keeps to the nearest
    solution, the path's own shape, where the whole solver's warm finish moved to the other
    one (0.05 away, steps over 2x the path's own)."""
    cfgs, P, Z = smooth_path(case2, 21, 100, np.random.default_rng(seed))
    res = fabrikc.solve_path(case2, P, Z, initial=cfgs[0], lookahead=False)
    assert res.converged.all() and not res.jump.any()
    assert fabrikc.step_sizes(case2, cfgs, res.configurations).max() <= 0.01
    assert res.step.max() <= 1.1 * fabrikc.step_sizes(case2, cfgs[:-1], cfgs[1:]).max()


def test_each_waypoint_starts_from_the_previous_solution(case1):
    # with a baseline method every waypoint is one solve from the last solution
    _cfgs, P, Z = smooth_path(case1, 3, 40, np.random.default_rng(2))
    res = fabrikc.solve_path(case1, P, Z, method="dls")
    previous = None
    for i in range(len(P)):
        one = fabrikc.solve(case1, P[i], Z[i], initial=previous, method="dls")
        assert one.converged == bool(res.converged[i]) and one.iterations == res.iterations[i]
        assert np.abs(one.configuration.as_array() - res.configurations[i]).max() <= 1e-9
        previous = one if one.converged else previous
    assert not res.jump.any() and res.converged.all()
    # the first waypoint, from the default start, has no step; each later one its change
    assert res.step[0] == 0.0
    assert np.allclose(res.step[1:], fabrikc.step_sizes(case1, res.configurations[:-1], res.configurations[1:]))


def _bends(robot, cfg):
    """Bend vectors θ (cos δ, sin δ) / θ_max of a configuration (n, 3): (u_x of every segment, u_y of every segment)."""
    tmax = np.radians([s.max_bend_deg for s in robot.segments])
    return np.concatenate([cfg[:, 0] * np.cos(cfg[:, 1]) / tmax, cfg[:, 0] * np.sin(cfg[:, 1]) / tmax])


def _stationarity(robot, before, after, p, z):
    """The tracker's problem checked separately, by the reference forward kinematics: from
    the configuration ``before`` to ``after``, min |u - u*|² over range-normalized bend
    vectors u (u* = u_before / (1 + β), β in proportion to the target's distance from the
    pose at ``before``) with the tip on (p, z). Returns (the part of u - u*
    in the null space of the rows' Jacobian, which is zero at the optimum (no bend on its
    limit), the rows' largest error)."""
    m = robot.n_segments
    tmax = np.radians([s.max_bend_deg for s in robot.segments])
    lengths = after[:, 2]
    e1 = np.cross(z, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(z, e1)

    def rows(u):
        a, b = u[:m] * tmax, u[m:] * tmax
        tp, tz = tip_poses(robot, np.stack([np.hypot(a, b), np.arctan2(b, a), lengths], 1)[None])
        return np.concatenate([tp[0] - p, robot.reach * np.array([tz[0] @ e1, tz[0] @ e2])])

    u = _bends(robot, after)
    tp, tz = tip_poses(robot, before[None])
    motion = np.sqrt(np.sum((tp[0] - p) ** 2) + robot.reach**2 * ((tz[0] @ e1) ** 2 + (tz[0] @ e2) ** 2)) / robot.reach
    tracking = fabrikc._core.tracking
    goal = _bends(robot, before) / (1.0 + min(tracking.TRACK_PULL * motion, tracking.TRACK_PULL_CAP))
    jac = np.array([(rows(u + 1e-7 * np.eye(2 * m)[j]) - rows(u)) / 1e-7 for j in range(2 * m)]).T
    null = np.eye(2 * m) - np.linalg.pinv(jac) @ jac
    return np.abs(null @ (u - goal)).max(), np.abs(rows(u)).max()


def test_a_redundant_robot_moves_to_the_nearest_shape_pulled_straight(case1):
    """The tracker's answer at a waypoint is the optimum of its problem (checked separately),
    and a smooth path is followed with steps of its own size."""
    cfgs, P, Z = smooth_path(case1, 4, 100, np.random.default_rng(7))
    res = fabrikc.solve_path(case1, P, Z, initial=cfgs[0])
    assert res.converged.all() and not res.jump.any() and res.restarts.max() == 0
    p, z = tip_poses(case1, res.configurations)
    assert np.abs(p - P).max() <= 1e-3 and np.abs(z - Z).max() <= 1e-5
    assert res.step.max() <= 2 * fabrikc.step_sizes(case1, cfgs[:-1], cfgs[1:]).max()
    inside = np.flatnonzero((res.configurations[1:, :, 0] < np.radians(85.0)).all(axis=1)) + 1  # no bend on a limit
    assert len(inside) >= 50
    for i in inside[:: len(inside) // 5]:
        off, err = _stationarity(case1, res.configurations[i - 1], res.configurations[i], P[i], Z[i])
        assert off <= 2e-4 and err <= 1e-3, i


def test_a_target_that_holds_still_leaves_the_robot_as_it_is(case1):
    """The pull towards straight is in proportion to the target's motion: a waypoint repeated
    200 times moves nothing, a bent shape included (a pull per waypoint would straighten it)."""
    cfgs, P, Z = smooth_path(case1, 2, 10, np.random.default_rng(5))
    bent = cfgs[5]
    assert bent[:, 0].max() > np.radians(30.0)
    res = fabrikc.solve_path(case1, np.repeat(P[5:6], 200, axis=0), np.repeat(Z[5:6], 200, axis=0), initial=bent)
    assert res.converged.all() and not res.jump.any()
    assert res.step.max() <= 1e-9
    assert fabrikc.step_sizes(case1, bent, res.configurations[-1]) <= 1e-9


def test_a_slow_motion_is_followed_as_closely_as_a_fast_one(five_segment):
    """The same path sampled ten times finer is followed with steps ten times smaller: the
    pull is per unit of the target's motion, not per waypoint: a fixed pull per waypoint
    would outweigh this five-segment arm's slow motion."""
    arm = five_segment
    ratios = []
    for steps in (100, 1000):
        cfgs, P, Z = smooth_path(arm, 3, steps, np.random.default_rng(1))
        res = fabrikc.solve_path(arm, P, Z, initial=cfgs[0])
        assert res.converged.all() and not res.jump.any()
        ratios.append(res.step.max() / fabrikc.step_sizes(arm, cfgs[:-1], cfgs[1:]).max())
    assert ratios[1] <= 2.0 and ratios[1] <= 1.5 * ratios[0], ratios


def test_the_tracker_keeps_the_limits():
    # the path's own shapes have the middle segment on its 30° limit all along
    robot = fabrikc.Robot((fabrikc.Segment.continuum(50.0, 90.0), fabrikc.Segment.continuum(40.0, 30.0), fabrikc.Segment.continuum(30.0, 90.0)))
    cfgs, _P, _Z = smooth_path(robot, 4, 100, np.random.default_rng(8))
    cfgs[:, 1, 0] = np.radians(30.0)
    P, Z = tip_poses(robot, cfgs)
    res = fabrikc.solve_path(robot, P, Z, initial=cfgs[0])
    assert res.converged.all() and not res.jump.any()
    p, z = tip_poses(robot, res.configurations)
    assert np.abs(p - P).max() <= 1e-3 and np.abs(z - Z).max() <= 1e-5
    assert (res.configurations[:, :, 0] <= np.radians([90.0, 30.0, 90.0]) + 1e-9).all()
    # where the tracker holds the limit its answer may lie far along what self-motion is left;
    # the nearer answer of damped least squares is taken then (tracker alone: 3.99× here)
    assert res.step.max() <= 2 * fabrikc.step_sizes(robot, cfgs[:-1], cfgs[1:]).max()


def test_a_jump_is_reported(case1):
    _cfgs, P, Z = smooth_path(case1, 2, 20, np.random.default_rng(3))
    _cfgs2, P2, Z2 = smooth_path(case1, 2, 20, np.random.default_rng(4))
    res = fabrikc.solve_path(case1, np.vstack([P, P2]), np.vstack([Z, Z2]))
    assert res.converged.all()
    assert res.jump.tolist() == [False] * 20 + [True] + [False] * 19
    assert res.step[20] > res.max_step == 0.1
    tighter = fabrikc.solve_path(case1, P, Z, max_step=1e-4)
    assert tighter.jump[1:].all() and tighter.max_step == 1e-4


def test_an_unreachable_waypoint_does_not_break_the_path(case1):
    _cfgs, P, Z = smooth_path(case1, 2, 100, np.random.default_rng(5))
    P = P.copy()
    P[7] = [0.0, 0.0, 500.0]
    res = fabrikc.solve_path(case1, P, Z)
    assert not res.converged[7] and res.reason(7) == "beyond reach"
    assert res.converged[8:].all() and not res.jump[8:].any()  # waypoint 8 starts from waypoint 6's solution
    assert res.step[8] == pytest.approx(fabrikc.step_sizes(case1, res.configurations[6], res.configurations[8]))


def test_a_far_waypoint_on_a_robot_without_self_motion_is_met(case2):
    """A reachable waypoint far from the last (another random configuration's pose) on case 2:
    from the last solution damped least squares goes to a solution or, where it does not, the
    whole solver does; either way the waypoint is met (the reference kinematics) and its
    step says how far the robot moved."""
    cfgs, P, Z = smooth_path(case2, 2, 100, np.random.default_rng(6))
    far = fabrikc.random_configurations(case2, 4, np.random.default_rng(7))
    P, Z = P.copy(), Z.copy()
    P[[20, 40, 60, 80]], Z[[20, 40, 60, 80]] = tip_poses(case2, far)
    res = fabrikc.solve_path(case2, P, Z, initial=cfgs[0], lookahead=False)
    assert res.converged.all() and np.isfinite(res.configurations).all()
    p, z = tip_poses(case2, res.configurations)
    assert np.abs(p - P).max() <= 1e-3 and np.abs(z - Z).max() <= 1e-5
    assert res.jump[[20, 40, 60, 80]].all()


def test_tendon_steps(tmp_path):
    from .test_tendons import TDCR

    path = tmp_path / "tdcr.toml"
    path.write_text(TDCR)
    robot = fabrikc.load_robot(path)
    cfgs, P, Z = smooth_path(robot, 3, 30, np.random.default_rng(6))
    res = fabrikc.solve_path(robot, P, Z, initial=cfgs[0])
    act = fabrikc.actuation(robot, res.configurations).tendons
    before = np.vstack([fabrikc.actuation(robot, cfgs[0]).tendons[None], act[:-1]])
    assert np.allclose(res.tendon_step, np.abs(act - before).max(axis=1))
    assert fabrikc.solve_path(fabrikc.load_robot(CASE1), P[:0] * 0 + [[0, 0, 100]], None).tendon_step is None


def test_bad_options():
    robot = fabrikc.load_robot(CASE1)
    with pytest.raises(InputError, match=r"^max_step: max_step must be a positive number, got -1$"):
        fabrikc.solve_path(robot, [[0, 0, 100.0]], max_step=-1)
    with pytest.raises(InputError, match=r"^positions must have shape \(N, 3\), got \(3,\)$"):
        fabrikc.solve_path(robot, [0, 0, 100.0])


def test_track_streams_in_chunks_and_carries_the_start(tmp_path, capsys, monkeypatch, case1):
    _cfgs, P, Z = smooth_path(case1, 3, 30, np.random.default_rng(7))
    path = _csv(tmp_path / "path.csv", P, Z)
    whole = fabrikc.solve_path(case1, P, Z)
    monkeypatch.setattr(fabrikc._stream, "OUTPUT_CHUNK", 7)  # chunk boundaries inside the path
    assert main(["track", CASE1, "--path", str(path)]) == 0
    captured = capsys.readouterr()
    lines = [json.loads(line) for line in captured.out.splitlines()]
    assert captured.err == "fabrikc: 60 rows, 60 converged, 0 jumps\n"
    assert [line["row"] for line in lines] == list(range(1, 61))
    assert [line["jump"] for line in lines] == whole.jump.tolist()
    assert np.allclose([line["step"] for line in lines], whole.step)
    for i, line in enumerate(lines):
        assert line == {**whole.to_dict(i), "step": line["step"], "jump": line["jump"], "row": i + 1}
    assert main(["track", CASE1, "--path", str(path), "--format", "csv", "--max-step", "0.5"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert list(rows[0])[-2:] == ["step", "jump"] and len(rows) == 60


def test_track_bad_input(tmp_path, capsys):
    assert main(["track", CASE1, "--path", str(tmp_path / "missing.csv")]) == 2
    assert capsys.readouterr().err.startswith(f"fabrikc: {tmp_path / 'missing.csv'}: cannot read targets file")
    assert main(["track", CASE1, "--path", "-", "--max-step", "0"]) == 2
    assert capsys.readouterr().err == "fabrikc track: argument --max-step: must be a positive number, got 0\n"


@pytest.mark.parametrize("ext", [".gif", ".html"])
def test_plot_plays_a_path(tmp_path, capsys, case2, ext):
    pytest.importorskip("matplotlib")
    _cfgs, P, Z = smooth_path(case2, 2, 12, np.random.default_rng(8))
    path = _csv(tmp_path / "path.csv", P, Z)
    out = tmp_path / f"path{ext}"
    assert main(["plot", CASE2, "--path", str(path), "--out", str(out)]) == 0
    assert json.loads(capsys.readouterr().out) == {"out": str(out), "waypoints": 12, "converged": 12, "jumps": 0, "units": "mm"}
    if ext == ".gif":
        from PIL import Image

        with Image.open(out) as im:
            assert im.n_frames == 12
    else:
        text = out.read_text()
        assert text.count('"name":"11"') == 1 and "waypoint " in text
    assert main(["plot", CASE2, "--path", str(path), "--out", str(tmp_path / "x.png")]) == 2
    assert capsys.readouterr().err == "fabrikc plot: --path plays a .gif or an .html, got 'x.png'\n"


def _planned_and_alone(robot, seed):
    """Seed ``seed``'s path (2000 waypoints) by solve_path with and without the look-ahead:
    (the path's own largest step, the tracker alone's PathResult, the planned one's), the
    planned path checked: every waypoint converged and a solution (the reference kinematics),
    within the bending limits, no jump, every step within 2x the path's own and as step_sizes gives it."""
    cfgs, P, Z = smooth_path(robot, 21, 100, np.random.default_rng(seed))
    own = fabrikc.step_sizes(robot, cfgs[:-1], cfgs[1:]).max()
    alone = fabrikc.solve_path(robot, P, Z, initial=cfgs[0], lookahead=False)
    planned = fabrikc.solve_path(robot, P, Z, initial=cfgs[0])
    assert alone.converged.all()
    assert planned.converged.all() and not planned.jump.any() and planned.step.max() <= 2 * own
    p, z = tip_poses(robot, planned.configurations)
    assert np.abs(p - P).max() <= 1e-3 and np.abs(z - Z).max() <= 1e-5
    limits = np.radians([s.max_bend_deg if s.type is fabrikc.SegmentType.CONTINUUM else 180.0 for s in robot.segments])
    assert (planned.configurations[:, :, 0] <= limits + 1e-9).all()
    assert np.allclose(planned.step[1:], fabrikc.step_sizes(robot, planned.configurations[:-1], planned.configurations[1:]))
    return own, alone, planned


def _changed(alone, planned):
    """The waypoints whose planned solution is not the tracker's own."""
    return np.flatnonzero(np.abs(planned.configurations - alone.configurations).max(axis=(1, 2)) > 0)


def test_the_path_is_planned_again_where_the_tracked_branch_ends(case1):
    """Seed 2's path: the tracker alone slides along a limit before waypoint 1400, steps of
    about 6x the path's own. solve_path's look-ahead joins the branch after the slide over the
    waypoints before it: every step within 2x the path's own, every waypoint a solution (checked
    by the reference kinematics), and the path away from the slide the tracker's own."""
    own, alone, planned = _planned_and_alone(case1, 2)
    assert alone.step.max() > 4 * own
    changed = _changed(alone, planned)
    assert 0 < len(changed) <= 400 and changed.min() >= 1000 and changed.max() < 1500


def test_an_event_neither_tracked_branch_mends_is_planned_on_another_solution(case1):
    """Seed 26's path: the tracker alone steps 2.4x the path's own largest step near waypoint
    1200, and the branch after that event, tracked back, runs into a limit too, so no blend of
    the two keeps within 2x. Another solution of a waypoint before the event (solve_all's),
    tracked over it, is blended in instead: every step within 2x the path's own, every
    waypoint a solution (checked by the reference kinematics) within the limits, the path
    away from the event (beyond the branch's BACK waypoints) the tracker's own."""
    own, alone, planned = _planned_and_alone(case1, 26)
    assert alone.step.max() > 2.3 * own
    changed = _changed(alone, planned)
    assert 0 < len(changed) <= 700 and changed.min() >= 550 and changed.max() < 1300  # the event at 1176; the branch joins up to 512 before


def test_a_pull_far_along_the_self_motion_is_not_taken_in_one_step(five_segment):
    """Seed 21's path on the five-segment arm starts strongly bent, its direction turning
    fast: the pulled optimum lies about 3x the path's step along the self-motion from each
    waypoint's solution, and the nearest solution (damped least squares') is kept instead. The
    tracker alone never takes the pull in one step: every step within 2x the path's own (a
    guard at 3x the last step let it pass at waypoint 17, 2.1x)."""
    own, alone, planned = _planned_and_alone(five_segment, 21)
    assert alone.converged.all() and alone.step.max() <= 2 * own


def test_another_solution_is_looked_for_close_before_an_event_and_all_along_its_family():
    """Seed 70's path on three 120° segments: the tracked solution slides along the last
    segment's limit into the knot at waypoint 300, steps of 3x the path's own. solve_all's
    solutions of a waypoint just before (8 before it) form one family from the tracked
    solution to the path's own, 0.28 away; the nearest few, close to the limit, run into it
    too. Those spread along the family, tracked over the event, are blended in: every step
    within 2x the path's own, every waypoint a solution within the limits."""
    robot = fabrikc.Robot(tuple(fabrikc.Segment.continuum(40.0, 120.0, fabrikc.Tendons.evenly(3, 3.0, offset_deg=40.0 * k)) for k in range(3)))
    own, alone, planned = _planned_and_alone(robot, 70)
    assert alone.step[250:350].max() > 2.5 * own
    changed = _changed(alone, planned)
    assert changed.size and changed.min() >= 100 and planned.step[250:350].max() <= 2 * own


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_bend_coordinates_are_undone_by_from_bend_coordinates(seed):
    """A configuration of continuum (fixed and extensible) and straight segments, to bend-vector
    coordinates and back: θ and the lengths again; δ again where θ > 0 (δ of a straight bend is
    the one given as ``like``)."""
    robot = fabrikc.Robot((fabrikc.Segment.prismatic(0.0, 20.0), fabrikc.Segment.continuum(50.0, 120.0),
                           fabrikc.Segment.continuum((30.0, 45.0), 90.0), fabrikc.Segment.rigid(5.0)))
    cfg = fabrikc.random_configurations(robot, 8, np.random.default_rng(seed))
    cfg[0, 1, 0] = 0.0  # a straight continuum segment
    back = from_bend_coordinates(robot, bend_coordinates(robot, cfg), cfg)
    assert np.allclose(back[..., 0], cfg[..., 0], atol=1e-12) and np.allclose(back[..., 2], cfg[..., 2], atol=1e-12)
    bent = cfg[..., 0] > 0
    assert np.allclose(np.cos(back[..., 1][bent] - cfg[..., 1][bent]), 1.0, atol=1e-12)
    assert np.array_equal(back[0, 1, 1], cfg[0, 1, 1])


def test_a_slide_that_runs_to_the_paths_end_is_joined_to_another_solution_of_its_last_waypoint(case1):
    """A path ten times finer (seed 11) whose tracked solution slides along a limit over its
    last waypoints (10x its own largest step): there is no solution after the slide to track
    back from, so the later branch is tracked back from another solution of the last
    waypoint (solve_all's, nearest the shape before the slide)."""
    cfgs, P, Z = smooth_path(case1, 3, 1000, np.random.default_rng(11))
    own = fabrikc.step_sizes(case1, cfgs[:-1], cfgs[1:]).max()
    alone = fabrikc.solve_path(case1, P, Z, initial=cfgs[0], lookahead=False)
    planned = fabrikc.solve_path(case1, P, Z, initial=cfgs[0])
    assert alone.step[-10:].max() > 4 * own
    assert planned.converged.all() and not planned.jump.any() and planned.step.max() <= 2 * own
    p, z = tip_poses(case1, planned.configurations)
    assert np.abs(p - P).max() <= 1e-3 and np.abs(z - Z).max() <= 1e-5
    assert fabrikc.step_sizes(case1, alone.configurations[-1], planned.configurations[-1]) > 10 * own


def test_a_slide_along_a_limit_on_to_the_paths_end_is_joined_to_the_branch_tracked_back_from_it(case1):
    """A path ten times finer (seed 4) whose tracked solution reaches the first segment's limit
    near waypoint 1700 and slides along it to the end, 2.4-2.6x its own largest step: the
    solutions just after the event lie on the limit too, but the branch tracked back from the
    last waypoint's solution leaves it, and is blended in before the event. Every step within
    2x the path's own, every waypoint a solution, the last waypoint's the tracker's own."""
    cfgs, P, Z = smooth_path(case1, 3, 1000, np.random.default_rng(4))
    own = fabrikc.step_sizes(case1, cfgs[:-1], cfgs[1:]).max()
    alone = fabrikc.solve_path(case1, P, Z, initial=cfgs[0], lookahead=False)
    planned = fabrikc.solve_path(case1, P, Z, initial=cfgs[0])
    assert alone.step[1700:].max() > 2.3 * own and (alone.configurations[1750:, 0, 0] >= np.pi / 2 - 1e-9).all()
    assert planned.converged.all() and not planned.jump.any() and planned.step.max() <= 2 * own
    p, z = tip_poses(case1, planned.configurations)
    assert np.abs(p - P).max() <= 1e-3 and np.abs(z - Z).max() <= 1e-5
    assert np.array_equal(planned.configurations[-1], alone.configurations[-1])
    changed = _changed(alone, planned)
    assert changed.size and changed.min() >= 1000


def test_a_full_pose_path_is_planned_again_too(five_segment):
    """Full-pose waypoints on the five-segment arm (seed 3): the tracker alone steps over 3x
    the path's own largest step; with the look-ahead (its blends solved by FABRIKc, the roll
    met) within 2x, every waypoint's frame checked by the reference kinematics."""
    from benchmarks._reference import rotation_angles, tip_frames

    arm = five_segment
    cfgs, _P, _Z = smooth_path(arm, 11, 100, np.random.default_rng(3))
    p, frames = tip_frames(arm, cfgs)
    own = fabrikc.step_sizes(arm, cfgs[:-1], cfgs[1:]).max()
    alone = fabrikc.solve_path(arm, p, orientations=frames, initial=cfgs[0], lookahead=False)
    planned = fabrikc.solve_path(arm, p, orientations=frames, initial=cfgs[0])
    assert alone.step.max() > 3 * own
    assert planned.converged.all() and planned.step.max() <= 2 * own
    q, got = tip_frames(arm, planned.configurations)
    assert np.abs(q - p).max() <= 1e-3 and rotation_angles(got, frames).max() <= 1e-6
