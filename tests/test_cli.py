"""The CLI contract: commands, JSON fields and exit codes (run in-process through main)."""

from __future__ import annotations

import json
import re
import math

import numpy as np
import pytest

import fabrikc
from fabrikc.cli import build_parser, main

from .conftest import EXAMPLES, ROOT

CASE1 = str(EXAMPLES / "case1.toml")
CASE2 = str(EXAMPLES / "case2.toml")


def _target(robot, seed=3):
    cfg = fabrikc.random_configuration(robot, np.random.default_rng(seed))
    fk = fabrikc.forward(robot, cfg)
    return fk.tip_position, fk.tip_direction


def _run(capsys, argv):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_solve_single_prints_solution_object(capsys, case2):
    p, z = _target(case2)
    code, out, err = _run(capsys, ["solve", CASE2, "--target", *map(str, p), "--direction", *map(str, z)])
    assert code == 0 and err == ""
    obj = json.loads(out)
    assert set(obj) >= {"converged", "iterations", "position_error", "configuration", "tip"}
    assert obj["converged"] is True
    assert isinstance(obj["iterations"], int)
    assert [c["type"] for c in obj["configuration"]] == ["prismatic", "continuum", "rigid", "continuum", "rigid"]
    assert set(obj["configuration"][1]) == {"type", "length", "theta", "delta"}
    assert set(obj["configuration"][0]) == {"type", "length"}
    assert set(obj["tip"]) == {"position", "direction", "quaternion"}
    # independent check: FK of the printed configuration
    fk = fabrikc.forward(case2, obj["configuration"])
    assert np.linalg.norm(fk.tip_position - p) <= 1e-3
    assert np.linalg.norm(fk.tip_position - obj["tip"]["position"]) < 1e-9
    assert obj["position_error"] == pytest.approx(np.linalg.norm(fk.tip_position - p), abs=1e-12)


def test_solve_not_converged_exit_1(capsys):
    code, out, _ = _run(capsys, ["solve", CASE1, "--target", "0", "0", "500", "--direction", "0", "0", "1", "--max-iter", "50"])
    assert code == 1
    obj = json.loads(out)
    assert obj["converged"] is False
    assert obj["position_error"] == pytest.approx(380.0, abs=1e-6)


def test_solve_position_only_and_options(capsys, case1, tmp_path):
    p, _ = _target(case1, 5)
    init = tmp_path / "init.json"
    init.write_text(json.dumps(case1.straight().to_list()))
    code, out, _ = _run(capsys, ["solve", CASE1, "--target", *map(str, p), "--initial", str(init), "--tol", "1e-6", "--max-iter", "500", "--history"])
    obj = json.loads(out)
    assert code == 0 and obj["converged"] and obj["position_error"] <= 1e-6
    assert obj["history"][0] > obj["history"][-1]


def test_solve_method_paper(capsys, case1):
    cfg = np.array([[math.radians(40), 0.5, 50], [math.radians(50), 2.0, 40], [math.radians(30), -1.0, 30]])
    fk = fabrikc.forward(case1, cfg)
    code, out, _ = _run(
        capsys, ["solve", CASE1, "--target", *map(str, fk.tip_position), "--direction", *map(str, fk.tip_direction), "--method", "paper"]
    )
    obj = json.loads(out)
    assert code == 0 and obj["method"] == "paper" and obj["restarts"] == 0


def test_solve_targets_json_lines_in_order(capsys, case1, tmp_path):
    positions, directions = fabrikc.random_targets(case1, 5, np.random.default_rng(11))
    positions[2] = [0.0, 0.0, 400.0]  # unreachable: still a line, exit code stays 0
    path = tmp_path / "t.csv"
    rows = ["x,y,z,dx,dy,dz"] + [",".join(f"{v!r}" for v in map(float, [*p, *z])) for p, z in zip(positions, directions)]
    path.write_text("\n".join(rows) + "\n")
    code, out, err = _run(capsys, ["solve", CASE1, "--targets", str(path), "--max-iter", "200"])
    assert code == 0 and err == "fabrikc: 5 rows, 4 converged, beyond reach: 1\n"  # the summary, on stderr
    lines = [json.loads(line) for line in out.splitlines()]
    assert len(lines) == 5
    assert [line["row"] for line in lines] == [1, 2, 3, 4, 5]
    for i, line in enumerate(lines):
        assert line["converged"] is (i != 2)
        fk = fabrikc.forward(case1, line["configuration"])
        if i != 2:
            assert np.linalg.norm(fk.tip_position - positions[i]) <= 1e-3


def test_solve_targets_position_only_header(capsys, case1, tmp_path):
    positions, _ = fabrikc.random_targets(case1, 3, np.random.default_rng(12))
    path = tmp_path / "t.csv"
    path.write_text("x,y,z\n" + "\n".join(",".join(f"{float(v)!r}" for v in p) for p in positions) + "\n")
    code, out, _ = _run(capsys, ["solve", CASE1, "--targets", str(path)])
    lines = [json.loads(line) for line in out.splitlines()]
    assert code == 0 and [line["converged"] for line in lines] == [True] * 3


def test_fk_prints_tip_and_frames(capsys, case2, tmp_path):
    cfg = fabrikc.random_configuration(case2, np.random.default_rng(2))
    path = tmp_path / "c.json"
    path.write_text(json.dumps(cfg.to_list()))
    code, out, _ = _run(capsys, ["fk", CASE2, str(path)])
    obj = json.loads(out)
    fk = fabrikc.forward(case2, cfg)
    assert code == 0
    np.testing.assert_allclose(obj["tip"]["position"], fk.tip_position, atol=1e-12)
    np.testing.assert_allclose(obj["tip"]["direction"], fk.tip_direction, atol=1e-12)
    assert len(obj["frames"]) == 5
    np.testing.assert_allclose(obj["frames"][1]["rotation"], fk.frames[2][:3, :3], atol=1e-12)
    assert obj["frames"][-1]["position"] == obj["tip"]["position"]


