"""uvms_wbc: whole-body strict-priority vision/force control of underwater vehicle-manipulator systems.

    import uvms_wbc
    robot = uvms_wbc.load_uvms()       # the paper's vehicle and 6-DOF arm, hydrodynamics included
    result = uvms_wbc.Simulation(uvms_wbc.load_scenario("transition"), controller="hwbc").run()
    result.arrays["t"], result.arrays["zeta_ref"]
"""

from __future__ import annotations

# First: a clear error if this folder has no compiled core (a source checkout found before the install).
import uvms_wbc._installation  # noqa: F401
from uvms_wbc import exceptions, vision
from uvms_wbc._version import __version__
from uvms_wbc.contact import ContactPlane
from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.force_sensor import ForceSensor
from uvms_wbc.model import UVMS, Bounds, ThrusterSet, UVMSParameters, load_parameters, load_uvms
from uvms_wbc.observation import KinematicObservation, VisionForceObservation
from uvms_wbc.scene import Scene
from uvms_wbc.sim.scenario import Scenario, load_scenario, parse_scenario
from uvms_wbc.sim.simulator import RunResult, Simulation, SimulationError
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
from uvms_wbc.tasks import TASK_TYPES, Task, register_task

__all__ = [
    "TASK_TYPES", "UVMS", "Bounds", "ContactPlane", "ForceSensor", "HierarchicalSolver", "KinematicObservation",
    "Level", "RunResult", "Scenario", "Scene", "Simulation", "SimulationError", "SolveResult",
    "SolverError", "Task", "ThrusterSet", "TransitionStack", "UVMSParameters", "UvmsWbcError",
    "VisionForceObservation", "WeightedSolver", "__version__", "exceptions", "load_parameters", "load_scenario",
    "load_uvms", "parse_scenario", "register_task", "solve_hierarchy", "solve_insert", "solve_remove", "solve_swap",
    "solve_weighted", "vision",
]
