from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

import fabrikc
import fabrikc._options

# Seeded randomness: hypothesis draws the same examples on every run (and in CI).
settings.register_profile("fabrikc", derandomize=True, database=None)
settings.load_profile("fabrikc")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="session")
def case1() -> fabrikc.Robot:
    return fabrikc.load_robot(EXAMPLES / "case1.toml")


@pytest.fixture(scope="session")
def case2() -> fabrikc.Robot:
    return fabrikc.load_robot(EXAMPLES / "case2.toml")


@pytest.fixture(scope="session")
def five_segment() -> fabrikc.Robot:
    """The bench's five-segment arm (benchmarks/common.py): 60, 50, 40, 30, 20 mm, 90° each."""
    return fabrikc.Robot(tuple(fabrikc.Segment.continuum(length, 90.0) for length in (60.0, 50.0, 40.0, 30.0, 20.0)), name="five-segment")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)


@pytest.fixture(scope="session", autouse=True)
def _compiled_kernels():
    """Compile (or load) every entry kernel once, up front: a test that reads stderr then
    sees no one-time "compiling" notice, and no test's duration includes the compilation."""
    robot = fabrikc.load_robot(EXAMPLES / "case1.toml")
    for method in fabrikc._options.METHODS:
        fabrikc.solve(robot, [0.0, 0.0, 100.0], [0.0, 0.0, 1.0], method=method, max_iter=5)
    fabrikc.solve_batch(robot, np.array([[0.0, 0.0, 100.0]]), max_iter=5)
    fabrikc.trace(robot, [0.0, 0.0, 100.0], max_iter=5).configurations()
