"""The compiled core's numerical pieces, tested one by one against independent numpy
computations, and every flat layout round-tripped between Python and the kernels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

import fabrikc
from fabrikc._compiled import arrays_of
from fabrikc._core import chain, constraints, layout, lsq, strategy
from fabrikc._core.layout import Fault, Info, KernelInfo, Param
from tests.reference import numpy_damped_step

# --- shims: the internal kernels have no CPython wrapper -------------------------------------


@njit
def _clamp_cone(u, c, alpha):
    return constraints.clamp_cone((u[0], u[1], u[2]), (c[0], c[1], c[2]), math.cos(alpha), math.sin(alpha))


@njit
def _clamp_two(u, a, b, lim):
    return constraints.clamp_two_cones((u[0], u[1], u[2]), (a[0], a[1], a[2]), (b[0], b[1], b[2]), lim, 0, 1)


@njit
def _damped_step(jac, e, rows, lam_rel, dx, work):
    return lsq.damped_step(jac, e, rows, jac.shape[1], lam_rel, dx, work)


@njit
def _broyden(jac, x, xt, e, e2, rows):
    lsq.broyden_update(jac, x, xt, e, e2, rows)


@njit
def _seed(restart, lim, ch):
    strategy.seed_start(restart, lim, ch)


@njit
def _read_blob(blob):
    return layout.read_blob(blob)


@njit
def _write_snapshot(trace, row, ch):
    layout.write_snapshot(trace, row, ch)


@njit
def _read_snapshot(trace, row, m):
    J, D, l, L, S = layout.read_snapshot(trace, row, m)
    return J.copy(), D.copy(), l.copy(), L.copy(), S.copy()


@njit
def _write_info(info, kinfo, unreachable):
    layout.write_info(info, kinfo, unreachable)


@njit
def _read_params(params):
    return layout.read_params(params)


@njit
def _read_clear_params(params):
    return layout.read_clear_params(params)


def _limits(bmax, lmin=(), lmax=(), gmin=(0.0,), gmax=(0.0,)):
    bmax = np.asarray(bmax, dtype=float)
    m = bmax.shape[0]
    lmin = np.asarray(lmin or [1.0] * m, dtype=float)
    lmax = np.asarray(lmax or [1.0] * m, dtype=float)
    gmin = np.asarray(gmin if len(gmin) == m + 1 else [0.0] * (m + 1), dtype=float)
    gmax = np.asarray(gmax if len(gmax) == m + 1 else [0.0] * (m + 1), dtype=float)
    return constraints.Limits(bmax, np.cos(bmax), np.sin(bmax), lmin, lmax, gmin, gmax, bmax.copy())


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _angle(a, b):
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b)))


def _sphere(count=40000):
    """Fibonacci points on the unit sphere (spacing about 0.018 rad)."""
    i = np.arange(count) + 0.5
    phi = np.arccos(1 - 2 * i / count)
    theta = np.pi * (1 + 5**0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)


_SPHERE = _sphere()
vectors = st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: np.linalg.norm(v) > 0.1)


# --- the cone clamps --------------------------------------------------------------------------


@given(u=vectors, c=vectors, alpha=st.floats(0.05, 3.0))
@settings(max_examples=300, deadline=None)
def test_clamp_cone_is_the_nearest_direction_inside_the_cone(u, c, alpha):
    u, c = _unit(u), _unit(c)
    v = np.array(_clamp_cone(u, c, alpha))
    assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-12)
    assert _angle(v, c) <= alpha + 1e-9  # inside the cone
    if _angle(u, c) <= alpha:
        np.testing.assert_allclose(v, u, atol=1e-15)  # already inside: unchanged
    else:
        # nearest: the closest point on the boundary, in the plane of u and c
        assert _angle(v, c) == pytest.approx(alpha, abs=1e-9)
        assert _angle(u, v) == pytest.approx(_angle(u, c) - alpha, abs=1e-9)


def test_clamp_cone_of_the_opposite_direction_lands_on_the_cone():
    c = np.array([0.0, 0.0, 1.0])
    v = np.array(_clamp_cone(-c, c, 0.5))
    assert _angle(v, c) == pytest.approx(0.5, abs=1e-12)


@given(u=vectors, a=vectors, b=vectors, alpha=st.floats(0.2, 1.6), beta=st.floats(0.2, 1.6))
@settings(max_examples=200, deadline=None)
def test_clamp_two_cones_is_inside_both_and_nearest(u, a, b, alpha, beta):
    u, a, b = _unit(u), _unit(a), _unit(b)
    v = np.array(_clamp_two(u, a, b, _limits([alpha, beta])))
    assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-9)
    inside = (_SPHERE @ a >= math.cos(alpha)) & (_SPHERE @ b >= math.cos(beta))
    if _angle(a, b) >= alpha + beta - 1e-6:
        # the cones do not meet: the first wins, leaning towards b by alpha
        assert _angle(v, a) <= alpha + 1e-9
        return
    assert _angle(v, a) <= alpha + 1e-9 and _angle(v, b) <= beta + 1e-9
    if inside.sum() > 20:  # against a brute-force search over the intersection
        best = float(np.arccos(np.clip(_SPHERE[inside] @ u, -1, 1)).min())
        assert _angle(u, v) <= best + 0.03  # the sampling's own spacing


# --- least squares ------------------------------------------------------------------------------


@pytest.mark.parametrize("rows, nx", [(3, 5), (4, 4), (6, 4), (3, 2), (1, 3)])
@pytest.mark.parametrize("lam_rel", [1e-12, 1e-4, 0.1, 10.0])
def test_damped_step_matches_numpy(rows, nx, lam_rel):
    rng = np.random.default_rng(rows * 10 + nx)
    jac = rng.normal(size=(rows, nx))
    e = rng.normal(size=rows)
    dx = np.empty(nx)
    work = np.empty((max(rows, nx), max(rows, nx) + 1))
    assert _damped_step(jac, e, rows, lam_rel, dx, work)
    expected = numpy_damped_step(jac, e, lam_rel)
    np.testing.assert_allclose(dx, expected, rtol=1e-9, atol=1e-12)


def test_damped_step_of_a_zero_or_broken_jacobian():
    # a zero Jacobian: the tiny floor of the damping keeps the system solvable, and the step is zero
    dx = np.empty(4)
    assert _damped_step(np.zeros((3, 4)), np.ones(3), 3, 0.0, dx, np.empty((4, 5)))
    np.testing.assert_array_equal(dx, 0.0)
    # a NaN in it: the pivot test refuses the system rather than return a NaN step
    jac = np.ones((3, 4))
    jac[1, 2] = np.nan
    assert not _damped_step(jac, np.ones(3), 3, 1e-4, np.empty(4), np.empty((4, 5)))


@given(seed=st.integers(0, 2**32 - 1), rows=st.integers(1, 6), nx=st.integers(1, 8))
@settings(max_examples=200, deadline=None)
def test_broyden_update_meets_the_secant_condition(seed, rows, nx):
    rng = np.random.default_rng(seed)
    jac = rng.normal(size=(rows, nx))
    x, xt = rng.normal(size=nx), rng.normal(size=nx)
    e, e2 = rng.normal(size=rows), rng.normal(size=rows)
    before = jac.copy()
    _broyden(jac, x, xt, e, e2, rows)
    np.testing.assert_allclose(jac @ (xt - x), e2 - e, rtol=1e-9, atol=1e-9)
    # a rank-one change, along the step
    assert np.linalg.matrix_rank(jac - before, tol=1e-9) <= 1


# --- restart seeds ------------------------------------------------------------------------------


def _seeded(restart, lim, m):
    buf = np.zeros(5 * m + 1)
    rows = np.zeros((2 * m + 1, 3))
    ch = chain.Chain(buf[:m], buf[m : 2 * m], buf[2 * m : 3 * m], buf[4 * m : 5 * m + 1], buf[3 * m : 4 * m], rows[:m], rows[m:])
    _seed(restart, lim, ch)
    return ch


def test_restart_seeds_are_inside_the_limits_deterministic_and_spread():
    lim = _limits([1.5, 0.7, 2.0], [30.0, 40.0, 20.0], [30.0, 60.0, 50.0], [0.0, 5.0, 0.0, 0.0], [150.0, 5.0, 0.0, 10.0])
    seeds = [_seeded(r, lim, 3) for r in range(1, 401)]
    th = np.array([s.th for s in seeds])
    de = np.array([s.de for s in seeds])
    L = np.array([s.L for s in seeds])
    S = np.array([s.S for s in seeds])
    assert np.all((th >= 0) & (th <= lim.bmax)) and np.all((de >= -np.pi) & (de < np.pi))
    assert np.all((L >= lim.Lmin) & (L <= lim.Lmax)) and np.all((S >= lim.gmin) & (S <= lim.gmax))
    np.testing.assert_array_equal(_seeded(7, lim, 3).th, seeds[6].th)  # the same restart, the same start
    assert len({tuple(s.th) for s in seeds}) == 400  # every restart its own
    # θ = θ_max √u: over the restarts, the first segment's bends cover its disc evenly
    # (E[(θ/θ_max)²] = 1/2, δ uniform; the later segments' draws are less well spread, see
    # strategy.seed_start)
    assert np.mean((th[:, 0] / lim.bmax[0]) ** 2) == pytest.approx(0.5, abs=0.05)
    assert np.histogram(de[:, 0], bins=8, range=(-np.pi, np.pi))[0].min() >= 30


# --- the flat layouts, round-tripped ------------------------------------------------------------


def test_robot_blob_round_trip(case2):
    arrays = arrays_of(case2)
    base, table = _read_blob(arrays.blob)
    np.testing.assert_array_equal(base, arrays.base)
    np.testing.assert_array_equal(table, arrays.table)
    band = np.arange(6.0).reshape(3, 2)
    b2, t2, k2 = layout.unpack_blob(layout.pack_blob(base, table, band))
    np.testing.assert_array_equal(b2, base)
    np.testing.assert_array_equal(t2, table)
    np.testing.assert_array_equal(k2, band)
    assert layout.unpack_blob(arrays.blob)[2].shape == (0, 2)  # case 2 has no shell band
    assert table.shape == (5, layout.N_COLS)
    assert [layout.Kind(k) for k in table[:, layout.Col.KIND]] == [layout.Kind.PRISMATIC, layout.Kind.CONTINUUM, layout.Kind.RIGID, layout.Kind.CONTINUUM, layout.Kind.RIGID]
    np.testing.assert_allclose(table[1, layout.Col.BEND_LIMIT], math.radians(90.0))


@pytest.mark.parametrize("m", [0, 1, 3])
def test_trace_snapshot_round_trip(m):
    rng = np.random.default_rng(m)
    parts = (rng.normal(size=(m, 3)), rng.normal(size=(m + 1, 3)), rng.normal(size=m), rng.normal(size=m), rng.normal(size=m + 1))
    J, D, l, L, S = parts
    ch = chain.Chain(np.zeros(m), np.zeros(m), L, S, l, J, D)
    trace = np.zeros((2, layout.trace_width(m)))
    _write_snapshot(trace, 1, ch)
    for got, want in zip(layout.split_snapshot(trace[1], m), parts):
        np.testing.assert_array_equal(got, want)
    for got, want in zip(_read_snapshot(trace, 1, m), parts):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(layout.pack_snapshot(*parts), trace[1])
    assert not trace[0].any()


def test_info_and_output_round_trip():
    out = np.zeros(layout.output_size(2, history=4))
    info, cfg, hist = layout.split_output(out, 2)
    _write_info(info, KernelInfo(17, 2, 9, 5, 3, 0), 2)
    assert (out[Info.ITER], out[Info.RESTARTS], out[Info.POLISH], out[Info.NHIST], out[Info.NTRACE], out[Info.UNREACHABLE]) == (17, 2, 9, 5, 3, 2)
    cfg[1, 2] = 3.5
    hist[3] = 1.25
    assert layout.output_configuration(out, 2)[1, 2] == 3.5 and layout.output_history(out, 2)[3] == 1.25
    assert out.shape == (layout.N_INFO + 6 + 4,) and layout.N_INFO == max(Info) + 3  # TIP_X: the last, three values


def test_params_round_trip():
    params = layout.pack_params(layout.TargetKind.POSE, 2e-3, 77, layout.MethodCode.DLS, False)
    assert params.shape == (layout.N_PARAMS,) and params[Param.SWITCH] == layout.SWITCH_FRACTION
    kind, default, opts = _read_params(params)
    assert kind == layout.TargetKind.POSE and default is False
    assert _read_params(layout.pack_params(True, 2e-3, 77, layout.MethodCode.DLS, False))[0] == layout.TargetKind.DIRECTION
    assert (opts.tol, opts.max_iter, opts.method, opts.switch) == (2e-3, 77, layout.MethodCode.DLS, layout.SWITCH_FRACTION)


def test_clear_params_round_trip():
    params = layout.pack_clear_params(layout.TargetKind.DIRECTION, 0.25, 0.125, 1e-5, 60)
    assert params.shape == (layout.N_CLEAR_PARAMS,)
    assert _read_clear_params(params) == (layout.TargetKind.DIRECTION, 0.25, 0.125, 1e-5, 60)


def test_every_fault_has_its_message():
    assert set(layout.FAULT_MESSAGES) == set(Fault) - {Fault.NONE}
    assert len({int(f) for f in Fault}) == len(Fault) and all(int(f) <= 0 for f in Fault)
    msg = layout.fault_message(Fault.DIRECTION_ZERO, [1.0, 2.0, 3.0], [0.0, 0.0, 0.0])
    assert msg == "target direction must be non-zero, got [0.0, 0.0, 0.0]"


def test_methods_match_the_kernels_codes():
    assert tuple(fabrikc.Method.__args__) == fabrikc._options.METHODS
    assert {m.upper() for m in fabrikc._options.METHODS} == {c.name for c in layout.MethodCode}
