"""Every bad input gives one line naming the file, field or row, and exit code 2 (never a traceback)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import fabrikc
from fabrikc import InputError, RobotError
from fabrikc.cli import main

from .conftest import EXAMPLES

GOOD_SEG = '[[segments]]\ntype = "continuum"\nlength = 40.0\n'


def _robot_file(tmp_path, text, name="robot.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


ROBOT_CASES = [
    ("malformed", 'name = "x"\n[[segments]\n', r"malformed TOML"),
    ("no_segments", 'name = "x"\n', r": segments: robot has no segments$"),
    ("empty_segments", "segments = []\n", r": segments: robot has no segments$"),
    ("unknown_type", GOOD_SEG + '[[segments]]\ntype = "telescope"\nlength = 3.0\n',
     r": segments\[1\]\.type: unknown segment type 'telescope' \(one of continuum, rigid, prismatic\)$"),
    ("missing_type", "[[segments]]\nlength = 3.0\n", r": segments\[0\]\.type: missing type"),
    ("missing_length", '[[segments]]\ntype = "rigid"\n', r": segments\[0\]\.length: missing length$"),
    ("negative_length", '[[segments]]\ntype = "continuum"\nlength = -5.0\n', r": segments\[0\]\.length: length must be > 0, got -5$"),
    ("zero_length", GOOD_SEG + '[[segments]]\ntype = "rigid"\nlength = 0\n', r": segments\[1\]\.length: length must be > 0, got 0$"),
    ("nan_length", '[[segments]]\ntype = "continuum"\nlength = nan\n', r": segments\[0\]\.length: length must be a finite number, got nan$"),
    ("string_length", '[[segments]]\ntype = "continuum"\nlength = "40"\n', r": segments\[0\]\.length: length must be a finite number, got '40'$"),
    ("min_gt_max", '[[segments]]\ntype = "prismatic"\nlength = [150.0, 0.0]\n', r": segments\[0\]\.length: length range min 150 > max 0$"),
    ("prismatic_fixed", '[[segments]]\ntype = "prismatic"\nlength = 10.0\n' + GOOD_SEG, r": segments\[0\]\.length: a prismatic segment needs a range"),
    ("prismatic_negative", '[[segments]]\ntype = "prismatic"\nlength = [-1.0, 10.0]\n', r": segments\[0\]\.length: length must be >= 0, got -1$"),
    ("bend_zero", '[[segments]]\ntype = "continuum"\nlength = 40.0\nmax_bend_deg = 0\n', r": segments\[0\]\.max_bend_deg: max_bend_deg must be in \(0, 180\], got 0$"),
    ("bend_over", '[[segments]]\ntype = "continuum"\nlength = 40.0\nmax_bend_deg = 181\n', r": segments\[0\]\.max_bend_deg: max_bend_deg must be in \(0, 180\], got 181$"),
    ("bend_nan", '[[segments]]\ntype = "continuum"\nlength = 40.0\nmax_bend_deg = nan\n', r": segments\[0\]\.max_bend_deg: max_bend_deg must be in \(0, 180\], got nan$"),
    ("bend_on_rigid", '[[segments]]\ntype = "rigid"\nlength = 4.0\nmax_bend_deg = 90\n', r": segments\[0\]\.max_bend_deg: max_bend_deg is only allowed on continuum segments$"),
    ("typo_in_segment", GOOD_SEG + "max_bend = 30\n", r": segments\[0\]\.max_bend: unknown key 'max_bend' \(did you mean max_bend_deg\?\)$"),
    ("typo_at_top", "base_positon = [0, 0, 0]\n" + GOOD_SEG, r": base_positon: unknown key 'base_positon' \(did you mean base_position\?\)$"),
    ("segment_singular", '[[segment]]\ntype = "continuum"\nlength = 40.0\n', r": segment: unknown key 'segment' \(did you mean segments\?\)$"),
    ("unknown_key_far_from_any", "colour = 3\n" + GOOD_SEG, r": colour: unknown key 'colour' \(known: name, units, base_position, base_rotation, segments\)$"),
    ("unknown_units", 'units = "furlong"\n' + GOOD_SEG, r": units: unknown units 'furlong' \(one of mm, cm, m, in\)$"),
    ("bad_base_rotation", "base_rotation = [[1, 0, 0], [0, 2, 0], [0, 0, 1]]\n" + GOOD_SEG, r": base_rotation: base_rotation must be a proper rotation matrix$"),
]


@pytest.mark.parametrize("name, text, pattern", ROBOT_CASES, ids=[c[0] for c in ROBOT_CASES])
def test_bad_robot_file_api(tmp_path, name, text, pattern):
    path = _robot_file(tmp_path, text)
    with pytest.raises(RobotError, match=re.escape(str(path)) + ".*" + pattern):
        fabrikc.load_robot(path)


@pytest.mark.parametrize("name, text, pattern", ROBOT_CASES, ids=[c[0] for c in ROBOT_CASES])
def test_bad_robot_file_cli(tmp_path, capsys, name, text, pattern):
    path = _robot_file(tmp_path, text)
    code = main(["solve", str(path), "--target", "0", "0", "40"])
    err = capsys.readouterr()
    assert code == 2
    assert err.out == ""
    lines = err.err.splitlines()
    assert len(lines) == 1 and "Traceback" not in err.err
    assert re.search(re.escape(str(path)) + ".*" + pattern, lines[0]), lines[0]


def test_missing_robot_file(tmp_path, capsys):
    path = tmp_path / "nope.toml"
    assert main(["fk", str(path), str(path)]) == 2
    assert re.fullmatch(rf"fabrikc: {re.escape(str(path))}: cannot read robot file: No such file or directory\n", capsys.readouterr().err)


CSV_CASES = [
    ("wrong_columns", "x,y,z,dx,dy,dz\n1,2,3,0,0,1\n1,2,3,0,0\n", r": row 2: expected 6 columns \(x,y,z,dx,dy,dz\), got 5$"),
    ("not_a_number", "x,y,z,dx,dy,dz\n1,2,abc,0,0,1\n", r": row 1: column z: not a number: 'abc'$"),
    ("nan", "x,y,z,dx,dy,dz\n1,2,3,0,0,1\n1,2,3,0,0,1\nnan,2,3,0,0,1\n", r": row 3: column x: must be finite, got nan$"),
    ("nan_direction", "x,y,z,dx,dy,dz\n1,2,3,nan,0,1\n", r": row 1: column dx: must be finite, got nan$"),
    ("zero_direction", "x,y,z,dx,dy,dz\n1,2,3,0,0,0\n", r": row 1: direction \(dx, dy, dz\) is zero$"),
    ("bad_header", "a,b,c\n1,2,3\n", r": header: header must be x,y,z,dx,dy,dz or x,y,z or x,y,z,qw,qx,qy,qz, got a,b,c$"),
    ("empty", "", r": empty file"),
    ("typo_in_header", "x,y,zz\n1,2,3\n", r": header: unknown column 'zz' \(did you mean z\?\)$"),
    ("position_only_columns", "x,y,z\n1,2,3,4\n", r": row 1: expected 3 columns \(x,y,z\), got 4$"),
]


@pytest.mark.parametrize("name, text, pattern", CSV_CASES, ids=[c[0] for c in CSV_CASES])
def test_bad_targets_csv(tmp_path, capsys, name, text, pattern):
    path = tmp_path / "targets.csv"
    path.write_text(text)
    code = main(["solve", str(EXAMPLES / "case1.toml"), "--targets", str(path)])
    captured = capsys.readouterr()
    assert code == 2
    assert captured.out == ""  # validated before any output
    lines = captured.err.splitlines()
    assert len(lines) == 1
    assert re.search(re.escape(str(path)) + pattern, lines[0]), lines[0]


@pytest.mark.parametrize(
    "direction, pattern",
    [(["0", "0", "0"], r"target direction must be non-zero, got \[0.0, 0.0, 0.0\]$"), (["nan", "0", "1"], r"--direction: must be finite, got nan$")],
)
def test_bad_direction_cli(capsys, direction, pattern):
    code = main(["solve", str(EXAMPLES / "case1.toml"), "--target", "10", "0", "100", "--direction", *direction])
    err = capsys.readouterr().err.splitlines()
    assert code == 2 and len(err) == 1 and re.search(pattern, err[0]), err


def test_bad_direction_api(case1):
    with pytest.raises(InputError, match=r"^target direction must be non-zero"):
        fabrikc.solve(case1, [10, 0, 100], [0, 0, 0])
    with pytest.raises(InputError, match=r"^target direction must be finite, got \[nan, 0.0, 1.0\]$"):
        fabrikc.solve(case1, [10, 0, 100], [np.nan, 0, 1])
    with pytest.raises(InputError, match=r"^target position must be 3 numbers, got 2$"):
        fabrikc.solve(case1, [10, 0])


CONFIG_CASES = [
    ("too_few", [{"type": "continuum", "length": 50.0, "theta": 0.1, "delta": 0.0}],
     r": configuration has 1 entries but the robot has 3 segments$"),
    ("wrong_type", [{"type": "rigid", "length": 50.0}] + [{"type": "continuum", "length": 40.0, "theta": 0, "delta": 0}] * 2,
     r": configuration\[0\]\.type: type 'rigid' does not match the robot's 'continuum' segment$"),
    ("missing_theta", [{"type": "continuum", "length": 50.0, "delta": 0.0}] + [{"type": "continuum", "length": 40.0, "theta": 0, "delta": 0}] * 2,
     r": configuration\[0\]: missing 'theta'$"),
    ("nan_theta", [{"type": "continuum", "length": 50.0, "theta": "NaN", "delta": 0.0}] + [{"type": "continuum", "length": 40.0, "theta": 0, "delta": 0}] * 2,
     r": configuration\[0\]\.theta: must be a finite number, got 'NaN'$"),
    ("wrong_length", [{"type": "continuum", "length": 55.0, "theta": 0.0, "delta": 0.0}] + [{"type": "continuum", "length": 40.0, "theta": 0, "delta": 0}] * 2,
     r": configuration\[0\]\.length: length 55 outside \[50, 50\]$"),
    ("not_a_list", {"theta": 1}, r": configuration must be a list of segment objects, a list of \[theta, delta, length\] rows, or an object holding a 'configuration'$"),
    ("not_a_list_at_all", 3, r": configuration must be a list of segment objects, a list of \[theta, delta, length\] rows, or an object holding a 'configuration'$"),
    ("unknown_key", [{"type": "continuum", "length": 50.0, "thetaa": 0.1, "theta": 0.1, "delta": 0.0}] + [{"type": "continuum", "length": 40.0, "theta": 0, "delta": 0}] * 2,
     r": configuration\[0\]\.thetaa: unknown key 'thetaa' \(did you mean theta\?\)$"),
    ("row_of_two", [[0.1, 0.2], [0.0, 0.0, 40.0], [0.0, 0.0, 30.0]], r": configuration\[0\]: must be \[theta, delta, length\], got 2 values$"),
]


@pytest.mark.parametrize("name, config, pattern", CONFIG_CASES, ids=[c[0] for c in CONFIG_CASES])
def test_bad_configuration(tmp_path, capsys, name, config, pattern):
    path = tmp_path / "config.json"
    path.write_text(json.dumps(config))
    code = main(["fk", str(EXAMPLES / "case1.toml"), str(path)])
    err = capsys.readouterr().err.splitlines()
    assert code == 2 and len(err) == 1
    assert re.search(re.escape(str(path)) + pattern, err[0]), err[0]
    code = main(["solve", str(EXAMPLES / "case1.toml"), "--target", "0", "0", "100", "--initial", str(path)])
    err = capsys.readouterr().err.splitlines()
    assert code == 2 and len(err) == 1 and re.search(pattern, err[0])


def test_malformed_configuration_json(tmp_path, capsys):
    path = tmp_path / "config.json"
    path.write_text("[{")
    assert main(["fk", str(EXAMPLES / "case1.toml"), str(path)]) == 2
    assert re.match(re.escape(f"fabrikc: {path}: malformed JSON"), capsys.readouterr().err)


def test_usage_errors_are_one_line(capsys):
    assert main(["solve", str(EXAMPLES / "case1.toml")]) == 2
    assert capsys.readouterr().err.splitlines() == ["fabrikc solve: one of the arguments --target --targets is required"]
    assert main(["solve", str(EXAMPLES / "case1.toml"), "--target", "1", "2", "3", "--tol", "-1"]) == 2
    assert capsys.readouterr().err.splitlines() == ["fabrikc solve: argument --tol: must be a positive number, got -1"]
    assert main(["solve", str(EXAMPLES / "case1.toml"), "--target", "1", "2", "3", "--method", "magic"]) == 2
    assert "invalid choice: 'magic'" in capsys.readouterr().err


def test_api_validation_messages(case1):
    with pytest.raises(InputError, match=r"^tol must be a positive number, got 0$"):
        fabrikc.solve(case1, [0, 0, 100], tol=0)
    with pytest.raises(InputError, match=r"^unknown method 'newton' \(one of fabrikc, paper, jacobian, dls\)$"):
        fabrikc.solve(case1, [0, 0, 100], method="newton")  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"^configuration: expected shape \(3, 3\), got \(2, 3\)$"):
        fabrikc.solve(case1, [0, 0, 100], initial=np.zeros((2, 3)))
    with pytest.raises(RobotError, match=r"^segments: robot has no segments$"):
        fabrikc.Robot(())


def test_bad_arrays_are_reported_by_the_kernel_check(case1):
    # ndarray targets take the fast path: the compiled check reports the same messages
    with pytest.raises(InputError, match=r"^target direction must be finite, got \[nan, 0.0, 1.0\]$"):
        fabrikc.solve(case1, np.array([10.0, 0, 100]), np.array([np.nan, 0, 1]))
    with pytest.raises(InputError, match=r"^target direction must be non-zero, got \[0.0, 0.0, 0.0\]$"):
        fabrikc.solve(case1, np.array([10.0, 0, 100]), np.zeros(3))
    with pytest.raises(InputError, match=r"^target position must be finite, got \[10.0, inf, 100.0\]$"):
        fabrikc.solve(case1, np.array([10.0, np.inf, 100]))
    with pytest.raises(InputError, match=r"^target position must be finite, got \[10.0, inf, 100.0\]$"):
        fabrikc.trace(case1, np.array([10.0, np.inf, 100]))
    with pytest.raises(InputError, match=r"^target position must be 3 numbers, got 4$"):
        fabrikc.solve(case1, np.zeros(4))
    # an (n, 3) start array is checked for NaN / inf by the kernel, with the message of any configuration
    start = case1.straight().as_array()
    start[1, 1] = np.nan
    for call in (fabrikc.solve, fabrikc.solve_batch, fabrikc.trace):
        with pytest.raises(InputError, match=r"^configuration\.delta: values must be finite$"):
            call(case1, np.array([[10.0, 0, 100]]) if call is fabrikc.solve_batch else np.array([10.0, 0, 100]), initial=start)
