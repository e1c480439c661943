"""Clearing a colliding solution off the obstacles (``_core.clearing``, issue 14).

What a clearing returns is checked by the independent forward kinematics of
benchmarks/_reference and by a clearance certified here from dense backbone samples (the
distance to a sphere changes at most as fast as the arc length), never by its own word."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import fabrikc
from benchmarks._reference import backbone_points, rotation_angles, tip_frames
from fabrikc import Segment
from fabrikc._batch import target_rows
from fabrikc._compiled import arrays_of
from fabrikc._core.clearing import clear_configuration
from fabrikc._core.layout import DIRECTION_TOL, TargetKind, pack_clear_params
from tests import kernels
from tests.reference import numpy_damped_step
from tests.test_obstacles import CRSOLVER

_K = 4001  # backbone samples per segment


def certified_clearance(robot, rows, spheres):
    """A lower bound on the body's clearance: the sampled least distance less half a sample
    spacing (1-Lipschitz along the backbone)."""
    best = np.inf
    for i, seg in enumerate(robot.segments):
        points = backbone_points(robot, rows, i, _K)
        gap = np.linalg.norm(points[:, None, :] - spheres[None, :, :3], axis=2) - spheres[None, :, 3]
        best = min(best, float(gap.min()) - seg.radius - 0.5 * rows[i, 2] / (_K - 1))
    return best


def _robot(extensible):
    length = (24.0, 36.0) if extensible else 30.0
    return fabrikc.Robot(tuple(Segment.continuum(length, 120.0, radius=1.0) for _ in range(4)))


def _case(seed, extensible=False, depth=0.6):
    """A robot, a target pose it reaches, a solution of it (obstacle-blind) and a sphere of
    radius 3 that one of its inner segments' body enters by ``depth``."""
    rng = np.random.default_rng(seed)
    robot = _robot(extensible)
    goal = fabrikc.random_configuration(robot, rng).as_array()
    p, R = tip_frames(robot, goal[None])
    solved = fabrikc.solve(robot, p[0], R[0][:, 2], tol=1e-6)
    rows = solved.configuration.as_array()
    i = int(rng.integers(0, 3))
    point = backbone_points(robot, rows, i, 5)[int(rng.integers(1, 4))]
    away = rng.normal(size=3)
    sphere = np.array([[*(point + away / np.linalg.norm(away) * (3.0 + 1.0 - depth)), 3.0]])
    return robot, p[0], R[0], rows, sphere, solved.converged


def _clear(robot, rows, target, kind, sphere, margin=0.0, steps=60):
    arrays = arrays_of(robot)
    out = np.empty_like(rows)
    params = pack_clear_params(kind, margin + 1e-3 * robot.reach, margin, 1e-6, steps)
    return int(clear_configuration(arrays.blob, rows, target, params, sphere, arrays.body, out)), out


def _met(robot, out, p, R, kind):
    tip, F = tip_frames(robot, out[None])
    ok = np.linalg.norm(tip[0] - p) <= 1e-6
    if kind != TargetKind.POSITION:
        ok &= np.arctan2(np.linalg.norm(np.cross(F[0][:, 2], R[:, 2])), F[0][:, 2] @ R[:, 2]) <= DIRECTION_TOL
    if kind == TargetKind.POSE:
        ok &= rotation_angles(F, R[None])[0] <= DIRECTION_TOL
    inside = all(0.0 <= out[i, 0] <= np.radians(seg.max_bend_deg) + 1e-12 and seg.length_min - 1e-12 <= out[i, 2] <= seg.length_max + 1e-12
                 for i, seg in enumerate(robot.segments))
    return bool(ok and inside)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), extensible=st.booleans(), with_direction=st.booleans(), margin=st.floats(0.0, 0.5))
def test_a_clearing_that_says_it_is_clear_is_clear_and_on_target(seed, extensible, with_direction, margin):
    robot, p, R, rows, sphere, converged = _case(seed, extensible)
    if not converged:
        return
    kind = TargetKind.DIRECTION if with_direction else TargetKind.POSITION
    given_rows = rows.copy()
    steps, out = _clear(robot, rows, target_rows(p[None], R[None][:, :, 2] if with_direction else None)[0], kind, sphere, margin)
    np.testing.assert_array_equal(rows, given_rows)  # the caller's configuration is not written to
    if steps >= 0:
        assert _met(robot, out, p, R if with_direction else None, kind)
        assert certified_clearance(robot, out, sphere) >= margin
    assert np.isfinite(out).all()


