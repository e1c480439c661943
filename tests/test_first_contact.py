"""What a new user meets first: units and tolerances, reasons for a "no", the output
formats, fk's checks, standard input, the version and the usage (issue 12)."""

from __future__ import annotations

import csv
import io
import json
import math
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fabrikc
from benchmarks._reference import tip_poses
from fabrikc import Robot, Segment
from fabrikc.cli import build_parser, main

from .conftest import EXAMPLES
from .test_limits import robots

CASE1 = str(EXAMPLES / "case1.toml")
CASE2 = str(EXAMPLES / "case2.toml")

METRE_ROBOT = """name = "metric"
units = "m"

[[segments]]
type = "continuum"
length = 0.05
max_bend_deg = 90.0

[[segments]]
type = "continuum"
length = 0.04
max_bend_deg = 90.0
"""


def _run(capsys, argv):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _stdin(text):
    """A standard input holding text (with its byte buffer, as the real one has)."""
    return io.TextIOWrapper(io.BytesIO(text.encode()))


def _targets_csv(path, positions, directions=None):
    header = "x,y,z,dx,dy,dz" if directions is not None else "x,y,z"
    rows = [header]
    for i, p in enumerate(positions):
        values = [*p] if directions is None else [*p, *directions[i]]
        rows.append(",".join(repr(float(v)) for v in values))
    path.write_text("\n".join(rows) + "\n")
    return path


# --- units and the default tolerance ---------------------------------------------------

def test_the_default_tolerance_is_a_micrometre_in_the_robots_units(tmp_path, capsys):
    path = tmp_path / "metric.toml"
    path.write_text(METRE_ROBOT)
    robot = fabrikc.load_robot(path)
    assert robot.units == "m" and robot.mm_per_unit == 1000.0
    cfg = np.array([[0.7, 0.3, 0.05], [0.9, -1.1, 0.04]])
    p, z = tip_poses(robot, cfg[None])
    result = fabrikc.solve(robot, p[0], z[0])
    assert result.converged and result.tol == pytest.approx(1e-6) and result.position_error <= 1e-6
    # an explicit tol keeps its meaning: robot units
    assert fabrikc.solve(robot, p[0], z[0], tol=1e-3).tol == 1e-3
    code, out, _ = _run(capsys, ["solve", str(path), "--target", *map(repr, p[0].tolist())])
    obj = json.loads(out)
    assert code == 0 and obj["units"] == "m" and obj["position_error"] <= 1e-6


@pytest.mark.parametrize("units, mm", [("mm", 1.0), ("cm", 10.0), ("m", 1000.0), ("in", 25.4)])
def test_every_documented_unit(units, mm):
    robot = Robot((Segment.continuum(40.0, 90.0),), units=units)
    assert robot.mm_per_unit == mm
    assert fabrikc.solve(robot, [0.0, 0.0, 40.0]).tol == pytest.approx(1e-3 / mm)


# --- fk checks what it is given ---------------------------------------------------------

def test_fk_names_the_violated_limit_and_takes_the_array_form(tmp_path, capsys, case1):
    rows = [[math.radians(100.0), 0.2, 50.0], [0.3, 0.0, 40.0], [0.1, 1.0, 30.0]]  # segment 0 over its 90°
    path = tmp_path / "c.json"
    path.write_text(json.dumps(rows))
    code, out, err = _run(capsys, ["fk", CASE1, str(path)])
    obj = json.loads(out)
    assert code == 0 and err == ""
    assert obj["within_limits"] is False and obj["units"] == "mm"
    assert obj["violations"] == ["segment 0: theta 100° outside [0, 90°] (max_bend_deg)"]
    p, z = tip_poses(case1, np.array(rows)[None])
    assert np.allclose(obj["tip"]["position"], p[0], atol=1e-9) and np.allclose(obj["tip"]["direction"], z[0], atol=1e-12)
    # the same configuration as Configuration.as_array() gives it, inside the limits
    cfg = fabrikc.random_configuration(case1, np.random.default_rng(4))
    path.write_text(json.dumps(cfg.as_array().tolist()))
    obj = json.loads(_run(capsys, ["fk", CASE1, str(path)])[1])
    assert obj["within_limits"] is True and obj["violations"] == []


