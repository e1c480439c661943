"""`fabrikc view` without a person: a real viser server on a free localhost port, driven over
its websocket as the browser drives it, and a headless Chromium screenshot (issue 17)."""

from __future__ import annotations

import math
import time
import urllib.request

import numpy as np
import pytest

import fabrikc

from .conftest import EXAMPLES

viser = pytest.importorskip("viser")
msgspec = pytest.importorskip("msgspec")

from fabrikc.plotting import backbone  # noqa: E402
from fabrikc.viewer import Viewer  # noqa: E402
from fabrikc.viewer._scene import wxyz_of, z_axis_of  # noqa: E402

from .test_plotting import _chromium, _screenshot  # noqa: E402


@pytest.fixture
def live(case1):
    view = Viewer(case1, port=0)
    yield view
    view.stop()


class Browser:
    """A websocket client speaking viser's protocol, as the page does."""

    def __init__(self, url: str) -> None:
        from websockets.sync.client import connect

        self.ws = connect(url.replace("http://", "ws://"), subprotocols=[f"viser-v{viser.__version__}"])
        self.send({"type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (3.0, 3.0, 3.0), "fov": 1.0, "near": 0.01,
                   "far": 100.0, "image_height": 900, "image_width": 1200, "look_at": (0.0, 0.0, 0.0), "up_direction": (0.0, 0.0, 1.0)})

    def send(self, message: dict) -> None:
        self.ws.send(msgspec.msgpack.encode(message))

    def drag(self, name: str, position, wxyz) -> None:
        self.send({"type": "TransformControlsUpdateMessage", "name": name, "wxyz": tuple(map(float, wxyz)),
                   "position": tuple(map(float, position)), "owner": ""})

    def close(self) -> None:
        self.ws.close()


def _wait(condition, seconds=10.0):
    t0 = time.perf_counter()
    while not condition():
        if time.perf_counter() - t0 > seconds:
            raise AssertionError("the viewer did not answer in time")
        time.sleep(0.01)


def test_the_page_is_served(live):
    with urllib.request.urlopen(live.url + "/") as page:
        assert page.status == 200 and b"<html" in page.read().lower()


def test_dragging_the_target_solves_and_draws_the_solution(live, case1):
    browser = Browser(live.url)
    try:
        for seed in (1, 2):
            cfg = fabrikc.random_configuration(case1, np.random.default_rng(seed))
            tip = fabrikc.forward(case1, cfg).frames[-1]
            before = live.result
            browser.drag("/target", live.frame.to_scene(tip[:3, 3]), wxyz_of(tip[:3, :3]))
            _wait(lambda before=before: live.result is not before)
            # what is drawn is a solution of the dragged pose, checked by forward kinematics
            shown = live.configuration
            fk = fabrikc.forward(case1, shown)
            assert np.linalg.norm(fk.tip_position - tip[:3, 3]) <= 1e-3
            assert math.acos(min(1.0, float(fk.tip_direction @ tip[:3, 2]))) <= 1e-6
            assert np.array_equal(shown.as_array(), live.result.configuration.as_array())
            drawn = np.asarray(live.drawing.body.points, dtype=float)
            want = np.concatenate([np.stack([q[:-1], q[1:]], 1) for _, q in backbone(case1, shown)])
            assert np.abs(drawn - live.frame.to_scene(want)).max() < 1e-6  # float32 in the scene
            assert live.status.content.startswith("**converged**")
            # the sliders show the solution
            theta = [s.value for i, name, s in live.sliders if name == "theta"]
            assert np.allclose(theta, np.degrees(shown.theta), atol=1e-6)
    finally:
        browser.close()


def test_an_unreachable_target_says_why(live, case1):
    browser = Browser(live.url)
    try:
        browser.drag("/target", live.frame.to_scene([0.0, 0.0, 5 * case1.reach]), (1.0, 0.0, 0.0, 0.0))
        _wait(lambda: "beyond reach" in live.status.content)
    finally:
        browser.close()


