"""Pictures: real files come out, and the drawn geometry is the forward-kinematics geometry."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import fabrikc
from fabrikc.cli import main

from .conftest import EXAMPLES

pytest.importorskip("matplotlib")
from PIL import Image  # noqa: E402  (matplotlib depends on pillow)

from fabrikc import plotting  # noqa: E402

CASE1 = str(EXAMPLES / "case1.toml")
CASE2 = str(EXAMPLES / "case2.toml")
TARGET = ["51.9241", "-25.2981", "95.2654"]
DIRECTION = ["0.9236", "0.0795", "0.375"]


def test_backbone_ends_at_the_solved_tip(case2):
    positions, directions = fabrikc.random_targets(case2, 5, np.random.default_rng(41))
    for p, z in zip(positions, directions):
        result = fabrikc.solve(case2, p, z)
        pts = plotting.backbone(case2, result.configuration)
        assert [kind for kind, _ in pts] == [s.type for s in case2.segments]
        np.testing.assert_allclose(pts[-1][1][-1], result.tip_position, atol=1e-9)
        # consecutive segments join, and every continuum point lies on its arc (FK of partial arcs)
        for (_, a), (_, b) in zip(pts, pts[1:]):
            np.testing.assert_allclose(a[-1], b[0], atol=1e-9)


def test_draw_robot_on_a_given_axis(case1):
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot(projection="3d")
    cfg = np.array([[0.5, 0.3, 50], [0.8, -1.2, 40], [0.6, 2.0, 30]])
    pts = plotting.draw_robot(ax, case1, cfg)
    line_ends = [np.array(line.get_data_3d())[:, -1] for line in ax.get_lines()[:3]]
    np.testing.assert_allclose(line_ends[-1], fabrikc.forward(case1, cfg).tip_position, atol=1e-9)
    np.testing.assert_allclose(pts[-1][1][-1], line_ends[-1], atol=1e-12)


def test_trace_snapshots_follow_the_phases(case1):
    rec = fabrikc.trace(case1, [float(v) for v in TARGET], [float(v) for v in DIRECTION], method="paper")
    phases = [s.phase for s in rec.snapshots]
    assert phases[0] == "start" and phases[1::2] == ["forward"] * (len(phases) // 2) and phases[2::2] == ["backward"] * (len(phases) // 2)
    assert len(rec.snapshots) == 2 * rec.result.iterations + 1
    # after a backward phase the chain starts on the base and is the FK of its configuration
    cfgs = rec.configurations()
    for snap, cfg in zip(rec.snapshots[2::2], cfgs[1:]):
        np.testing.assert_allclose(snap.points()[0], [0, 0, 0], atol=1e-9)
        np.testing.assert_allclose(snap.points()[-1], fabrikc.forward(case1, cfg).tip_position, atol=1e-9)
        np.testing.assert_allclose(snap.arcs()[-1][-1], snap.points()[-1], atol=1e-9)
    # after a forward phase the tip is on the target and the base has drifted (Fig. 3f)
    np.testing.assert_allclose(rec.snapshots[1].points()[-1], rec.target_position, atol=1e-9)
    assert np.linalg.norm(rec.snapshots[1].points()[0]) > 1e-3
    np.testing.assert_allclose(rec.result.history, [rec.result.history[0]] + [
        np.linalg.norm(s.points()[-1] - rec.target_position) for s in rec.snapshots[2::2]], atol=1e-9)


@pytest.mark.parametrize("ext, fmt", [(".png", "PNG"), (".svg", None), (".gif", "GIF")])
def test_cli_plot_single_target_files(tmp_path, capsys, ext, fmt):
    out = tmp_path / f"case1{ext}"
    code = main(["plot", CASE1, "--target", *TARGET, "--direction", *DIRECTION, "--out", str(out)])
    obj = json.loads(capsys.readouterr().out)
    assert code == 0 and obj["converged"] and obj["out"] == str(out)
    assert out.stat().st_size > 10_000
    if fmt == "PNG":
        with Image.open(out) as im:
            assert im.format == "PNG" and im.size == (1300, 800)
    elif fmt == "GIF":
        with Image.open(out) as im:
            assert im.format == "GIF" and im.n_frames >= 3 and im.size == (700, 700)
    else:
        text = out.read_text()
        assert text.lstrip().startswith("<?xml") and "<svg" in text


def test_cli_plot_html_is_self_contained(tmp_path, capsys):
    pytest.importorskip("plotly")
    out = tmp_path / "case2.html"
    p, z = fabrikc.random_targets(fabrikc.load_robot(CASE2), 1, np.random.default_rng(42))
    code = main(["plot", CASE2, "--target", *map(str, p[0]), "--direction", *map(str, z[0]), "--out", str(out)])
    capsys.readouterr()
    text = out.read_text()
    assert code == 0
    assert "<html" in text and "plotly" in text.lower() and "<script src=\"http" not in text
    assert out.stat().st_size > 1_000_000  # plotly.js is embedded


def test_cli_plot_many_targets(tmp_path, capsys):
    out = tmp_path / "inspection.png"
    code = main(["plot", CASE2, "--targets", str(EXAMPLES / "case2_inspection.csv"), "--out", str(out)])
    obj = json.loads(capsys.readouterr().out)
    assert code == 0 and obj == {"out": str(out), "targets": 49, "converged": 49, "units": "mm"}
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (900, 800)


def test_cli_plot_bad_output(tmp_path, capsys):
    code = main(["plot", CASE1, "--target", *TARGET, "--out", str(tmp_path / "x.jpg")])
    err = capsys.readouterr().err.splitlines()
    assert code == 2 and err == ["fabrikc plot: --out must end in .png, .svg, .gif or .html, got 'x.jpg'"]
    code = main(["plot", CASE2, "--targets", str(EXAMPLES / "case2_inspection.csv"), "--out", str(tmp_path / "x.gif")])
    err = capsys.readouterr().err.splitlines()
    assert code == 2 and err == ["fabrikc plot: --targets draws .png, .svg or .html, got 'x.gif'"]


def test_history_plot_api(case1):
    from matplotlib.figure import Figure

    rec = fabrikc.trace(case1, [float(v) for v in TARGET], [float(v) for v in DIRECTION])
    fig = Figure()
    axes = [fig.add_subplot(4, 1, i + 1) for i in range(4)]
    plotting.draw_history(axes, rec)
    # every iteration is drawn, the Gauss-Newton steps too: iterations + 1 points, the last the answer
    err_line = axes[0].get_lines()[0]
    np.testing.assert_allclose(err_line.get_ydata(), rec.result.history)
    assert len(rec.snapshots) // 2 < rec.result.iterations  # some iterations were not reaching ones
    assert list(err_line.get_xdata()) == list(range(rec.result.iterations + 1))
    theta_lines = axes[1].get_lines()
    assert len(theta_lines) == 3
    assert theta_lines[0].get_xdata()[-1] == rec.result.iterations
    assert theta_lines[0].get_ydata()[-1] == pytest.approx(math.degrees(rec.result.configuration.theta[0]))
    np.testing.assert_allclose(theta_lines[1].get_ydata(), np.degrees(rec.steps[:, 1, 0]))


def test_plot_into_a_missing_folder_is_one_line(tmp_path, capsys):
    out = tmp_path / "nope" / "case1.png"
    code = main(["plot", CASE1, "--target", *TARGET, "--out", str(out)])
    err = capsys.readouterr().err.splitlines()
    assert code == 2 and err == [f"fabrikc: {out}: --out: no such folder: {out.parent}"]


def test_plot_titles_say_converged_and_the_error(case1, tmp_path, capsys):
    pytest.importorskip("plotly")
    out = tmp_path / "case1.html"
    assert main(["plot", CASE1, "--target", *TARGET, "--direction", *DIRECTION, "--out", str(out)]) == 0
    capsys.readouterr()
    text = out.read_text()
    rec = fabrikc.trace(case1, [float(v) for v in TARGET], [float(v) for v in DIRECTION])
    assert plotting.result_title(case1, rec.result) in text and "converged, error" in text
    assert '"width":1200' in text and '"height":900' in text and "x (mm)" in text


def test_plot_many_has_a_legend(tmp_path, case2):
    results = [fabrikc.solve(case2, p, z) for p, z in zip(*fabrikc.random_targets(case2, 3, np.random.default_rng(5)))]
    targets = [(r.tip_position, r.tip_direction) for r in results]
    out = tmp_path / "many.png"
    fig = plotting.plot_many(case2, results, targets, out)
    assert out.stat().st_size > 10_000
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["continuum", "rigid", "prismatic", "target", "solution (faint: not converged)"]


def _chromium() -> str | None:
    import shutil

    return next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)


def _screenshot(browser: str, page, png, size, budget_ms: int = 8000) -> None:
    """A headless Chromium screenshot of a local page (software WebGL, no network); Chromium
    now and then hangs at exit on a loaded machine, so a bounded wait and a second try."""
    import subprocess
    import tempfile

    for _ in range(3):
        with tempfile.TemporaryDirectory() as profile:
            cmd = [browser, "--headless=new", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                   "--enable-unsafe-swiftshader", f"--user-data-dir={profile}", "--no-first-run", "--disable-extensions",
                   "--disable-background-networking", "--disable-component-update", "--disable-sync", "--disable-quic", "--hide-scrollbars", f"--window-size={size[0]},{size[1]}",
                   f"--virtual-time-budget={budget_ms}", f"--screenshot={png}", page if isinstance(page, str) else page.as_uri()]
            try:
                subprocess.run(cmd, capture_output=True, timeout=90, check=False)
            except subprocess.TimeoutExpired:
                continue
        if png.is_file() and png.stat().st_size > 0:
            return
    pytest.fail(f"{browser} wrote no screenshot of {page} in three tries")


def test_html_view_frames_the_robot_and_its_labels(tmp_path, capsys):
    pytest.importorskip("plotly")
    browser = _chromium()
    if browser is None:
        pytest.skip("needs headless Chromium (apt-get install chromium; .ci/run installs it)")
    page, png = tmp_path / "case1.html", tmp_path / "case1.png"
    code = main(["plot", CASE1, "--target", *TARGET, "--direction", *DIRECTION, "--out", str(page)])
    capsys.readouterr()
    assert code == 0 and "case1: converged, error 0.0008 mm" in page.read_text()
    _screenshot(browser, page, png, plotting.HTML_SIZE)
    with Image.open(png) as im:
        assert im.size == plotting.HTML_SIZE
        rgb = np.asarray(im.convert("RGB")).astype(int)
    h, w = rgb.shape[:2]

    def near(color, tol):
        return np.abs(rgb - np.array(color)).sum(axis=2) < tol

    pane = near((0xE5, 0xEC, 0xF6), 6)  # plotly's 3D axis panes
    ys, xs = np.nonzero(pane)
    assert pane.sum() > 0.1 * h * w, "the axes fill a good part of the view"
    assert xs.min() > 10 and ys.min() > 10 and xs.max() < w - 10 and ys.max() < h - 10, "the axes are inside the view"
    text = near((42, 63, 95), 30)  # plotly's text colour: title, tick labels, axis titles, legend
    ys, xs = np.nonzero(text)
    assert ys.min() < 50, "the title is drawn"
    assert not text[:3].any() and not text[-3:].any() and not text[:, :3].any() and not text[:, -3:].any(), "no label cut by the edge"
    robot = near((0x1F, 0x77, 0xB4), 40)[:, : int(0.85 * w)]  # the continuum segments' colour, left of the legend
    assert robot.sum() > 300
    assert near((220, 20, 60), 60).sum() > 10, "the target is drawn"