def test_fk_accepts_a_solution_object(capsys, case1, tmp_path):
    p, z = _target(case1)
    _run(capsys, ["solve", CASE1, "--target", *map(str, p), "--direction", *map(str, z)])
    result = fabrikc.solve(case1, p, z)
    path = tmp_path / "solution.json"
    path.write_text(json.dumps(result.to_dict()))
    code, out, _ = _run(capsys, ["fk", CASE1, str(path)])
    assert code == 0
    np.testing.assert_allclose(json.loads(out)["tip"]["position"], result.tip_position, atol=1e-12)


def test_parser_lists_the_commands():
    parser = build_parser()
    args = parser.parse_args(["solve", CASE1, "--target", "1", "2", "3"])
    assert args.command == "solve" and args.target == [1.0, 2.0, 3.0] and args.direction is None


def test_bench_quick_writes_markdown_and_json_into_its_own_folder(tmp_path, capsys, monkeypatch):
    tracked = [ROOT / "BENCHMARKS.md", ROOT / "benchmarks" / "results.json"]
    before = [p.read_bytes() for p in tracked]
    monkeypatch.chdir(tmp_path)
    code = main(["bench", "--quick"])
    err = capsys.readouterr().err
    assert code == 0
    (folder,) = tmp_path.glob("fabrikc-bench-*")  # a new folder here, named in the output
    assert f"wrote {folder / 'BENCHMARKS.md'} and {folder / 'results.json'}" in err
    assert [p.read_bytes() for p in tracked] == before  # the checkout's files are untouched
    results = json.loads((folder / "results.json").read_text())
    assert results["quick"] is True
    assert set(results) >= {"machine", "fig5", "table4", "random", "crvis", "scipy", "batch", "budget", "tracking", "cli"}
    assert results["random"]["case1/pose"]["batch"]["fabrikc"]["success"] >= 0.99
    assert results["random"]["case1/pose"]["batch"]["dls"]["batch_us_per_solve"] > 0.0
    text = (folder / "BENCHMARKS.md").read_text()
    assert "Table IV" in text and "solves/s" in text and results["machine"]["numba"] in text
    # the report renders the same page from results.json alone, measuring nothing
    assert main(["bench", "--report", str(folder / "results.json"), "--out", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again" / "BENCHMARKS.md").read_text() == text


def test_bench_runs_chosen_suites_and_refuses_unknown_ones(tmp_path, capsys):
    assert main(["bench", "--quick", "--only", "fig5,table4", "--out", str(tmp_path)]) == 0
    assert set(json.loads((tmp_path / "results.json").read_text())) == {"machine", "quick", "block", "fig5", "table4"}
    capsys.readouterr()
    assert main(["bench", "--only", "fig6", "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("fabrikc bench: --only: unknown suite 'fig6' (one of fig5, table4,")


def test_bench_out_that_is_a_file_is_refused_before_measuring(tmp_path, capsys):
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    code = main(["bench", "--quick", "--out", str(blocker / "sub")])
    err = capsys.readouterr().err
    assert code == 2
    assert re.fullmatch(rf"fabrikc bench: --out {re.escape(str(blocker / 'sub'))}: cannot make the folder: .+\n", err)


@pytest.mark.parametrize("method", ["jacobian", "dls", "fabrikc", "paper"])
def test_solve_every_method_from_the_cli(capsys, case2, method):
    p, z = _target(case2, 9)
    code, out, _ = _run(capsys, ["solve", CASE2, "--target", *map(str, p), "--direction", *map(str, z), "--method", method])
    obj = json.loads(out)
    assert obj["method"] == method
    assert code == (0 if obj["converged"] else 1)
    fk = fabrikc.forward(case2, obj["configuration"])
    assert obj["position_error"] == pytest.approx(float(np.linalg.norm(fk.tip_position - p)), abs=1e-12)


def test_output_never_carries_nan(capsys, monkeypatch):
    import fabrikc._commands as commands

    def broken(*args, **kwargs):
        class R:
            converged = True
            history = None

            def to_dict(self):
                return {"position_error": float("nan")}

        return R()

    monkeypatch.setattr(commands, "solve", broken)
    code = main(["solve", CASE1, "--target", "1", "2", "3"])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    assert captured.err.splitlines() == ["fabrikc: internal error: a non-finite number in the output (please report it)"]


def test_solve_targets_progress_bar_on_a_terminal(monkeypatch, capsys, case1, tmp_path):
    import io
    import sys

    class _Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    positions, directions = fabrikc.random_targets(case1, 3, np.random.default_rng(13))
    path = tmp_path / "t.csv"
    rows = ["x,y,z,dx,dy,dz"] + [",".join(f"{v!r}" for v in map(float, [*p, *z])) for p, z in zip(positions, directions)]
    path.write_text("\n".join(rows) + "\n")
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert main(["solve", CASE1, "--targets", str(path)]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 3
    bar, summary = terminal.getvalue().rsplit("\n", 2)[:2]
    assert "\r" in bar and summary == "fabrikc: 3 rows, 3 converged"
    assert bar.split("\r")[-1] == f"fabrikc: [{'#' * 30}] 3/3 targets"
