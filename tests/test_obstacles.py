"""Scenes, clearance and solving among obstacles (issue 14, first step).

Clearance is checked against a dense sampling written here from the independent forward
kinematics of benchmarks/_reference (the backbone of segment i at arc length s is the tip of
the chain cut there, bent by θ·s/L), never against the solver's own geometry."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fabrikc
from benchmarks._reference import backbone_points, tip_poses
from fabrikc import Box, Capsule, HalfSpace, Scene, Segment, Sphere
from fabrikc.cli import main

CRSOLVER = Path(__file__).resolve().parents[1] / "benchmarks" / "data" / "crsolver"


def sampled_clearance(robot, cfg, obstacles, k=4001):
    """min over k backbone points per segment of (signed distance − body radius)."""
    rows = cfg.as_array()
    best = np.inf
    for i, seg in enumerate(robot.segments):
        points = backbone_points(robot, rows, i, k)
        for ob in obstacles:
            best = min(best, float(ob.distance(points).min()) - seg.radius)
    return best


def _robot(radius=0.5):
    return fabrikc.Robot((Segment.continuum(40.0, 120.0, radius=radius), Segment.continuum((20.0, 50.0), 150.0, radius=radius),
                          Segment.rigid(10.0, radius=radius)))


def _rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _obstacles(rng):
    return [Sphere(rng.uniform(-60, 60, 3) + [0, 0, 50], rng.uniform(1, 20)),
            Capsule(rng.uniform(-60, 60, 3) + [0, 0, 50], rng.uniform(-60, 60, 3) + [0, 0, 50], rng.uniform(0, 10)),
            HalfSpace(rng.uniform(-20, 20, 3), rng.normal(size=3)),
            Box(rng.uniform(-60, 60, 3) + [0, 0, 50], rng.uniform(1, 30, 3), _rotation(rng))]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_clearance_is_the_least_over_the_whole_body(seed):
    rng = np.random.default_rng(seed)
    robot = _robot(rng.uniform(0, 3))
    cfg = fabrikc.random_configuration(robot, rng)
    for ob in _obstacles(rng):
        got = fabrikc.clearance(robot, cfg, [ob])
        want = sampled_clearance(robot, cfg, [ob])
        spacing = max(cfg.length) / 4000
        # the exact minimum is at most the sampled one, and within the spacing's reach of it
        assert want - spacing / 2 - 1e-9 <= got.distance <= want + 1e-7, type(ob).__name__
        # where it says: the backbone point at (segment, s) is that far from the obstacle
        rows = cfg.as_array()
        cut = rows.copy()
        i, s = got.segment, got.s
        cut[i, 2], cut[i, 0], cut[i + 1 :, 2] = s, rows[i, 0] * s / rows[i, 2], 0.0
        point, _ = tip_poses(robot, cut[None])
        assert float(ob.distance(point)[0]) - robot.segments[i].radius == pytest.approx(got.distance, abs=1e-7)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), exponent=st.floats(-14.0, -2.0))
def test_the_clearance_of_a_nearly_straight_segment_is_exact(seed, exponent):
    """Bends of 1e-14 to 1e-2 rad: the arc's circle has a radius up to 1e14 lengths, and a
    distance formed from its square lost up to 1.3 mm on this 30 mm segment."""
    rng = np.random.default_rng(seed)
    robot = fabrikc.Robot((Segment.continuum(30.0, 120.0, radius=1.0),))
    cfg = fabrikc.Configuration(robot, [10.0**exponent], [rng.uniform(-np.pi, np.pi)], [30.0])
    point = backbone_points(robot, cfg.as_array(), 0, 7)[int(rng.integers(0, 7))]
    away = rng.normal(size=3)
    sphere = Sphere(point + away / np.linalg.norm(away) * rng.uniform(0.5, 8.0), 3.0)
    got = fabrikc.clearance(robot, cfg, [sphere]).distance
    want = sampled_clearance(robot, cfg, [sphere], k=20001)
    assert want - 30.0 / 20000 / 2 - 1e-9 <= got <= want + 1e-7


def test_clearance_in_closed_form_cases():
    robot = fabrikc.Robot((Segment.continuum(10.0, 179.0, radius=1.0),))
    straight = fabrikc.Configuration(robot, [0.0], [0.0], [10.0])
    assert fabrikc.clearance(robot, straight, [Sphere([5.0, 0.0, 4.0], 2.0)]).distance == pytest.approx(2.0)  # 5 - 2 - 1
    half = fabrikc.Configuration(robot, [np.pi], [0.0], [10.0])  # a half circle of radius 10/π
    rho = 10.0 / np.pi
    centre = fabrikc.forward(robot, half).frames[1, :3, 3] / 2  # the circle's centre, halfway from base to tip
    got = fabrikc.clearance(robot, half, [Sphere(centre, 0.5)])
    assert got.distance == pytest.approx(rho - 0.5 - 1.0, abs=1e-12)  # every arc point is rho away: the flat case
    floor = fabrikc.clearance(robot, straight, [HalfSpace([0, 0, -3.0], [0, 0, 2.0])])
    assert (floor.distance, floor.s) == (pytest.approx(2.0), pytest.approx(0.0))
    inside = fabrikc.clearance(robot, straight, [Box([0, 0, 5.0], [4.0, 4.0, 20.0])])
    assert inside.distance == pytest.approx(-3.0)  # the backbone 2 deep inside, minus the radius
    assert fabrikc.clearance(robot, straight, Scene(())).to_dict() == {"distance": None, "segment": None, "s": None, "obstacle": None}


def test_a_scene_in_other_units_is_converted():
    robot = _robot()
    cfg = fabrikc.random_configuration(robot, np.random.default_rng(4))
    in_mm = fabrikc.clearance(robot, cfg, Scene((Sphere([10.0, 0.0, 60.0], 5.0),), "mm"))
    in_cm = fabrikc.clearance(robot, cfg, Scene((Sphere([1.0, 0.0, 6.0], 0.5),), "cm"))
    assert in_cm.distance == pytest.approx(in_mm.distance, abs=1e-12)


def test_a_scene_says_whether_the_compiled_clearance_covers_it():
    spheres = (Sphere((0.0, 0.0, 50.0), 5.0), Sphere((10.0, 0.0, 50.0), 2.0))
    assert Scene(spheres).only_spheres() and Scene(()).only_spheres()
    assert not Scene(spheres + (HalfSpace((0.0, 0.0, -1.0), (0.0, 0.0, 1.0)),)).only_spheres()


def test_the_scene_file_reads_every_type(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('units = "cm"\n'
                    '[[obstacles]]\ntype = "sphere"\ncenter = [1, 2, 3]\nradius = 1\n'
                    '[[obstacles]]\ntype = "capsule"\nstart = [0, 0, 0]\nend = [0, 0, 1]\nradius = 0.5\n'
                    '[[obstacles]]\ntype = "halfspace"\npoint = [0, 0, 0]\nnormal = [0, 0, 3]\n'
                    '[[obstacles]]\ntype = "box"\ncenter = [0, 0, 0]\nsize = [1, 2, 3]\nrotation = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]\n')
    scene = fabrikc.load_scene(path)
    assert scene.units == "cm" and [ob.type for ob in scene.obstacles] == ["sphere", "capsule", "halfspace", "box"]
    assert np.allclose(scene.obstacles[2].normal, [0, 0, 1])
    assert scene.obstacles[3].distance(np.array([[0.0, 0.0, 0.0]]))[0] == pytest.approx(-0.5)


@pytest.mark.parametrize("body, message", [
    ('[[obstacles]]\ntype = "sphere"\ncentre = [0, 0, 0]\nradius = 1\n', r"s\.toml: obstacles\[0\]\.centre: unknown key 'centre' \(did you mean center\?\)"),
    ('[[obstacles]]\ntype = "cone"\n', r"obstacles\[0\]\.type: unknown obstacle type 'cone' \(one of sphere, capsule, halfspace, box\)"),
    ('[[obstacles]]\ntype = "sphere"\ncenter = [0, 0, 0]\nradius = -1\n', r"obstacles\[0\]\.radius: must be >= 0, got -1"),
    ('[[obstacles]]\ntype = "halfspace"\npoint = [0, 0, 0]\nnormal = [0, 0, 0]\n', r"obstacles\[0\]\.normal: must not be the zero vector"),
    ('[[obstacles]]\ntype = "sphere"\ncenter = [0, 0]\nradius = 1\n', r"obstacles\[0\]\.center: must be three finite numbers"),
    ('[[obstacles]]\ntype = "box"\ncenter = [0, 0, 0]\nsize = [1, 1, 1]\nrotation = [[2, 0, 0], [0, 1, 0], [0, 0, 1]]\n',
     r"obstacles\[0\]\.rotation: must be a rotation"),
    ('[[obstacles]]\ntype = "capsule"\nstart = [0, 0, 0]\nradius = 1\n', r"obstacles\[0\]\.end: missing end"),
    ('units = "mm"\nobstacle = []\n', r"s\.toml: obstacle: unknown key 'obstacle' \(did you mean obstacles\?\)"),
    ('units = "furlong"\n', r"s\.toml: units: unknown units 'furlong'"),
])
def test_bad_scene_files_name_the_field(tmp_path, body, message, capsys):
    path = tmp_path / "s.toml"
    path.write_text(body)
    with pytest.raises(fabrikc.InputError, match=message):
        fabrikc.load_scene(path)
    assert main(["solve", str(CRSOLVER / "robots" / "cr3.toml"), "--target", "0", "0", "2", "--scene", str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_a_negative_body_radius_is_an_error(tmp_path):
    path = tmp_path / "r.toml"
    path.write_text('[[segments]]\ntype = "continuum"\nlength = 10\nradius = -1\n')
    with pytest.raises(fabrikc.RobotError, match=r"r\.toml: segments\[0\]\.radius: radius must be a finite number >= 0, got -1"):
        fabrikc.load_robot(path)


def _crsolver(robot, scene, count):
    r = fabrikc.load_robot(CRSOLVER / "robots" / f"{robot}.toml")
    s = fabrikc.load_scene(CRSOLVER / "scenes" / f"{scene}.toml")
    return r, s, np.loadtxt(CRSOLVER / f"{robot}_{scene}.csv", delimiter=",", skiprows=1)[:count]


def test_solutions_among_obstacles_clear_the_scene():
    robot, scene, targets = _crsolver("cr4x", "octahedron", 25)
    blind_collides = 0
    for row in targets:
        r = fabrikc.solve(robot, row[:3], row[3:], obstacles=scene, tol=1e-5)
        assert r.converged, r.reason
        assert r.clearance.distance >= 0.0
        assert sampled_clearance(robot, r.configuration, scene.obstacles) >= r.clearance.distance - 1e-12
        tip, z = tip_poses(robot, r.configuration.as_array()[None])
        assert np.linalg.norm(tip[0] - row[:3]) <= 1e-5
        blind = fabrikc.solve(robot, row[:3], row[3:], tol=1e-5)
        blind_collides += fabrikc.clearance(robot, blind.configuration, scene).distance < 0
        assert r.iterations <= fabrikc.DEFAULT_MAX_ITER
    assert blind_collides > 5  # the scene matters: most obstacle-blind answers pass through a sphere


def test_an_infeasible_query_is_in_collision_with_the_clearest_configuration():
    robot = fabrikc.Robot((Segment.continuum(50.0, 90.0, radius=1.0),))
    target = fabrikc.forward(robot, fabrikc.Configuration(robot, [0.6], [0.3], [50.0])).tip
    wall = Sphere(target[:3, 3], 3.0)  # a sphere around the target: no body reaches it clear
    r = fabrikc.solve(robot, target[:3, 3], target[:3, 2], obstacles=[wall], seeds=8)
    assert not r.converged and r.reason == "in collision" and r.position_error < 1e-3
    assert r.clearance.distance == pytest.approx(-4.0)
    with pytest.raises(fabrikc.UnreachableTarget):
        fabrikc.solve(robot, target[:3, 3], target[:3, 2], obstacles=[wall], seeds=8, strict=True)
    assert fabrikc.solve(robot, target[:3, 3], target[:3, 2], obstacles=[wall], margin=-5.0).converged  # a margin below zero allows contact


def test_without_obstacles_the_result_has_no_clearance(case1):
    r = fabrikc.solve(case1, [51.9241, -25.2981, 95.2654], [0.9236, 0.0795, 0.375])
    assert r.clearance is None and "clearance" not in r.to_dict()


def test_the_command_line_reports_the_clearance(capsys):
    robot, scene, targets = _crsolver("cr3", "lattice", 1)
    args = ["solve", str(CRSOLVER / "robots" / "cr3.toml"), "--target", *map(str, targets[0, :3]), "--direction", *map(str, targets[0, 3:]),
            "--scene", str(CRSOLVER / "scenes" / "lattice.toml"), "--tol", "1e-5"]
    assert main(args) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["converged"] and set(obj["clearance"]) == {"distance", "segment", "s", "obstacle"} and obj["clearance"]["distance"] >= 0
    assert main(args + ["--margin", "5"]) == 1  # five metres of clearance: none
    obj = json.loads(capsys.readouterr().out)
    assert obj["reason"] == "in collision"


def test_plot_draws_the_scene(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    pytest.importorskip("plotly")
    robot, scene, targets = _crsolver("cr4", "octahedron", 1)
    base = ["plot", str(CRSOLVER / "robots" / "cr4.toml"), "--target", *map(str, targets[0, :3]), "--direction", *map(str, targets[0, 3:]),
            "--scene", str(CRSOLVER / "scenes" / "octahedron.toml"), "--tol", "1e-5"]
    png, page = tmp_path / "among.png", tmp_path / "among.html"
    assert main(base + ["--out", str(png)]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["converged"] and obj["clearance"]["distance"] >= 0 and png.stat().st_size > 10_000
    assert main(base + ["--out", str(page)]) == 0
    capsys.readouterr()
    text = page.read_text()
    assert text.count("obstacle ") >= len(scene.obstacles) and "least clearance" in text
    assert main(base + ["--out", str(tmp_path / "among.gif")]) == 2
    assert "--scene draws .png, .svg or .html" in capsys.readouterr().err


def test_a_batch_among_obstacles_is_every_row_solved_clear():
    robot, scene, targets = _crsolver("cr4", "octahedron", 30)
    P, Z = targets[:, :3], targets[:, 3:]
    P = np.vstack([P, [[0.0, 0.0, 0.8]]])  # and a target inside a sphere: met only in collision
    Z = np.vstack([Z, [[0.0, 0.0, 1.0]]])
    batch = fabrikc.solve_batch(robot, P, Z, obstacles=scene, tol=1e-5)
    blind = fabrikc.solve_batch(robot, P, Z, tol=1e-5)
    assert batch.converged[:-1].all() and not batch.converged[-1]
    assert batch.reason(len(P) - 1) == "in collision" and batch.reason_counts() == {"in collision": 1}
    blind_clear = [fabrikc.clearance(robot, blind.configuration(k), scene).distance for k in range(len(P) - 1)]
    assert sum(d < 0 for d in blind_clear) > 10 and batch.in_collision.sum() == 1  # most rows were solved again
    for k in range(len(P) - 1):
        cfg = batch.configuration(k)
        assert sampled_clearance(robot, cfg, scene.obstacles) >= batch.clearance[k, 0] - 1e-12 >= -1e-12
        assert batch.clearance[k, 0] == pytest.approx(fabrikc.clearance(robot, cfg, scene).distance, abs=1e-12)
        one = fabrikc.solve(robot, P[k], Z[k], obstacles=scene, tol=1e-5)
        assert one.converged
        if blind_clear[k] >= 0:  # kept from the batch
            assert np.array_equal(batch.configurations[k], blind.configurations[k])
    obj = batch.to_dict(0)
    assert set(obj["clearance"]) == {"distance", "segment", "s", "obstacle"}
    assert fabrikc.solve_batch(robot, P[:3], Z[:3], obstacles=fabrikc.Scene((), "m")).clearance[0, 0] == np.inf


def test_prefer_picks_among_the_clear_solutions():
    robot, scene, targets = _crsolver("cr4x", "lattice", 12)
    for row in targets:
        first = fabrikc.solve(robot, row[:3], row[3:], obstacles=scene, tol=1e-5)
        most = fabrikc.solve(robot, row[:3], row[3:], obstacles=scene, tol=1e-5, prefer="clearance")
        least = fabrikc.solve(robot, row[:3], row[3:], obstacles=scene, tol=1e-5, prefer="least_bend")
        assert first.converged and most.converged and least.converged
        assert most.clearance.distance >= first.clearance.distance >= 0.0 and least.clearance.distance >= 0.0
        assert np.sum(least.configuration.theta ** 2) <= np.sum(first.configuration.theta ** 2) + 1e-12
        assert most.iterations <= fabrikc.DEFAULT_MAX_ITER
        assert sampled_clearance(robot, most.configuration, scene.obstacles) >= most.clearance.distance - 1e-12
    with pytest.raises(fabrikc.InputError, match=r"prefer: prefer must be one of start, clearance, least_bend, got 'most'"):
        fabrikc.solve(robot, targets[0, :3], obstacles=scene, prefer="most")


@pytest.mark.parametrize("max_iter", ["x", 2.5, -1, True])
def test_a_bad_max_iter_among_obstacles_is_the_same_one_line_error(case1, max_iter):
    """As without obstacles (the search took int() of it: a traceback for "x", and 2.5, -1 and
    True were taken)."""
    scene = Scene((Sphere((0.0, 0.0, 200.0), 5.0),))
    with pytest.raises(fabrikc.InputError, match=rf"^max_iter must be a non-negative integer, got {max_iter!r}$"):
        fabrikc.solve(case1, [40.0, 30.0, 80.0], obstacles=scene, max_iter=max_iter)
    with pytest.raises(fabrikc.InputError, match=rf"^max_iter must be a non-negative integer, got {max_iter!r}$"):
        fabrikc.solve(case1, [40.0, 30.0, 80.0], max_iter=max_iter)


def test_a_path_among_obstacles_stays_clear():
    from .test_path import smooth_path

    robot, scene, _ = _crsolver("cr4x", "random", 0)
    cfgs, P, Z = smooth_path(robot, 3, 40, np.random.default_rng(7))
    path = fabrikc.solve_path(robot, P, Z, obstacles=scene, tol=1e-5)
    clear_ways = np.array([fabrikc.clearance(robot, fabrikc.Configuration.from_array(robot, c), scene).distance >= 0 for c in cfgs])
    assert path.converged[clear_ways].all()  # a waypoint with a clear shape on the path is solved clear
    for k in np.flatnonzero(path.converged):
        assert sampled_clearance(robot, path.configuration(k), scene.obstacles) >= path.clearance[k, 0] - 1e-12 >= -1e-12
    assert not path.in_collision[path.converged].any()
    blind = fabrikc.solve_path(robot, P, Z, tol=1e-5, lookahead=False)  # among obstacles the path is the tracker's (no look-ahead)
    assert path.clearance.shape == (len(P), 4) and blind.clearance is None
    blind_clear = np.array([fabrikc.clearance(robot, blind.configuration(k), scene).distance >= 0 for k in range(len(P))])
    first_hit = int(np.argmin(blind_clear)) if not blind_clear.all() else len(P)
    assert first_hit > 10  # up to the first blind collision the two paths are the same solutions
    assert np.allclose(path.configurations[:first_hit], blind.configurations[:first_hit], atol=1e-4)  # the same branch (per call and compiled loop round apart)
    assert np.allclose(path.step[:first_hit], blind.step[:first_hit], atol=1e-4)


def test_prefer_from_the_command_line(capsys):
    robot, scene, targets = _crsolver("cr4x", "lattice", 3)
    robot_file = str(CRSOLVER / "robots" / "cr4x.toml")
    scene_file = str(CRSOLVER / "scenes" / "lattice.toml")
    for row in targets:
        target = ["--target", *map(str, row[:3]), "--direction", *map(str, row[3:]), "--tol", "1e-5", "--scene", scene_file]
        assert main(["solve", robot_file, *target, "--prefer", "clearance"]) == 0
        best = json.loads(capsys.readouterr().out)
        want = fabrikc.solve(robot, row[:3], row[3:], obstacles=scene, tol=1e-5, prefer="clearance")
        assert best["converged"] and best["clearance"]["distance"] == pytest.approx(want.clearance.distance, abs=1e-12)
        assert main(["solve", robot_file, *target]) == 0
        first = json.loads(capsys.readouterr().out)
        assert best["clearance"]["distance"] >= first["clearance"]["distance"] - 1e-12
    assert main(["solve", robot_file, "--target", "0", "0", "1", "--prefer", "least_bend"]) == 2
    assert capsys.readouterr().err == "fabrikc solve: --margin and --prefer go with --scene\n"


def test_trace_among_obstacles_records_the_attempt_that_was_returned():
    robot, scene, targets = _crsolver("cr4x", "octahedron", 25)
    restarted = 0
    for row in targets[:12]:
        solved = fabrikc.solve(robot, row[:3], row[3:], obstacles=scene, tol=1e-5)
        t = fabrikc.trace(robot, row[:3], row[3:], obstacles=scene, tol=1e-5, max_iter=fabrikc.DEFAULT_MAX_ITER)  # solve's budget: the same search
        r = t.result
        assert r.converged == solved.converged and r.iterations == solved.iterations and r.restarts == solved.restarts
        np.testing.assert_array_equal(r.configuration.as_array(), solved.configuration.as_array())
        assert r.clearance == solved.clearance
        assert sampled_clearance(robot, r.configuration, scene.obstacles) >= r.clearance.distance - 1e-12 >= -1e-12
        # The record is one solve, from the attempt's start to the returned configuration.
        start = r.attempt.start
        if start is None:
            assert np.all(t.steps[0][:, 0] == 0.0)  # the default start: straight
        else:
            np.testing.assert_allclose(t.steps[0], start, atol=1e-12)
        np.testing.assert_allclose(t.steps[-1], r.configuration.as_array(), atol=1e-9)
        restarted += start is not None
    assert restarted >= 3  # the straight start collides on most of these: the record is a seed's


def test_trace_among_obstacles_checks_its_method_and_margin(case1):
    with pytest.raises(fabrikc.InputError, match="trace records the reaching phases: method must be 'fabrikc' or 'paper', got 'dls'"):
        fabrikc.trace(case1, [40.0, 0.0, 90.0], obstacles=[Sphere([0, 0, 300], 1.0)], method="dls")
    with pytest.raises(fabrikc.InputError, match="margin must be a finite number, got nan"):
        fabrikc.trace(case1, [40.0, 0.0, 90.0], obstacles=[Sphere([0, 0, 300], 1.0)], margin=float("nan"))


@pytest.mark.parametrize("fmt", ["jsonl", "csv"])
def test_a_targets_file_among_obstacles_streams_through_the_batch(tmp_path, capsys, fmt):
    robot, scene, targets = _crsolver("cr4", "octahedron", 12)
    path = tmp_path / "t.csv"
    path.write_text("x,y,z,dx,dy,dz\n" + "".join(",".join(repr(float(v)) for v in row[:6]) + "\n" for row in targets))
    args = ["solve", str(CRSOLVER / "robots" / "cr4.toml"), "--targets", str(path), "--scene", str(CRSOLVER / "scenes" / "octahedron.toml"),
            "--tol", "1e-5", "--format", fmt]
    assert main(args) == 0
    captured = capsys.readouterr()
    if fmt == "csv":
        lines = captured.out.splitlines()
        assert lines[0].endswith(",clearance,clearance_segment,clearance_s,clearance_obstacle")
        rows = [dict(zip(lines[0].split(","), line.split(","))) for line in lines[1:]]
        got = [(r["converged"] == "true", float(r["clearance"]), int(r["clearance_segment"]), float(r["clearance_s"]), int(r["clearance_obstacle"]))
               for r in rows]
    else:
        objs = [json.loads(line) for line in captured.out.splitlines()]
        got = [(o["converged"], o["clearance"]["distance"], o["clearance"]["segment"], o["clearance"]["s"], o["clearance"]["obstacle"]) for o in objs]
    assert len(got) == len(targets)
    for row, (conv, d, seg, s, ob) in zip(targets, got):
        one = fabrikc.solve(robot, row[:3], row[3:], obstacles=scene, tol=1e-5)
        c = one.clearance
        assert (conv, d, seg, s, ob) == (one.converged, c.distance, c.segment, pytest.approx(c.s, abs=1e-15), c.obstacle)
    assert f"fabrikc: {len(targets)} rows, {sum(g[0] for g in got)} converged" in captured.err


def test_a_targets_file_among_obstacles_names_what_does_not_go_with_it(tmp_path, capsys):
    path = tmp_path / "t.csv"
    path.write_text("x,y,z\n0.5,0.5,1.0\n")
    base = ["solve", str(CRSOLVER / "robots" / "cr4.toml"), "--targets", str(path), "--scene", str(CRSOLVER / "scenes" / "octahedron.toml")]
    assert main(base + ["--prefer", "clearance", "--format", "csv"]) == 2
    assert "fabrikc solve: --prefer with --targets is solved row by row, in JSON Lines (--format jsonl)" in capsys.readouterr().err
    assert main(base + ["--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "fabrikc solve: --scene with --targets is solved here, not on a cluster (--scheduler)" in capsys.readouterr().err
    assert main(base + ["--prefer", "clearance"]) == 0
    assert json.loads(capsys.readouterr().out.splitlines()[0])["clearance"]["distance"] is not None
    assert main(base + ["--margin", "5", "--format", "csv"]) == 0  # five metres of clearance: none
    out, err = capsys.readouterr()
    header, line = out.splitlines()
    row = dict(zip(header.split(","), line.split(",")))
    assert row["converged"] == "false" and row["reason"] == "in collision" and float(row["clearance"]) < 5.0
    assert err.strip() == "fabrikc: 1 rows, 0 converged, in collision: 1"


@pytest.mark.parametrize("seeds", [256, 4])
def test_the_nearest_miss_met_before_the_clearings_begin_is_cleared(seeds):
    # cr4 in the octahedron, full pose 31: the solution from the straight start collides (by 0.39 m)
    # and no seed's solution clears the scene within the budget; the nearest miss comes among the
    # first few seeds, before the clearings begin (with 4 seeds, the seeds run out before they
    # would begin), and clearing it is what meets the target clear
    from benchmarks._reference import rotation_angles, tip_frames
    from fabrikc._orientation import rotation_rows

    robot = fabrikc.load_robot(CRSOLVER / "robots" / "cr4.toml")
    scene = fabrikc.load_scene(CRSOLVER / "scenes" / "octahedron.toml")
    row = np.loadtxt(CRSOLVER / "cr4_octahedron.pose.csv", delimiter=",", skiprows=1)[31]
    r = fabrikc.solve(robot, row[:3], orientation=row[3:7], obstacles=scene, tol=1e-5, seeds=seeds)
    assert r.converged, r.reason
    assert r.iterations <= 1000 and r.attempt is not None and r.attempt.start is not None
    assert sampled_clearance(robot, r.configuration, scene.obstacles) >= r.clearance.distance - 1e-12 >= -1e-12
    p, R = tip_frames(robot, r.configuration.as_array()[None])
    assert np.linalg.norm(p[0] - row[:3]) <= 1e-5
    assert rotation_angles(R, rotation_rows(row[None, 3:7], 1))[0] <= 1e-6
    again = fabrikc.solve(robot, row[:3], orientation=row[3:7], initial=r.attempt.start, max_iter=r.attempt.max_iter, tol=1e-5)
    assert np.allclose(again.configuration.as_array(), r.configuration.as_array(), atol=1e-12)  # the attempt gives it again


def test_a_full_pose_whose_first_solution_just_collides_is_cleared_before_any_seed():
    # cr4 in the octahedron, full pose 8: the solution from the straight start collides by 1 % of
    # the reach; clearing it meets the pose clear at once, where the seeds took five restarts
    from benchmarks._reference import rotation_angles, tip_frames
    from fabrikc._avoid import EARLY_CLEAR, FIRST_SHARE
    from fabrikc._orientation import rotation_rows

    robot = fabrikc.load_robot(CRSOLVER / "robots" / "cr4.toml")
    scene = fabrikc.load_scene(CRSOLVER / "scenes" / "octahedron.toml")
    row = np.loadtxt(CRSOLVER / "cr4_octahedron.pose.csv", delimiter=",", skiprows=1)[8]
    first = fabrikc.solve(robot, row[:3], orientation=row[3:7], tol=1e-5, max_iter=int(FIRST_SHARE * fabrikc.DEFAULT_MAX_ITER))
    depth = sampled_clearance(robot, first.configuration, scene.obstacles)
    assert first.converged and -EARLY_CLEAR * robot.reach <= depth < 0.0
    r = fabrikc.solve(robot, row[:3], orientation=row[3:7], obstacles=scene, tol=1e-5)
    assert r.converged and r.restarts == 0, (r.reason, r.restarts)
    assert r.iterations <= fabrikc.DEFAULT_MAX_ITER and r.attempt is not None and r.attempt.start is not None
    assert sampled_clearance(robot, r.configuration, scene.obstacles) >= r.clearance.distance - 1e-12 >= -1e-12
    p, R = tip_frames(robot, r.configuration.as_array()[None])
    assert np.linalg.norm(p[0] - row[:3]) <= 1e-5
    assert rotation_angles(R, rotation_rows(row[None, 3:7], 1))[0] <= 1e-6


def test_the_seed_bank_grows_in_clutter_until_enough_seeds_clear_it():
    from fabrikc._avoid import BANK, _nearest_clear_seeds
    from fabrikc._solver import target_values

    robot, scene, targets = _crsolver("cr3", "octahedron", 1)
    seeds = list(_nearest_clear_seeds(robot, scene, target_values(targets[0, :3], targets[0, 3:], None, "fabrikc"), 0.0, 256))
    assert len(seeds) == 256
    first_block = fabrikc.random_configurations(robot, BANK, np.random.default_rng(20261217))
    clear_in_first = sum(fabrikc.clearance(robot, fabrikc.Configuration(robot, *c.T), scene).distance >= 0.0 for c in first_block)
    assert clear_in_first < 256  # fewer of the first block clear this scene than were asked for: the bank grew
    for cfg in seeds[::16]:
        assert sampled_clearance(robot, fabrikc.Configuration(robot, *cfg.T), scene.obstacles) >= -1e-12


@pytest.mark.parametrize("spheres_only", [True, False])
@pytest.mark.parametrize("kind", ["position", "direction", "pose"])
def test_seeds_come_nearest_the_target_first(spheres_only, kind):
    # the score, |p_tip − p*|²/reach² + 1 − ẑ_tip·ẑ* (a position: without its direction term; a
    # full pose: ẑ* its rotation's z axis), from forward kinematics of each seed
    from fabrikc._avoid import _nearest_clear_seeds
    from fabrikc._solver import target_values

    robot, scene, targets = _crsolver("cr4", "cube", 1)
    if not spheres_only:
        scene = fabrikc.Scene(scene.obstacles + (fabrikc.HalfSpace((0.0, 0.0, -50.0), (0.0, 0.0, 1.0)),), units=scene.units)
    p, z = targets[0, :3], targets[0, 3:] / np.linalg.norm(targets[0, 3:])
    x = np.array([0.3, -0.8, 0.5]) - (np.array([0.3, -0.8, 0.5]) @ z) * z
    x /= np.linalg.norm(x)
    rotation = np.column_stack([x, np.cross(z, x), z])  # a rotation whose z axis is z, its roll arbitrary
    direction, orientation = {"position": (None, None), "direction": (3.0 * z, None), "pose": (None, rotation)}[kind]
    seeds = list(_nearest_clear_seeds(robot, scene, target_values(p, direction, orientation, "fabrikc"), 0.0, 40))
    assert len(seeds) == 40
    tips = [fabrikc.forward(robot, c).tip for c in seeds]
    weight = 0.0 if kind == "position" else 1.0
    score = [np.sum((t[:3, 3] - p) ** 2) / robot.reach**2 + weight * (1.0 - t[:3, 2] @ z) for t in tips]
    assert np.all(np.diff(score) >= -1e-12)
    for cfg in seeds[::8]:
        assert fabrikc.clearance(robot, fabrikc.Configuration(robot, *cfg.T), scene).distance >= 0.0


def test_read_only_configurations_do_not_compile_the_clearance_kernels_again(case1):
    """The compiled clearance is given a read-only view of the configurations (``kernel_input``):
    a result's read-only array and a caller's writable one use one specialization each kernel."""
    from fabrikc._clearance import clearance_rows, spheres_clearance
    from fabrikc._core.clearance import many_clearances, sphere_clearance

    scene = Scene((Sphere((20.0, 0.0, 60.0), 5.0), Sphere((-15.0, 10.0, 40.0), 4.0)))
    cfgs = fabrikc.random_configurations(case1, 8, np.random.default_rng(5))
    frozen = cfgs.copy()
    frozen.setflags(write=False)
    assert cfgs.flags.writeable and np.array_equal(clearance_rows(case1, cfgs, scene), clearance_rows(case1, frozen, scene))
    assert spheres_clearance(case1, cfgs[0], scene) == spheres_clearance(case1, frozen[0], scene)
    assert len(many_clearances.signatures) == 1 and len(sphere_clearance.signatures) == 1