def test_standard_input_for_robot_configuration_and_targets(monkeypatch, capsys, case1):
    cfg = fabrikc.random_configuration(case1, np.random.default_rng(6))
    monkeypatch.setattr(sys, "stdin", _stdin(json.dumps(cfg.to_list())))
    code, out, _ = _run(capsys, ["fk", CASE1, "-"])
    assert code == 0 and np.allclose(json.loads(out)["tip"]["position"], fabrikc.forward(case1, cfg).tip_position)
    monkeypatch.setattr(sys, "stdin", _stdin((EXAMPLES / "case1.toml").read_text()))
    code, out, _ = _run(capsys, ["solve", "-", "--target", "0", "0", "110"])
    assert code == 0 and json.loads(out)["converged"]
    positions, directions = fabrikc.random_targets(case1, 4, np.random.default_rng(7))
    text = "x,y,z,dx,dy,dz\n" + "\n".join(",".join(map(repr, [*p, *d])) for p, d in zip(positions.tolist(), directions.tolist()))
    monkeypatch.setattr(sys, "stdin", _stdin(text + "\n"))
    code, out, err = _run(capsys, ["solve", CASE1, "--targets", "-"])
    assert code == 0 and [json.loads(line)["row"] for line in out.splitlines()] == [1, 2, 3, 4]
    # the summary, after a first compile's notice where this test is the first to solve a batch
    assert [line for line in err.splitlines() if not line.startswith("fabrikc: compiling the ")] == ["fabrikc: 4 rows, 4 converged"]


def test_only_one_file_from_standard_input(capsys):
    code, _, err = _run(capsys, ["fk", "-", "-"])
    assert code == 2 and err == "fabrikc fk: only one file can be read from standard input\n"


# --- the first commands -----------------------------------------------------------------

def test_version_and_usage(capsys):
    code, out, _ = _run(capsys, ["--version"])
    assert code == 0 and out == f"fabrikc {fabrikc.__version__}\n"
    code, out, _ = _run(capsys, [])
    assert code == 0 and out.startswith("usage: fabrikc")
    for command in ("solve", "fk", "plot", "bench"):
        assert f"    {command} " in out


def test_plot_and_solve_share_the_iteration_bound():
    sub = build_parser()._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    assert sub["solve"].get_default("max_iter") == sub["plot"].get_default("max_iter") == 1000


def test_header_only_targets_file_says_so(tmp_path, capsys):
    path = tmp_path / "empty.csv"
    path.write_text("x,y,z\n")
    code, out, err = _run(capsys, ["solve", CASE1, "--targets", str(path)])
    assert code == 0 and out == "" and err == f"fabrikc: {path}: a header and no rows: nothing to solve\n"


def test_a_solve_result_is_a_start(case1):
    positions, directions = fabrikc.random_targets(case1, 2, np.random.default_rng(8))
    first = fabrikc.solve(case1, positions[0], directions[0])
    a = fabrikc.solve(case1, positions[1], directions[1], initial=first)
    b = fabrikc.solve(case1, positions[1], directions[1], initial=first.configuration)
    assert a.converged and np.array_equal(a.configuration.as_array(), b.configuration.as_array())


def test_position_only_target_has_a_null_direction_error(capsys):
    code, out, _ = _run(capsys, ["solve", CASE1, "--target", "20", "0", "110"])
    obj = json.loads(out)
    assert code == 0 and obj["direction_error"] is None and obj["reason"] is None


# --- a fast, honest "no" ----------------------------------------------------------------

def test_beyond_reach_is_answered_at_once(case1):
    # the reach of case 1 is 120 mm: anything farther from the base is provably out of reach
    for target in ([0.0, 0.0, 500.0], [1e200, 0.0, 0.0], [-1e300, 1e300, 0.0]):
        result = fabrikc.solve(case1, target)
        assert not result.converged and result.reason == "beyond reach"
        assert result.iterations <= 30 and math.isfinite(result.position_error)
        assert result.restarts == 0
    far = fabrikc.solve(case1, [1e200, 0, 0], [0, 0, 1])
    assert far.position_error == pytest.approx(1e200) and far.reason == "beyond reach"


