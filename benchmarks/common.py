"""What every suite shares: the robots, the target sets, the machine record, the check."""

from __future__ import annotations

import os
import platform
import time
import typing
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import fabrikc
from fabrikc import Robot, Segment

from _reference import verified  # noqa: F401  (re-exported for the suites)

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
DATA = Path(__file__).resolve().parent / "data"
METHODS: tuple[str, ...] = typing.get_args(fabrikc.Method)


def five_segment_arm() -> Robot:
    return Robot(tuple(Segment.continuum(L, 90.0) for L in (60.0, 50.0, 40.0, 30.0, 20.0)), name="five-segment")


def robots() -> dict[str, Robot]:
    """The random-target robots: the paper's two cases and a five-segment arm."""
    return {
        "case1": fabrikc.load_robot(EXAMPLES / "case1.toml"),
        "case2": fabrikc.load_robot(EXAMPLES / "case2.toml"),
        "five-segment": five_segment_arm(),
    }


def random_family_robot(rng: np.random.Generator) -> Robot:
    """The random-topology family: 2–4 continuum segments (20–60 mm, limits 45–120°),
    rigid links (5–25 mm) after some, and half of them on a prismatic feed (0–50..150 mm)."""
    segs = []
    for _ in range(int(rng.integers(2, 5))):
        segs.append(Segment.continuum(float(rng.uniform(20, 60)), float(rng.uniform(45, 120))))
        if rng.random() < 0.3:
            segs.append(Segment.rigid(float(rng.uniform(5, 25))))
    if rng.random() < 0.5:
        segs.insert(0, Segment.prismatic(0.0, float(rng.uniform(50, 150))))
    return Robot(tuple(segs), name="random")


@dataclass(frozen=True)
class Machine:
    cpu: str
    cores: int | None
    numba_threads: int
    platform: str
    python: str
    numpy: str
    numba: str
    scipy: str | None
    fabrikc: str
    date: str


def machine() -> Machine:
    import numba

    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import scipy

        scipy_version: str | None = scipy.__version__
    except ImportError:
        scipy_version = None
    return Machine(cpu, os.cpu_count(), numba.config.NUMBA_NUM_THREADS, platform.platform(), platform.python_version(),
                   np.__version__, numba.__version__, scipy_version, fabrikc.__version__, time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))


def solve_call(robot: Robot, positions: np.ndarray, directions: np.ndarray | None, method: str, **options: typing.Any):
    """A harness call factory: one ``fabrikc.solve`` per target index."""
    def make(i: int):
        return fabrikc.solve, (robot, positions[i], None if directions is None else directions[i]), {"method": method, **options}
    return make
