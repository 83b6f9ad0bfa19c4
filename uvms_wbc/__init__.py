"""uvms_wbc: whole-body strict-priority vision/force control of underwater vehicle-manipulator systems.

    import uvms_wbc
    robot = uvms_wbc.load_uvms()       # the paper's vehicle and 6-DOF arm, hydrodynamics included
"""

from __future__ import annotations

__version__ = "0.1.0"

from uvms_wbc import exceptions, vision
from uvms_wbc.contact import ContactPlane
from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.force_sensor import ForceSensor
from uvms_wbc.model import UVMS, Bounds, ThrusterSet, UVMSParameters, load_parameters, load_uvms
from uvms_wbc.scene import Observation, Scene
from uvms_wbc.solvers import (
    HierarchicalSolver,
    Level,
    SolverError,
    SolveResult,
    TransitionStack,
    WeightedSolver,
    solve_hierarchy,
    solve_insert,
    solve_remove,
    solve_swap,
    solve_weighted,
)

__all__ = [
    "UVMS", "Bounds", "ContactPlane", "ForceSensor", "HierarchicalSolver", "Level", "Observation", "Scene",
    "SolveResult", "SolverError", "ThrusterSet", "TransitionStack", "UVMSParameters", "UvmsWbcError",
    "WeightedSolver", "__version__", "exceptions", "load_parameters", "load_uvms", "solve_hierarchy",
    "solve_insert", "solve_remove", "solve_swap", "solve_weighted", "vision",
]