def test_huge_coordinates_in_the_cli_are_beyond_reach(capsys):
    code, out, err = _run(capsys, ["solve", CASE1, "--target", "1e200", "0", "0"])
    obj = json.loads(out)
    assert code == 1 and err == "" and obj["reason"] == "beyond reach" and obj["position_error"] == 1e200


def test_an_impossible_direction_is_outside_the_bending_limits():
    # one segment bent at most 30°: its tip cannot point backwards, wherever the target is
    robot = Robot((Segment.continuum(40.0, 30.0), Segment.rigid(10.0)))
    for target, direction in (([0, 0, 45], [0, 0, -1]), ([5, 0, 45], [1, 0, 0])):
        result = fabrikc.solve(robot, target, direction)
        assert not result.converged and result.reason == "outside the bending limits" and result.restarts == 0
    case1 = fabrikc.load_robot(CASE1)
    result = fabrikc.solve(case1, [0, 0, 100], [0, 0, -1])
    assert result.reason == "outside the bending limits" and result.iterations < 30


@settings(max_examples=60, deadline=None)
@given(robot=robots(), seed=st.integers(0, 2**32 - 1))
def test_no_reachable_target_is_ever_called_unreachable(robot, seed):
    positions, directions = fabrikc.random_targets(robot, 20, np.random.default_rng(seed))
    batch = fabrikc.solve_batch(robot, positions, directions)
    for i in range(len(batch)):
        assert batch.reason(i) in (None, "not converged"), (i, batch.reason(i))
    batch = fabrikc.solve_batch(robot, positions)
    assert all(r in (None, "not converged") for r in batch.reasons)


def test_the_summary_counts_every_reason(tmp_path, capsys, case1):
    positions, directions = fabrikc.random_targets(case1, 3, np.random.default_rng(9))
    positions = np.vstack([positions, [[0, 0, 400.0], [0, 0, 100.0]]])
    directions = np.vstack([directions, [[0, 0, 1.0], [0, 0, -1.0]]])
    path = _targets_csv(tmp_path / "t.csv", positions, directions)
    code, out, err = _run(capsys, ["solve", CASE1, "--targets", str(path), "--format", "csv"])
    assert code == 0 and err == "fabrikc: 5 rows, 3 converged, beyond reach: 1, outside the bending limits: 1\n"
    rows = list(csv.DictReader(io.StringIO(out)))
    assert [r["reason"] for r in rows] == ["", "", "", "beyond reach", "outside the bending limits"]


# --- output formats ---------------------------------------------------------------------

def test_json_lines_are_the_solution_objects(tmp_path, capsys, case2):
    positions, directions = fabrikc.random_targets(case2, 40, np.random.default_rng(10))
    path = _targets_csv(tmp_path / "t.csv", positions, directions)
    out_file = tmp_path / "out.jsonl"
    code, out, err = _run(capsys, ["solve", CASE2, "--targets", str(path), "--out", str(out_file)])
    assert code == 0 and out == "" and err == "fabrikc: 40 rows, 40 converged\n"
    batch = fabrikc.solve_batch(case2, positions, directions)
    lines = [json.loads(line) for line in out_file.read_text().splitlines()]
    assert lines == [{**batch.to_dict(i), "row": i + 1} for i in range(40)]
    p, z = tip_poses(case2, np.array([[[c.get("theta", 0.0), c.get("delta", 0.0), c["length"]] for c in line["configuration"]]
                                       for line in lines]))
    assert np.abs(p - positions).max() <= 1e-3


