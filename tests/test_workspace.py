"""Workspace maps: checked against forward-kinematics sampling, saved and loaded, drawn, and
from the command line (issue 16)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fabrikc
from benchmarks._reference import tip_poses
from fabrikc import InputError
from fabrikc.cli import main

from .conftest import EXAMPLES

CASE1 = str(EXAMPLES / "case1.toml")


@pytest.fixture(scope="module")
def coarse(case1):
    return fabrikc.workspace(case1, voxel=12.0, directions=12)


def _voxel_of(wmap, points):
    return np.round((points - wmap.origin) / wmap.voxel).astype(int)


def test_every_voxel_forward_kinematics_reaches_is_marked_beyond_the_boundary_band(coarse, case1):
    cfgs = fabrikc.random_configurations(case1, 300_000, np.random.default_rng(1))
    tips, _ = tip_poses(case1, cfgs)
    idx = _voxel_of(coarse, tips)
    n = coarse.shape[0]
    assert idx.min() >= 0 and idx.max() < n  # the grid holds the whole workspace
    hit = np.zeros(coarse.shape, dtype=bool)
    hit[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    # the band: voxels with a neighbour (of 26) that forward kinematics does not reach
    padded = np.pad(hit, 1)
    interior = np.ones_like(hit)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                interior &= padded[1 + dx : n + 1 + dx, 1 + dy : n + 1 + dy, 1 + dz : n + 1 + dz]
    assert interior.sum() > 200
    assert coarse.reachable[interior].all()
    # and no voxel is marked reachable that nothing reaches near it
    assert not (coarse.reachable & ~_dilate(hit)).any()


def _dilate(mask):
    n = mask.shape[0]
    padded = np.pad(mask, 1)
    out = np.zeros_like(mask)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                out |= padded[1 + dx : n + 1 + dx, 1 + dy : n + 1 + dy, 1 + dz : n + 1 + dz]
    return out


def test_reachable_centres_are_reached_and_dexterity_is_the_fraction_solved(coarse, case1):
    centers = coarse.centers()
    picks = np.argwhere(coarse.reachable)[::37]
    P = centers[picks[:, 0], picks[:, 1], picks[:, 2]]
    res = fabrikc.solve_batch(case1, P, max_iter=coarse.max_iter)
    assert np.linalg.norm(tip_poses(case1, res.configurations)[0] - P, axis=1).max() <= 1e-3
    for k, (i, j, m) in enumerate(picks[:10]):
        b = fabrikc.solve_batch(case1, np.repeat(P[k][None], 12, axis=0), coarse.directions, max_iter=coarse.max_iter)
        assert coarse.dexterity[i, j, m] == b.converged.mean()
    beyond = np.linalg.norm(centers - np.asarray(case1.base_position), axis=-1) > case1.reach
    assert not coarse.reachable[beyond].any() and (coarse.dexterity[~coarse.reachable] == 0).all()
    assert np.allclose(np.linalg.norm(coarse.directions, axis=1), 1.0)


def test_a_map_is_saved_and_loaded(coarse, tmp_path):
    path = tmp_path / "map.npz"
    coarse.save(path)
    back = fabrikc.WorkspaceMap.load(path)
    assert back.robot == coarse.robot and back.voxel == coarse.voxel and back.max_iter == coarse.max_iter
    for name in ("origin", "reachable", "dexterity", "directions"):
        assert np.array_equal(getattr(back, name), getattr(coarse, name))
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match=r"bad\.npz: not a workspace map: "):
        fabrikc.WorkspaceMap.load(tmp_path / "bad.npz")


def test_bad_arguments(case1):
    with pytest.raises(InputError, match=r"^voxel: voxel must be a positive number, got 0$"):
        fabrikc.workspace(case1, voxel=0)
    with pytest.raises(InputError, match=r"^voxel: voxel 0.1 makes 2400 voxels a side \(at most 1024\): use a larger one$"):
        fabrikc.workspace(case1, voxel=0.1)
    with pytest.raises(InputError, match=r"^directions: directions must be a positive integer, got 0$"):
        fabrikc.workspace(case1, voxel=10.0, directions=0)


def test_the_workspace_command(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out, png = tmp_path / "map.npz", tmp_path / "map.png"
    assert main(["workspace", CASE1, "--voxel", "20", "--directions", "6", "--out", str(out), "--plot", str(png)]) == 0
    obj = json.loads(capsys.readouterr().out)
    wmap = fabrikc.WorkspaceMap.load(out)
    assert obj["shape"] == [12, 12, 12] and obj["reachable_voxels"] == int(wmap.reachable.sum()) > 0 and obj["units"] == "mm"
    assert png.stat().st_size > 10_000
    assert main(["workspace", CASE1, "--voxel", "20", "--out", str(tmp_path / "map.csv")]) == 2
    assert capsys.readouterr().err == "fabrikc workspace: --out must end in .npz, got 'map.csv'\n"
    assert main(["workspace", CASE1, "--voxel", "-1", "--out", str(out)]) == 2
    assert capsys.readouterr().err == "fabrikc workspace: argument --voxel: must be a positive number, got -1\n"
    html = tmp_path / "map.html"
    assert main(["workspace", CASE1, "--voxel", "30", "--directions", "4", "--out", str(out), "--plot", str(html)]) == 0
    capsys.readouterr()
    assert "reachable voxels" in html.read_text()


def test_a_map_among_obstacles_counts_only_clear_solutions(coarse, case1):
    from .test_obstacles import sampled_clearance

    ball = fabrikc.Sphere([40.0, 0.0, 80.0], 25.0)
    among = fabrikc.workspace(case1, voxel=12.0, directions=12, scene=[ball])
    centers = among.centers()
    inside = ball.distance(centers) < 0.0
    assert inside.any() and not among.reachable[inside].any()  # the tip cannot be inside the ball
    assert not (among.reachable & ~coarse.reachable).any() and (among.dexterity <= coarse.dexterity + 1e-12).all()
    assert among.reachable.sum() < coarse.reachable.sum()
    lost = np.argwhere(coarse.reachable & ~among.reachable & ~inside)
    assert len(lost) > 0  # some centres outside the ball are reached only through it
    kept = np.argwhere(among.reachable)
    for i, j, k in kept[np.random.default_rng(0).choice(len(kept), 20, replace=False)]:
        r = fabrikc.solve(case1, centers[i, j, k], max_iter=among.max_iter, obstacles=[ball])
        assert r.converged and sampled_clearance(case1, r.configuration, [ball]) >= 0.0


def test_the_workspace_command_among_obstacles(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text('units = "cm"\n[[obstacles]]\ntype = "sphere"\ncenter = [4, 0, 8]\nradius = 2.5\n')
    plain, among = tmp_path / "plain.npz", tmp_path / "among.npz"
    assert main(["workspace", CASE1, "--voxel", "20", "--directions", "4", "--out", str(plain)]) == 0
    assert main(["workspace", CASE1, "--voxel", "20", "--directions", "4", "--out", str(among), "--scene", str(scene)]) == 0
    capsys.readouterr()
    assert fabrikc.WorkspaceMap.load(among).reachable.sum() < fabrikc.WorkspaceMap.load(plain).reachable.sum()
    assert main(["workspace", CASE1, "--voxel", "20", "--out", str(among), "--margin", "1"]) == 2
    assert capsys.readouterr().err == "fabrikc workspace: --margin goes with --scene\n"