def test_forward_kinematics_mode_follows_the_sliders(live, case1):
    live.mode.value = "FK: sliders"
    theta = [s for i, name, s in live.sliders if name == "theta"]
    theta[1].value = 45.0
    cfg = live.configuration
    assert cfg.theta[1] == pytest.approx(math.radians(45.0))
    tip = fabrikc.forward(case1, cfg)
    assert np.allclose(live.frame.to_world(live.gizmo.position), tip.tip_position, atol=1e-9)
    assert np.allclose(z_axis_of(live.gizmo.wxyz), tip.tip_direction, atol=1e-9)


def _shade_of(rgb: np.ndarray, colour: tuple[int, int, int]) -> np.ndarray:
    """How far each pixel has faded in from white towards ``colour`` (0 white, 1 the colour;
    0 for any other hue): viser fades a new object in, and the screenshot may catch it halfway."""
    towards = np.array(colour, dtype=float) - 255.0
    off = rgb - 255.0
    shade = off @ towards / (towards @ towards)
    residual = np.linalg.norm(off - shade[..., None] * towards, axis=-1)
    return np.where(residual < 8.0, shade, 0.0)


def test_a_screenshot_shows_the_robot(live, tmp_path):
    browser = _chromium()
    if browser is None:
        pytest.skip("needs headless Chromium (apt-get install chromium; .ci/run installs it)")
    from PIL import Image

    # The page draws the scene once its websocket has brought it; on a loaded machine that can
    # outlast Chromium's virtual-time budget (the canvas is then blank), so
    # longer budgets are tried before the robot is declared missing.
    for budget_ms in (8000, 20000, 45000):
        png = tmp_path / f"view-{budget_ms}.png"
        _screenshot(browser, live.url + "/", png, (1200, 900), budget_ms)
        rgb = np.asarray(Image.open(png).convert("RGB")).astype(float)[120:880, 120:850]  # the canvas, not the panels
        body = _shade_of(rgb, (130, 193, 212)) > 0.15
        ys, _xs = np.nonzero(body)
        if body.sum() > 400 and ys.max() - ys.min() > 60:
            return
    pytest.fail(f"the robot is not drawn: {int(body.sum())} robot-coloured pixels after a budget of {budget_ms} ms")


def _serve_and_interrupt(args):
    """Run ``fabrikc view ARGS`` in its own process, fetch the page at the URL its first line
    prints (status 200), stop it with Ctrl-C (exit 0); returns that first line."""
    import signal
    import subprocess
    import sys
    import tempfile

    def default_ctrl_c() -> None:
        # A shell starts a background job with SIGINT ignored, and a child inherits that (Python then
        # installs no KeyboardInterrupt): the server started here must hear Ctrl-C as a terminal's would.
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    # stderr to a file, not a pipe nobody reads while the server runs: a full pipe would block it
    with tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen([sys.executable, "-m", "fabrikc.cli", "view", *args], stdout=subprocess.PIPE, stderr=err, text=True,
                                preexec_fn=default_ctrl_c)

        def said() -> str:
            err.seek(0)
            return err.read()[-2000:]

        try:
            line = proc.stdout.readline()
            assert line.startswith("fabrikc view: http://127.0.0.1:"), said() if proc.poll() is not None else line
            with urllib.request.urlopen(line.split()[2] + "/") as page:
                assert page.status == 200
            proc.send_signal(signal.SIGINT)
            try:
                code = proc.wait(timeout=60)  # about 2 s
            except subprocess.TimeoutExpired:
                proc.kill()
                raise AssertionError(f"fabrikc view did not stop on Ctrl-C within 60 s; its stderr: {said()}") from None
            assert code == 0, said()
        finally:
            if proc.poll() is None:
                proc.kill()
    return line


def test_the_command_prints_its_url_and_serves_until_interrupted():
    line = _serve_and_interrupt([str(EXAMPLES / "case1.toml"), "--port", "0"])
    assert line.endswith(" (Ctrl-C stops)\n")


def test_a_path_is_played_back(case1):
    from .test_path import smooth_path

    _, P, Z = smooth_path(case1, 2, 20, np.random.default_rng(3))
    view = Viewer(case1, port=0, path=(P, Z))
    try:
        want = fabrikc.solve_path(case1, P, Z)
        assert np.array_equal(view.path.configurations, want.configurations) and view.path.converged.all()
        view.waypoint.value = 7  # the slider: waypoint 7 drawn, its solution in the sliders and the status
        _wait(lambda: view.status.content.startswith("**waypoint 7/20**"))
        assert np.array_equal(view.configuration.as_array(), want.configurations[6])
        assert np.allclose(view.frame.to_world(view.gizmo.position), P[6], atol=1e-9)
    finally:
        view.stop()


