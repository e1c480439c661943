from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

import fabrikc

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


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)