def test_a_redundant_robot_is_cleared_along_its_self_motion():
    cleared = 0
    for seed in range(12):
        robot, p, R, rows, sphere, converged = _case(seed)
        assert converged and certified_clearance(robot, rows, sphere) < 0.0  # the solution collides
        steps, out = _clear(robot, rows, target_rows(p[None], R[None][:, :, 2])[0], TargetKind.DIRECTION, sphere)
        if steps > 0:
            assert _met(robot, out, p, R, TargetKind.DIRECTION) and certified_clearance(robot, out, sphere) >= 0.0
            cleared += 1
    assert cleared >= 9  # two degrees of self-motion clear most single contacts


def test_a_full_pose_is_kept_while_clearing():
    robot, p, R, rows, sphere, _converged = _case(3)
    pose = fabrikc.solve(robot, p, orientation=R, tol=1e-6)
    assert pose.converged and certified_clearance(robot, pose.configuration.as_array(), sphere) < 0.5
    steps, out = _clear(robot, pose.configuration.as_array(), target_rows(p[None], None, R[None])[0], TargetKind.POSE, sphere, margin=0.5)
    assert steps > 0 and _met(robot, out, p, R, TargetKind.POSE)
    assert certified_clearance(robot, out, sphere) >= 0.5


def test_a_solution_already_clear_comes_back_unchanged():
    robot, p, R, rows, sphere, _converged = _case(5)
    far = sphere.copy()
    far[0, :3] += 1e3
    steps, out = _clear(robot, rows, target_rows(p[None], R[None][:, :, 2])[0], TargetKind.DIRECTION, far)
    assert steps == 0
    np.testing.assert_allclose(out[:, [0, 2]], rows[:, [0, 2]], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.exp(1j * out[:, 1]), np.exp(1j * rows[:, 1]), rtol=0, atol=1e-12)  # δ up to whole turns


def test_a_clearing_that_cannot_clear_says_so():
    robot, p, R, rows, sphere, _converged = _case(7)
    wall = np.array([[*p, 5.0]])  # around the target itself: no body reaches it clear
    steps, out = _clear(robot, rows, target_rows(p[None], R[None][:, :, 2])[0], TargetKind.DIRECTION, wall, steps=40)
    assert steps < 0 and np.isfinite(out).all()


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), cutoff=st.floats(0.0, 20.0))
def test_the_clearance_cutoff_passes_over_only_spheres_beyond_it(seed, cutoff):
    rng = np.random.default_rng(seed)
    robot = _robot(True)
    rows = fabrikc.random_configuration(robot, rng).as_array()
    spheres = np.column_stack([rng.uniform(-60, 60, (6, 2)), rng.uniform(0, 120, 6), rng.uniform(1, 10, 6)])
    arrays = arrays_of(robot)
    for i in range(len(robot.segments)):
        exact = kernels.segment_clearance(arrays.table, arrays.base, rows, i, 1.0, spheres, np.inf)
        cut = kernels.segment_clearance(arrays.table, arrays.base, rows, i, 1.0, spheres, cutoff)
        if exact[0] <= cutoff:
            assert cut == exact
        else:
            assert cut[0] >= exact[0]  # spheres passed over, never a nearer one invented
    far = spheres.copy()
    far[:, :3] += 1e4  # every sphere beyond any cutoff up to 1e3: all passed over
    assert kernels.segment_clearance(arrays.table, arrays.base, rows, 0, 1.0, far, min(cutoff, 1e3)) == (np.inf, 0.0, -1)
    assert kernels.segment_clearance(arrays.table, arrays.base, rows, 0, 1.0, far, np.inf)[2] >= 0  # without a cutoff, none is


@pytest.mark.perf_regression
def test_a_crsolver_pose_whose_seeds_all_collide_is_cleared():
    robot = fabrikc.load_robot(CRSOLVER / "robots" / "cr4.toml")
    scene = fabrikc.load_scene(CRSOLVER / "scenes" / "octahedron.toml")
    row = np.loadtxt(CRSOLVER / "cr4_octahedron.pose.csv", delimiter=",", skiprows=1)[19]
    r = fabrikc.solve(robot, row[:3], orientation=row[3:], obstacles=scene, tol=1e-5)
    assert r.converged and r.clearance.distance >= 0.0
    spheres = scene.spheres()[1]
    assert certified_clearance(robot, r.configuration.as_array(), spheres) >= 0.0
    again = fabrikc.solve(robot, row[:3], orientation=row[3:], initial=r.attempt.start, max_iter=r.attempt.max_iter, tol=1e-5)
    np.testing.assert_array_equal(again.configuration.as_array(), r.configuration.as_array())
    bank = robot._derived["seed_bank"][1]
    assert not (bank == r.attempt.start).all(axis=(1, 2)).any()  # the solution's start is a clearing's, not a seed
    assert r.iterations <= fabrikc.DEFAULT_MAX_ITER


