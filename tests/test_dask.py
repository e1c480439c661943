"""Dask scale-out on a real two-worker LocalCluster started here (issue 16)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import fabrikc
from fabrikc import InputError
from fabrikc.cli import main

from .conftest import EXAMPLES

distributed = pytest.importorskip("distributed")

CASE1 = str(EXAMPLES / "case1.toml")


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        with distributed.Client(cluster) as c:
            yield c


def _same(a, b):
    for name in ("converged", "iterations", "position_error", "direction_error", "within_limits", "restarts", "configurations",
                 "tip_positions", "tip_directions", "unreachable"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_a_cluster_batch_is_bit_identical_to_the_local_one(client, case1, case2, monkeypatch):
    import fabrikc._cluster

    monkeypatch.setattr(fabrikc._cluster, "CHUNK_ROWS", 700)  # many chunks, a short last one
    for robot in (case1, case2):
        P, Z = fabrikc.random_targets(robot, 5000, np.random.default_rng(1))
        P[17] = [0.0, 0.0, 900.0]  # and an unreachable row
        _same(fabrikc.solve_batch(robot, P, Z, client=client), fabrikc.solve_batch(robot, P, Z))
        _same(fabrikc.solve_batch(robot, P, client=client, max_iter=50), fabrikc.solve_batch(robot, P, max_iter=50))
    empty = fabrikc.solve_batch(case1, np.zeros((0, 3)), client=client)
    assert len(empty) == 0


def test_a_worker_with_two_threads_cannot_abort(case1):
    # numba's workqueue layer aborts a process whose two threads enter a parallel kernel at once;
    # a chunk holds a process-wide lock, so two threads of one worker take turns instead.
    env = {"NUMBA_THREADING_LAYER": "workqueue"}
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=":0", env=env) as cluster:
        with distributed.Client(cluster) as c:
            import fabrikc._cluster as cl

            P, Z = fabrikc.random_targets(case1, 4000, np.random.default_rng(2))
            layer = c.run(lambda: __import__("numba").config.THREADING_LAYER)
            assert list(layer.values()) == ["workqueue"]
            got = fabrikc.solve_batch(case1, P, Z, client=c)
            original = cl.CHUNK_ROWS
            try:
                cl.CHUNK_ROWS = 100  # forty chunks, two threads submitting at once
                got_small = fabrikc.solve_batch(case1, P, Z, client=c)
            finally:
                cl.CHUNK_ROWS = original
    want = fabrikc.solve_batch(case1, P, Z)
    _same(got, want)
    _same(got_small, want)


def test_the_command_line_streams_through_the_scheduler(client, tmp_path, capsys, monkeypatch, case1):
    import fabrikc._stream

    P, Z = fabrikc.random_targets(case1, 300, np.random.default_rng(3))
    path = tmp_path / "t.csv"
    path.write_text("x,y,z,dx,dy,dz\n" + "\n".join(",".join(map(repr, [*p, *z])) for p, z in zip(P.tolist(), Z.tolist())) + "\n")
    monkeypatch.setattr(fabrikc._stream, "OUTPUT_CHUNK", 64)
    for fmt in ("jsonl", "csv"):
        assert main(["solve", CASE1, "--targets", str(path), "--format", fmt]) == 0
        local = capsys.readouterr()
        assert main(["solve", CASE1, "--targets", str(path), "--format", fmt, "--scheduler", client.scheduler.address]) == 0
        remote = capsys.readouterr()
        assert remote.out == local.out and remote.err == local.err == "fabrikc: 300 rows, 300 converged\n"


def test_bad_clients_and_schedulers(case1, capsys):
    with pytest.raises(InputError, match=r"^client: client must be a distributed.Client, got str$"):
        fabrikc.solve_batch(case1, [[0, 0, 100.0]], client="tcp://127.0.0.1:8786")
    code = main(["solve", CASE1, "--target", "0", "0", "100", "--scheduler", "tcp://127.0.0.1:1"])
    assert code == 2 and capsys.readouterr().err == "fabrikc solve: --scheduler goes with --targets (one target is solved here)\n"


def test_unreachable_scheduler_is_one_line(tmp_path, capsys):
    path = tmp_path / "t.csv"
    path.write_text("x,y,z\n0,0,100\n")
    code = main(["solve", CASE1, "--targets", str(path), "--scheduler", "tcp://127.0.0.1:9"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("fabrikc: --scheduler: cannot reach the scheduler at tcp://127.0.0.1:9: ")


def test_importing_fabrikc_does_not_import_dask():
    code = ("import sys, numpy as np, fabrikc, fabrikc.cli; r = fabrikc.load_robot(sys.argv[1]); "
            "fabrikc.solve_batch(r, np.array([[0, 0, 100.0]])); print('distributed' in sys.modules, 'dask' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code, CASE1], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_a_workspace_map_on_the_cluster_is_the_local_one(client, case1):
    local = fabrikc.workspace(case1, voxel=24.0, directions=6)
    remote = fabrikc.workspace(case1, voxel=24.0, directions=6, client=client)
    assert np.array_equal(local.reachable, remote.reachable) and np.array_equal(local.dexterity, remote.dexterity)


def test_the_workspace_command_on_the_scheduler(client, tmp_path, capsys, case1):
    local, remote = tmp_path / "local.npz", tmp_path / "remote.npz"
    assert main(["workspace", CASE1, "--voxel", "24", "--directions", "6", "--out", str(local)]) == 0
    assert main(["workspace", CASE1, "--voxel", "24", "--directions", "6", "--out", str(remote), "--scheduler", client.scheduler.address]) == 0
    capsys.readouterr()
    a, b = fabrikc.WorkspaceMap.load(local), fabrikc.WorkspaceMap.load(remote)
    assert np.array_equal(a.reachable, b.reachable) and np.array_equal(a.dexterity, b.dexterity)
