"""Tendon actuation: against closed forms, against tendon paths integrated along the body,
round trips, the Jacobian, the files and the command line (issue 15)."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fabrikc
from fabrikc import InputError, Robot, RobotError, Segment, Tendons
from fabrikc.cli import main

TDCR = """name = "tdcr"

[[segments]]
type = "prismatic"
length = [0.0, 60.0]

[[segments]]
type = "continuum"
length = 50.0
max_bend_deg = 120.0
[segments.tendons]
count = 3
radius = 5.0

[[segments]]
type = "rigid"
length = 8.0

[[segments]]
type = "continuum"
length = 40.0
[segments.tendons]
count = 3
radius = 4.0
offset_deg = 60.0

[[segments]]
type = "continuum"
length = [20.0, 40.0]
[segments.tendons]
angles_deg = [0, 90, 180, 270]
radius = 3.0
routing = "segment"
"""


@pytest.fixture(scope="module")
def tdcr(tmp_path_factory):
    path = tmp_path_factory.mktemp("tdcr") / "tdcr.toml"
    path.write_text(TDCR)
    return fabrikc.load_robot(path)


@st.composite
def tendon_robots(draw):
    """1–3 continuum segments with 2–5 tendons each (some extensible, with 3 or more), rigid
    links and a prismatic feed now and then; both routings."""
    segs = []
    if draw(st.booleans()):
        segs.append(Segment.prismatic(0.0, draw(st.floats(20.0, 80.0))))
    for _ in range(draw(st.integers(1, 3))):
        length = draw(st.floats(15.0, 60.0))
        extensible = draw(st.booleans())
        count = draw(st.integers(3 if extensible else 2, 5))
        offset = draw(st.floats(-180.0, 180.0))
        # evenly spaced, or jittered (never two at the same or opposite angles for count 2)
        angles = [offset + 360.0 * k / count + (draw(st.floats(-20.0, 20.0)) if count > 2 else 0.0) for k in range(count)]
        if count == 2:
            angles[1] = angles[0] + 90.0
        tendons = Tendons(tuple(angles), draw(st.floats(1.0, 8.0)), draw(st.sampled_from(["base", "segment"])))
        segs.append(Segment.continuum((length, 1.5 * length) if extensible else length, draw(st.floats(40.0, 170.0)), tendons))
        if draw(st.booleans()):
            segs.append(Segment.rigid(draw(st.floats(3.0, 20.0))))
    return Robot(tuple(segs))


def _closed_form(robot, rows):
    """Δl_t = r Σ_j θ_j cos(σ + δ_j) + Σ_j (L⁰_j − L_j) over the continuum segments j of its route."""
    rest = robot.straight().length
    out = []
    for k, seg in enumerate(robot.segments):
        if seg.tendons is None:
            continue
        route = range(k + 1) if seg.tendons.routing == "base" else [k]
        for sigma in np.radians(seg.tendons.angles_deg):
            total = 0.0
            for j in route:
                if robot.segments[j].type is fabrikc.SegmentType.CONTINUUM:
                    th, de, ln = rows[j]
                    total += seg.tendons.radius * th * math.cos(sigma + de) + (rest[j] - ln)
            out.append(total)
    return np.array(out)


def _integrated(robot, rows, samples=4001):
    """Tendon length changes from tendon paths integrated numerically: the body frame carried
    along every arc (eqs. 1, 2 at arc length s), the tendon at r (cos σ x + sin σ y) from the
    backbone, its polyline length over the continuum segments of its route, minus the same
    in the straight configuration (a separate computation: no code shared with fabrikc)."""

    def seg_frames(th, de, ln, s):
        t = th * s / ln
        c, sn, cd, sd = np.cos(t), np.sin(t), math.cos(de), math.sin(de)
        if th == 0.0:
            p = np.stack([0 * s, 0 * s, s], 1)
        else:
            p = np.stack([(ln / th) * cd * (1 - c), (ln / th) * sd * (c - 1), (ln / th) * sn], 1)
        R1 = np.array([[0.0, cd, sd], [0.0, -sd, cd], [1.0, 0.0, 0.0]])
        Rz = np.zeros((len(s), 3, 3))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -sn, sn, c, 1.0
        return p, R1 @ Rz @ R1.T

    def lengths(rows_):
        out = []
        for k, seg in enumerate(robot.segments):
            if seg.tendons is None:
                continue
            route = range(k + 1) if seg.tendons.routing == "base" else [k]
            for sigma in np.radians(seg.tendons.angles_deg):
                total = 0.0
                for j in route:
                    if robot.segments[j].type is fabrikc.SegmentType.CONTINUUM:
                        th, de, ln = rows_[j]
                        s = np.linspace(0.0, ln, samples)
                        p, R = seg_frames(th, de, ln, s)
                        q = p + seg.tendons.radius * (math.cos(sigma) * R[:, :, 0] + math.sin(sigma) * R[:, :, 1])
                        total += np.linalg.norm(np.diff(q, axis=0), axis=1).sum()
                out.append(total)
        return np.array(out)

    return lengths(robot.straight().as_array()) - lengths(rows)


@settings(max_examples=60, deadline=None)
@given(robot=tendon_robots(), seed=st.integers(0, 2**32 - 1))
def test_actuation_is_the_closed_form_and_round_trips(robot, seed):
    cfg = fabrikc.random_configuration(robot, np.random.default_rng(seed))
    act = fabrikc.actuation(robot, cfg)
    assert np.allclose(act.tendons, _closed_form(robot, cfg.as_array()), rtol=0, atol=1e-12)
    prismatic = [k for k, s in enumerate(robot.segments) if s.type is fabrikc.SegmentType.PRISMATIC]
    assert act.feeds.tolist() == cfg.length[prismatic].tolist()
    back = fabrikc.configuration_from_actuation(robot, act.tendons, act.feeds)
    u = lambda c: np.stack([c.theta * np.cos(c.delta), c.theta * np.sin(c.delta), c.length], 1)  # noqa: E731
    assert np.abs(u(back) - u(cfg)).max() <= 1e-9
    p0, p1 = fabrikc.forward(robot, cfg).tip_position, fabrikc.forward(robot, back).tip_position
    assert np.linalg.norm(p0 - p1) <= 1e-9


def test_actuation_against_integrated_tendon_paths(tdcr):
    rng = np.random.default_rng(3)
    for _ in range(5):
        rows = fabrikc.random_configuration(tdcr, rng).as_array()
        assert np.allclose(fabrikc.actuation(tdcr, rows).tendons, _integrated(tdcr, rows), rtol=0, atol=2e-5)
    # straight: no change; a pure extension of the last segment: its tendons' common mode
    straight = tdcr.straight().as_array()
    assert np.array_equal(fabrikc.actuation(tdcr, straight).tendons, np.zeros(10))
    longer = straight.copy()
    longer[4, 2] += 5.0
    assert np.allclose(fabrikc.actuation(tdcr, longer).tendons, [0] * 6 + [-5.0] * 4, atol=1e-12)


def test_the_jacobian_is_the_derivative(tdcr):
    rows = fabrikc.random_configuration(tdcr, np.random.default_rng(4)).as_array()
    jac = fabrikc.actuation(tdcr, rows).jacobian()
    assert jac.shape == (10 + 1, 5, 3)
    h = 1e-6
    for k in range(5):
        for col in range(3):
            up, down = rows.copy(), rows.copy()
            up[k, col] += h
            down[k, col] -= h
            a, b = fabrikc.actuation(tdcr, up), fabrikc.actuation(tdcr, down)
            numeric = (np.concatenate([a.tendons, a.feeds]) - np.concatenate([b.tendons, b.feeds])) / (2 * h)
            assert np.allclose(jac[:, k, col], numeric, atol=1e-7), (k, col)


def test_a_batch_is_bit_identical_to_one_at_a_time(tdcr):
    cfgs = fabrikc.random_configurations(tdcr, 500, np.random.default_rng(5))
    batch = fabrikc.actuation(tdcr, cfgs)
    assert batch.tendons.shape == (500, 10) and batch.feeds.shape == (500, 1)
    one = np.array([fabrikc.actuation(tdcr, c).tendons for c in cfgs])
    assert np.array_equal(batch.tendons, one)
    assert fabrikc.actuation(tdcr, cfgs.reshape(50, 10, 5, 3)).tendons.shape == (50, 10, 10)


def test_what_the_readings_cannot_tell_is_said(tdcr):
    act = fabrikc.actuation(tdcr, tdcr.straight())
    with pytest.raises(InputError, match=r"^feeds: missing: the robot has 1 prismatic segment\(s\)$"):
        fabrikc.configuration_from_actuation(tdcr, act.tendons)
    with pytest.raises(InputError, match=r"^tendons: expected 10 tendon values \(one per tendon, segment by segment\), got shape \(9,\)$"):
        fabrikc.configuration_from_actuation(tdcr, act.tendons[:9], [10.0])
    with pytest.raises(InputError, match=r"^tendons\[1\]: segment 1 has 3 tendons, got 2 values$"):
        fabrikc.configuration_from_actuation(tdcr, [[], [0.0, 0.0], [0.0] * 3, [], [0.0] * 4], [10.0])
    # opposite tendons only: the bend across them is invisible
    opposite = Robot((Segment.continuum(40.0, 90.0, Tendons((0.0, 180.0), 2.0)),))
    with pytest.raises(InputError, match=r"^tendons: the bend of segment 0 cannot be recovered: tendons must run through it at two "
                                         r"angles not 0 or 180 degrees apart$"):
        fabrikc.configuration_from_actuation(opposite, [0.0, 0.0])
    # an extensible segment with two tendons: its extension is their common mode
    two = Robot((Segment.continuum((30.0, 50.0), 90.0, Tendons((0.0, 90.0), 2.0)),))
    with pytest.raises(InputError, match=r"^tendons: the extension of segment 0 cannot be recovered: it is its tendons' common mode"):
        fabrikc.configuration_from_actuation(two, [0.0, 0.0])
    # no tendons through a bending segment
    blind = Robot((Segment.continuum(40.0, 90.0), Segment.continuum(30.0, 90.0, Tendons.evenly(3, 2.0, routing="segment"))))
    with pytest.raises(InputError, match=r"^tendons: the bend of segment 0 cannot be recovered"):
        fabrikc.configuration_from_actuation(blind, [0.0, 0.0, 0.0])
    # readings no configuration explains (a fixed-length segment's tendons all shortened)
    fixed = Robot((Segment.continuum(40.0, 90.0, Tendons.evenly(3, 2.0)),))
    with pytest.raises(InputError, match=r"^tendons: no configuration explains the tendon readings: 1 robot units left over"):
        fabrikc.configuration_from_actuation(fixed, [1.0, 1.0, 1.0])
    assert fabrikc.configuration_from_actuation(fixed, [1.0, 1.0, 1.0], max_misfit=1.5).theta[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("table, pattern", [
    ("count = 3\n", r"segments\[0\]\.tendons\.radius: missing radius$"),
    ("count = 0\nradius = 1.0\n", r"segments\[0\]\.tendons\.count: count must be a positive integer, got 0$"),
    ("count = 3\nradius = -1.0\n", r"segments\[0\]\.tendons\.radius: radius must be a positive number, got -1.0$"),
    ("count = 3\nangles_deg = [0, 90]\nradius = 1.0\n", r"segments\[0\]\.tendons: give either count \(with offset_deg\) or angles_deg$"),
    ("count = 3\nradius = 1.0\nrouting = \"spiral\"\n", r"segments\[0\]\.tendons\.routing: unknown routing 'spiral' \(one of base, segment\)$"),
    ("count = 3\nradius = 1.0\nradus = 2.0\n", r"segments\[0\]\.tendons\.radus: unknown key 'radus' \(did you mean radius\?\)$"),
    ("angles_deg = [0, \"a\"]\nradius = 1.0\n", r"segments\[0\]\.tendons\.angles_deg: angles_deg must be finite numbers, got \[0, 'a'\]$"),
])
def test_bad_tendon_tables(tmp_path, capsys, table, pattern):
    path = tmp_path / "robot.toml"
    path.write_text('[[segments]]\ntype = "continuum"\nlength = 40.0\n[segments.tendons]\n' + table)
    with pytest.raises(RobotError, match=re.escape(str(path)) + ": " + pattern):
        fabrikc.load_robot(path)
    assert main(["fk", str(path), "-"]) == 2
    assert re.search(pattern, capsys.readouterr().err)


def test_tendons_only_on_continuum_segments():
    with pytest.raises(RobotError, match=r"^tendons: tendons are only allowed on continuum segments"):
        Segment(fabrikc.SegmentType.RIGID, 10.0, 10.0, None, Tendons.evenly(3, 1.0))


def test_json_answers_carry_the_actuation_and_fk_reads_it(tdcr, tmp_path, capsys):
    robot_file = tmp_path / "tdcr.toml"
    robot_file.write_text(TDCR)
    cfg = fabrikc.random_configuration(tdcr, np.random.default_rng(6))
    tip = fabrikc.forward(tdcr, cfg)
    assert main(["solve", str(robot_file), "--target", *map(repr, tip.tip_position.tolist())]) == 0
    solution = json.loads(capsys.readouterr().out)
    act = fabrikc.actuation(tdcr, fabrikc.load_configuration(tdcr, _write(tmp_path / "s.json", solution)))
    assert solution["actuation"] == act.per_segment()
    assert [len(t) for t in solution["actuation"]["tendons"]] == [0, 3, 0, 3, 4]
    # actuator readings back to the tip: fk --actuation, from the solution object or the bare readings
    for data in (solution, solution["actuation"]):
        assert main(["fk", str(robot_file), "--actuation", str(_write(tmp_path / "a.json", data))]) == 0
        obj = json.loads(capsys.readouterr().out)
        assert np.linalg.norm(np.array(obj["tip"]["position"]) - solution["tip"]["position"]) <= 1e-9
    assert main(["fk", str(robot_file), "--actuation", str(_write(tmp_path / "b.json", {"tendons": [], "feed": []}))]) == 2
    assert capsys.readouterr().err.strip().endswith("feed: unknown key 'feed' (did you mean feeds?)")


def _write(path, data):
    path.write_text(json.dumps(data))
    return path


def test_a_read_only_batch_does_not_compile_the_tendon_kernel_again():
    """A result's configurations are read-only and a caller's own are not; numba compiles one
    specialization per writability, so the kernel is always given a read-only view: one
    specialization for both, and the same lengths."""
    from fabrikc._core.tendons import tendon_batch

    robot = Robot(tuple(Segment.continuum(40.0, 120.0, Tendons.evenly(3, 3.0)) for _ in range(2)))
    cfgs = fabrikc.random_configurations(robot, 16, np.random.default_rng(3))
    frozen = cfgs.copy()
    frozen.setflags(write=False)
    a, b = fabrikc.actuation(robot, cfgs).tendons, fabrikc.actuation(robot, frozen).tendons
    assert np.array_equal(a, b) and cfgs.flags.writeable
    assert len(tendon_batch.signatures) == 1