def test_a_clearing_keeps_within_a_small_budget():
    robot = fabrikc.load_robot(CRSOLVER / "robots" / "cr4.toml")
    scene = fabrikc.load_scene(CRSOLVER / "scenes" / "octahedron.toml")
    for row in np.loadtxt(CRSOLVER / "cr4_octahedron.pose.csv", delimiter=",", skiprows=1)[15:25]:
        for budget in (30, 120):
            r = fabrikc.solve(robot, row[:3], orientation=row[3:], obstacles=scene, tol=1e-5, max_iter=budget)
            assert r.iterations <= budget


def _series(theta: float, first: int, shift: int, derivative: bool) -> float:
    """Σ_k (-1)^k θ^{2k} / (2k + shift)! from k = first (or its derivative over θ), 30 terms:
    the bend factors' reference, exact to rounding for θ ≤ π (no cancellation of closed forms)."""
    terms = []
    for k in range(first, first + 30):
        fact = float(math.factorial(2 * k + shift))
        if derivative:
            terms.append((-1) ** k * 2 * k * theta ** (2 * k - 2) / fact)
        else:
            terms.append((-1) ** k * theta ** (2 * k) / fact)
    return math.fsum(terms)


def _factors_reference(theta: float) -> tuple[float, ...]:
    """(F, G, H, F₁, G₁) of ``_core.jacobian``: (1 - cos θ)/θ², sin θ/θ, (θ - sin θ)/θ³ and
    F′/θ, G′/θ, from their power series."""
    return (_series(theta, 0, 2, False), _series(theta, 0, 1, False), _series(theta, 0, 3, False),
            _series(theta, 1, 2, True), _series(theta, 1, 1, True))


def test_the_bend_factors_are_exact_on_both_sides_of_their_series_branch():
    from fabrikc._core.jacobian import SERIES_BELOW

    for theta in (0.0, 5e-324, 1e-300, 1e-8, 1e-3, float(np.nextafter(SERIES_BELOW, 0.0)), SERIES_BELOW, 0.3, 1.0, 2.0, 3.0):
        got, want = kernels.bend_factors(theta), _factors_reference(theta)
        assert all(math.isfinite(v) for v in got)
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=0.0, err_msg=f"theta={theta}")
    assert kernels.bend_factors(0.0) == (0.5, 1.0, 1.0 / 6.0, -1.0 / 12.0, -1.0 / 3.0)


@st.composite
def _clearing_cases(draw):
    """A robot (a feed first or not; 1–3 continuum segments, fixed or extensible, some followed
    by a rigid one), a configuration strictly inside its limits (a bend 0 or 1e-9 among them),
    one sphere next to a backbone point, and a target of any kind near the tip."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    segs = [Segment.prismatic(5.0, 25.0, radius=0.5)] if draw(st.booleans()) else []
    for _ in range(draw(st.integers(1, 3))):
        segs.append(Segment.continuum((20.0, 35.0) if draw(st.booleans()) else 30.0, 120.0, radius=1.0))
        if draw(st.booleans()):
            segs.append(Segment.rigid(8.0, radius=1.0))
    robot = fabrikc.Robot(tuple(segs))
    rows = fabrikc.random_configuration(robot, rng).as_array()
    for i, seg in enumerate(robot.segments):
        rows[i, 0] *= rng.uniform(0.0, 0.95)
        rows[i, 2] = seg.length_min + (seg.length_max - seg.length_min) * rng.uniform(0.1, 0.9)
    curved = [i for i, seg in enumerate(robot.segments) if seg.type == "continuum"]
    straight = draw(st.sampled_from([None, 0.0, 1e-9]))
    if straight is not None:
        rows[curved[int(rng.integers(len(curved)))], 0] = straight
    i = int(rng.integers(len(segs)))
    point = backbone_points(robot, rows, i, 7)[int(rng.integers(1, 6))]
    away = rng.normal(size=3)
    sphere = np.array([[*(point + away / np.linalg.norm(away) * rng.uniform(2.0, 5.0)), 3.0]])
    kind = draw(st.sampled_from([TargetKind.POSITION, TargetKind.DIRECTION, TargetKind.POSE]))
    near = rows.copy()
    near[:, 0] *= 0.9
    p, R = tip_frames(robot, near[None])
    target = target_rows(p, R[:, :, 2] if kind == TargetKind.DIRECTION else None, R if kind == TargetKind.POSE else None)[0]
    return robot, rows, sphere, kind, target


def _variables(robot, rows, scale):
    """The clearing's variables of a configuration: bending vectors, lengths over the reach."""
    x = []
    for i, seg in enumerate(robot.segments):
        if seg.type == "continuum":
            x += [rows[i, 0] * math.cos(rows[i, 1]), rows[i, 0] * math.sin(rows[i, 1])]
        if seg.length_max > seg.length_min:
            x.append(rows[i, 2] / scale)
    return np.array(x)