def test_a_path_among_obstacles_is_solved_among_them():
    root = EXAMPLES.parent / "benchmarks" / "data" / "crsolver"
    robot, scene = fabrikc.load_robot(root / "robots" / "cr3x.toml"), fabrikc.load_scene(root / "scenes" / "lattice.toml")
    rows = np.loadtxt(root / "cr3x_lattice.csv", delimiter=",", skiprows=1)[:4]
    view = Viewer(robot, port=0, scene=scene, path=(rows[:, :3], rows[:, 3:]))
    try:
        assert view.path.clearance is not None and (view.path.clearance[view.path.converged, 0] >= 0.0).all()
    finally:
        view.stop()


def test_the_command_takes_a_scene_a_path_and_a_host(tmp_path):
    root = EXAMPLES.parent / "benchmarks" / "data" / "crsolver"
    path = tmp_path / "path.csv"
    rows = np.loadtxt(root / "cr3x_random.csv", delimiter=",", skiprows=1)[:5]
    path.write_text("x,y,z,dx,dy,dz\n" + "\n".join(",".join(map(repr, r)) for r in rows.tolist()) + "\n")
    _serve_and_interrupt([str(root / "robots" / "cr3x.toml"), "--port", "0", "--host", "127.0.0.1",
                          "--scene", str(root / "scenes" / "random.toml"), "--margin", "0.01", "--path", str(path)])


def test_a_scene_is_drawn_and_kept_clear():
    root = EXAMPLES.parent / "benchmarks" / "data" / "crsolver"
    robot = fabrikc.load_robot(root / "robots" / "cr3x.toml")
    scene = fabrikc.load_scene(root / "scenes" / "octahedron.toml")
    target = np.loadtxt(root / "cr3x_octahedron.csv", delimiter=",", skiprows=1)[0]
    live = Viewer(robot, port=0, scene=scene)
    try:
        assert len(live.obstacles.handles) == len(scene.obstacles)
        assert live.least.distance < 0  # the start pose passes through a sphere

        def hit():  # which obstacles are drawn in the collision colour
            return [parts[0].color == (215, 40, 40) for parts in live.obstacles.handles]

        def colliding():
            return [fabrikc.clearance(robot, live.configuration, [ob]).distance < 0 for ob in scene.obstacles]

        assert hit() == colliding() and any(hit())
        live.gizmo.position = tuple(live.frame.to_scene(target[:3]))
        live.gizmo.wxyz = tuple(wxyz_of(_rotation_with_z(target[3:])))
        result = live.solve_at_gizmo()
        assert result.converged and result.clearance.distance >= 0.0
        assert live.least == fabrikc.clearance(robot, live.configuration, scene)
        assert "clearance" in live.status.content and not any(hit())
        marker = live.frame.to_world(live.obstacles.marker.position)
        dist = min(ob.distance(marker[None])[0] for ob in scene.obstacles) - 0.1
        assert dist == pytest.approx(live.least.distance, abs=1e-6)  # the mark is at the point of least clearance
        # drag the sphere nearest the body onto the tip: the view solves again, clear of it where it now is
        j = live.least.obstacle
        tip = fabrikc.forward(robot, live.configuration).tip_position
        live.obstacles.controls[j].position = tuple(live.frame.to_scene(tip + [0.0, 0.0, 0.6]))
        live.move_obstacles()
        moved = live.scene.obstacles[j]
        assert np.allclose(moved.center, tip + [0.0, 0.0, 0.6]) and live.scene.obstacles[j - 1] is scene.obstacles[j - 1]
        assert live.least == fabrikc.clearance(robot, live.configuration, live.scene)
        assert (live.result.clearance.distance >= 0.0) == live.result.converged
    finally:
        live.stop()


def _rotation_with_z(z):
    z = np.asarray(z, dtype=float) / np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])
