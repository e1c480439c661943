"""fabrikc: inverse kinematics of continuum robots with the FABRIKc algorithm.

Public API::

    robot = fabrikc.load_robot("examples/case1.toml")
    result = fabrikc.solve(robot, [30.0, 20.0, 90.0], [0.3, 0.2, 0.9])
    fabrikc.forward(robot, result.configuration).tip_position
"""

from ._batch import BatchResult, solve_batch
from ._errors import FabrikcError, InputError, RobotError, UnreachableTarget
from ._io import load_configuration, load_robot, robot_from_dict
from ._model import DEFAULT_MAX_BEND_DEG, Configuration, Robot, Segment, SegmentType
from ._sampling import random_configuration, random_targets
from ._trace import ChainSnapshot, Trace, trace
from ._solver import (
    DEFAULT_MAX_ITER,
    DEFAULT_TOL,
    DIRECTION_TOL,
    ForwardResult,
    Method,
    SolveResult,
    forward,
    solve,
)

__version__ = "0.1.0"

__all__ = [
    "ChainSnapshot",
    "Trace",
    "trace",
    "BatchResult",
    "Configuration",
    "DEFAULT_MAX_BEND_DEG",
    "DEFAULT_MAX_ITER",
    "DEFAULT_TOL",
    "DIRECTION_TOL",
    "FabrikcError",
    "ForwardResult",
    "InputError",
    "Method",
    "Robot",
    "RobotError",
    "Segment",
    "SegmentType",
    "SolveResult",
    "UnreachableTarget",
    "forward",
    "load_configuration",
    "load_robot",
    "robot_from_dict",
    "random_configuration",
    "random_targets",
    "solve",
    "solve_batch",
    "__version__",
]