def _configuration(robot, x, rows, scale):
    out, j = rows.copy(), 0
    for i, seg in enumerate(robot.segments):
        if seg.type == "continuum":
            out[i, 0], out[i, 1] = math.hypot(x[j], x[j + 1]), math.atan2(x[j + 1], x[j])
            j += 2
        if seg.length_max > seg.length_min:
            out[i, 2] = x[j] * scale
            j += 1
    return out


def _clearing_rows(robot, rows, target, kind, sphere, goal):
    arrays = arrays_of(robot)
    n_rows = {TargetKind.POSITION: 3, TargetKind.DIRECTION: 6, TargetKind.POSE: 9}[kind] + len(robot.segments)
    r, jac = np.empty(n_rows), np.empty((n_rows, 3 * len(robot.segments)))
    nx = kernels.clearing_rows(arrays.blob, rows, target, pack_clear_params(kind, goal, 0.0, 1e-6, 1), sphere, arrays.body, r, jac)
    return r, jac[:, :nx]


@settings(max_examples=60, deadline=None)
@given(case=_clearing_cases())
def test_the_clearings_jacobian_is_the_derivative_of_its_rows(case):
    """Against central differences of the rows (every variable, every row: the target's and
    the clearance rows through their nearest points), away from a row's switch on or off."""
    robot, rows, sphere, kind, target = case
    goal = 2.0
    r, jac = _clearing_rows(robot, rows, target, kind, sphere, goal)
    first = r.shape[0] - len(robot.segments)
    for shifted in (goal - 1e-3, goal + 1e-3):  # near a switch of a clearance row the difference quotient straddles it
        assume(np.array_equal(_clearing_rows(robot, rows, target, kind, sphere, shifted)[0][first:] > 0, r[first:] > 0))
    scale = sum(seg.length_max for seg in robot.segments)
    x, h = _variables(robot, rows, scale), 1e-6
    numeric = np.empty_like(jac)
    for j in range(x.shape[0]):
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        numeric[:, j] = (_clearing_rows(robot, _configuration(robot, up, rows, scale), target, kind, sphere, goal)[0]
                         - _clearing_rows(robot, _configuration(robot, down, rows, scale), target, kind, sphere, goal)[0]) / (2 * h)
    np.testing.assert_allclose(jac, numeric, rtol=0.0, atol=1e-5 * max(1.0, float(np.abs(numeric).max())))


@settings(max_examples=40, deadline=None)
@given(case=_clearing_cases(), mu=st.sampled_from([1e-6, 1e-3, 1.0]))
def test_a_clearing_step_is_the_damped_step_of_all_its_rows(case, mu):
    """The step leaves the rows of clear segments (zero, with zero Jacobian rows) out of its
    normal equations: against the damped least-squares step of every row, solved here by
    numpy, λ = mu·trace/min(rows, nx) as ``lsq.damped_step`` has it (inside the limits: no
    variable is held by the active set)."""
    robot, rows, sphere, kind, target = case
    goal = 2.0
    r, jac = _clearing_rows(robot, rows, target, kind, sphere, goal)
    arrays = arrays_of(robot)
    dx = np.empty(3 * len(robot.segments))
    nx, solved = kernels.clearing_step(arrays.blob, rows, target, pack_clear_params(kind, goal, 0.0, 1e-6, 1), sphere, arrays.body, mu, dx)
    assert solved
    want = numpy_damped_step(jac, r, mu)
    np.testing.assert_allclose(dx[:nx], want, rtol=1e-8, atol=1e-12 * max(1.0, float(np.abs(want).max())))
