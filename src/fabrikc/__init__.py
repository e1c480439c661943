"""fabrikc: inverse kinematics of continuum robots with the FABRIKc algorithm.

Public API::

    robot = fabrikc.load_robot("examples/case1.toml")
    result = fabrikc.solve(robot, [30.0, 20.0, 90.0], [0.3, 0.2, 0.9])
    fabrikc.forward(robot, result.configuration).tip_position

The value types and the file readers are imported with the package; the solvers (and
numba with them) at their first use, so that ``import fabrikc`` stays quick.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._errors import FabrikcError, InputError, RobotError
from ._io import load_configuration, load_robot, robot_from_dict
from ._model import DEFAULT_MAX_BEND_DEG, Configuration, Robot, Segment, SegmentType
from ._scene import Box, Capsule, HalfSpace, Scene, Sphere, load_scene
from ._tendon import Routing, Tendons

if TYPE_CHECKING:
    from ._actuation import Actuation, TendonColumn, actuation, configuration_from_actuation, tendon_columns
    from ._batch import solve_batch
    from ._clearance import Clearance, clearance
    from ._path import PathResult, solve_path, step_sizes
    from ._workspace import WorkspaceMap, workspace
    from ._options import DEFAULT_MAX_ITER, DEFAULT_TOL, DIRECTION_TOL, Method
    from ._results import BatchResult, ForwardResult, SolveResult, UnreachableTarget
    from ._sampling import random_configuration, random_configurations, random_targets
    from ._solver import forward, solve
    from ._solve_all import DISTINCT_TOL, SolutionSet, solve_all
    from ._trace import ChainSnapshot, Trace, trace

__version__ = "0.1.0"

# name -> the module that defines it, imported at the first access (PEP 562).
_LAZY = {
    "actuation": "._actuation",
    "Actuation": "._actuation",
    "TendonColumn": "._actuation",
    "tendon_columns": "._actuation",
    "configuration_from_actuation": "._actuation",
    "clearance": "._clearance",
    "Clearance": "._clearance",
    "solve_path": "._path",
    "workspace": "._workspace",
    "WorkspaceMap": "._workspace",
    "PathResult": "._path",
    "step_sizes": "._path",
    "solve": "._solver",
    "solve_all": "._solve_all",
    "SolutionSet": "._solve_all",
    "DISTINCT_TOL": "._solve_all",
    "forward": "._solver",
    "solve_batch": "._batch",
    "trace": "._trace",
    "Trace": "._trace",
    "ChainSnapshot": "._trace",
    "random_configuration": "._sampling",
    "random_configurations": "._sampling",
    "random_targets": "._sampling",
    "SolveResult": "._results",
    "BatchResult": "._results",
    "ForwardResult": "._results",
    "UnreachableTarget": "._results",
    "Method": "._options",
    "DEFAULT_TOL": "._options",
    "DEFAULT_MAX_ITER": "._options",
    "DIRECTION_TOL": "._options",
}

__all__ = [
    "Box",
    "Capsule",
    "Clearance",
    "HalfSpace",
    "Scene",
    "Sphere",
    "clearance",
    "load_scene",
    "Actuation",
    "PathResult",
    "Routing",
    "TendonColumn",
    "Tendons",
    "actuation",
    "configuration_from_actuation",
    "solve_path",
    "step_sizes",
    "tendon_columns",
    "workspace",
    "WorkspaceMap",
    "BatchResult",
    "ChainSnapshot",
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
    "Trace",
    "UnreachableTarget",
    "forward",
    "load_configuration",
    "load_robot",
    "random_configuration",
    "random_configurations",
    "random_targets",
    "robot_from_dict",
    "solve",
    "solve_batch",
    "solve_all",
    "SolutionSet",
    "DISTINCT_TOL",
    "trace",
    "__version__",
]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'fabrikc' has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value  # the next access finds it without coming here
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
