"""uvms_wbc: whole-body strict-priority vision/force control of underwater vehicle-manipulator systems.

    import uvms_wbc
    robot = uvms_wbc.load_uvms()       # the paper's vehicle and 6-DOF arm, hydrodynamics included
    result = uvms_wbc.Simulation(uvms_wbc.load_scenario("transition"), controller="hwbc").run()
    result.arrays["t"], result.arrays["zeta_ref"]
    sim = uvms_wbc.Simulation.from_tasks(robot, tasks, stack, events, duration=5.0)   # a stack built in Python
"""

from __future__ import annotations

import os

# First: a clear error if this folder has no compiled core (a source checkout found before the install).
import uvms_wbc._installation  # noqa: F401
from uvms_wbc import exceptions, vision
from uvms_wbc._version import __version__
from uvms_wbc.contact import ContactPlane
from uvms_wbc.control.solve_once import solve_stack
from uvms_wbc.control.whole_body import WholeBodyController, WholeBodyOutput
from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.force_sensor import ForceSensor
from uvms_wbc.model import UVMS, Bounds, ThrusterSet, UVMSParameters, load_parameters, load_uvms
from uvms_wbc.observation import KinematicObservation, KinematicObserver, VisionForceObservation
from uvms_wbc.scene import Scene
from uvms_wbc.sim.scenario import Scenario, load_scenario, parse_scenario
from uvms_wbc.sim.simulator import RunResult, Simulation, SimulationError
from uvms_wbc.sim.task_scenario import Event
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
    "TASK_TYPES", "UVMS", "Bounds", "ContactPlane", "Event", "ForceSensor", "HierarchicalSolver",
    "KinematicObservation", "KinematicObserver", "Level", "RunResult", "Scenario", "Scene", "Simulation",
    "SimulationError", "SolveResult", "SolverError", "Task", "ThrusterSet", "TransitionStack", "UVMSParameters",
    "UvmsWbcError", "VisionForceObservation", "WeightedSolver", "WholeBodyController", "WholeBodyOutput",
    "__version__", "exceptions", "load_parameters", "load_scenario", "load_uvms", "parse_scenario",
    "register_task", "solve_hierarchy", "solve_insert", "solve_remove", "solve_stack", "solve_swap",
    "solve_weighted", "vision", "write_figures",
]


def write_figures(run_dir: str | os.PathLike, replay: bool = True) -> None:
    """The figures of a run folder (the PNGs of every stack and of the paper's tasks) and, with ``replay``, its
    offline ``replay.html``: what ``uvms-wbc run`` writes beside ``run.h5``. An output that cannot be written is
    reported on stderr; the others are still written. (matplotlib is imported here, not with the package.)"""
    from pathlib import Path

    from uvms_wbc.viz.outputs import run_outputs

    run_outputs(True, replay)(Path(run_dir))
