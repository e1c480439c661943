from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import fabrikc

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