def test_csv_output_has_named_columns_and_degrees(tmp_path, capsys, case1):
    positions, _ = fabrikc.random_targets(case1, 30, np.random.default_rng(11))
    path = _targets_csv(tmp_path / "t.csv", positions)
    code, out, _ = _run(capsys, ["solve", CASE1, "--targets", str(path), "--format", "csv", "--degrees"])
    assert code == 0
    rows = list(csv.DictReader(io.StringIO(out)))
    assert list(rows[0]) == ["row", "iterations", "restarts", "converged", "reason", "within_limits", "position_error",
                             "direction_error_deg", "orientation_error_deg", "theta_0_deg", "delta_0_deg", "length_0", "theta_1_deg", "delta_1_deg",
                             "length_1", "theta_2_deg", "delta_2_deg", "length_2"]
    batch = fabrikc.solve_batch(case1, positions)
    assert len(rows) == 30
    for i, row in enumerate(rows):
        assert int(row["row"]) == i + 1 and row["converged"] == "true" and row["direction_error_deg"] == ""
        assert float(row["position_error"]) == batch.position_error[i]
        for k in range(3):
            assert float(row[f"theta_{k}_deg"]) == pytest.approx(math.degrees(batch.configurations[i, k, 0]), rel=1e-15)
            assert float(row[f"length_{k}"]) == batch.configurations[i, k, 2]
    cfg = np.radians(np.array([[[float(r[f"theta_{k}_deg"]), float(r[f"delta_{k}_deg"]), 0.0] for k in range(3)] for r in rows]))
    cfg[:, :, 2] = [[float(r[f"length_{k}"]) for k in range(3)] for r in rows]
    assert np.abs(tip_poses(case1, cfg)[0] - positions).max() <= 1e-3


def test_degrees_in_a_single_solution(capsys, case1):
    code, out, _ = _run(capsys, ["solve", CASE1, "--target", "51.9241", "-25.2981", "95.2654",
                                 "--direction", "0.9236", "0.0795", "0.375", "--degrees"])
    obj = json.loads(out)
    plain = fabrikc.solve(case1, [51.9241, -25.2981, 95.2654], [0.9236, 0.0795, 0.375])
    assert code == 0 and obj["angle_units"] == "deg"
    assert [c["theta"] for c in obj["configuration"]] == pytest.approx(np.degrees(plain.configuration.theta).tolist())


def test_csv_format_needs_targets(capsys):
    code, _, err = _run(capsys, ["solve", CASE1, "--target", "0", "0", "100", "--format", "csv"])
    assert code == 2 and err == "fabrikc solve: --format csv goes with --targets (one target prints one JSON object)\n"


def test_out_into_a_missing_folder_is_one_line(tmp_path, capsys):
    missing = tmp_path / "nowhere" / "out.jsonl"
    code, _, err = _run(capsys, ["solve", CASE1, "--target", "0", "0", "100", "--out", str(missing)])
    assert code == 2 and err.count("\n") == 1 and err.startswith(f"fabrikc: {missing}: --out: cannot write: ")


# --- the sampler ------------------------------------------------------------------------

def test_random_targets_are_the_forward_kinematics_of_random_configurations(case2):
    positions, directions = fabrikc.random_targets(case2, 2000, np.random.default_rng(12))
    cfgs = fabrikc.random_configurations(case2, 2000, np.random.default_rng(12))
    p, z = tip_poses(case2, cfgs)
    assert np.abs(positions - p).max() < 1e-9 and np.abs(directions - z).max() < 1e-12
    # same distribution as one configuration at a time: θ ~ U[0, max], δ ~ U[-π, π), lengths ~ U[min, max]
    for i, seg in enumerate(case2.segments):
        if seg.max_bend_deg is not None:
            assert cfgs[:, i, 0].min() >= 0.0 and cfgs[:, i, 0].max() <= seg.max_bend
            assert cfgs[:, i, 0].mean() == pytest.approx(seg.max_bend / 2, rel=0.05)
            assert abs(cfgs[:, i, 1].mean()) < 0.15 and cfgs[:, i, 1].min() >= -math.pi
        assert seg.length_min <= cfgs[:, i, 2].min() and cfgs[:, i, 2].max() <= seg.length_max
    assert np.array_equal(fabrikc.random_targets(case2, 50, np.random.default_rng(3))[0],
                          fabrikc.random_targets(case2, 50, np.random.default_rng(3))[0])
