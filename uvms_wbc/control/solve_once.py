"""One whole-body solve from a state, in one call: :func:`solve_stack` builds the robot's controller over the
tasks, observes ``(q, v)`` and returns zeta* with every level's report (the stack's counterpart of an IK
library's single ``solve_ik`` call)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

from uvms_wbc.control.modes import Mode
from uvms_wbc.control.whole_body import WholeBodyController, WholeBodyOutput
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.observation import KinematicObserver, VisionForceObservation
from uvms_wbc.tasks import Task

if TYPE_CHECKING:
    from uvms_wbc.model import UVMS


def solve_stack(
    robot: UVMS,
    q,
    v,
    tasks: Sequence[Task] | Mapping[str, Task],
    controller: str | Mode = "hwbc",
    t: float = 0.0,
    **options,
) -> WholeBodyOutput:
    """zeta* (nv,) [m/s, rad/s; vehicle in B, then joints] of ``robot`` at the state ``q`` (nq,), ``v`` (nv,) for
    the stack ``tasks``, highest priority first, solved once by ``controller`` (``hwbc``, ``owbc`` with the
    tasks' weights, or ``cwbc``, which with no transition running is ``hwbc``) at time ``t`` [s].

    The robot's velocity bounds and its actuation level apply as in a run
    (:meth:`WholeBodyController.for_robot`; ``options`` go to it). The result's ``diagnostics.levels`` holds
    one report per level (name, rows, residual norm, method, status), the actuation level first when there is
    one; ``levels`` the levels themselves. Kinematic tasks only: a task reading the camera or the force needs
    the paper's set-up, which a run builds (:class:`~uvms_wbc.sim.simulator.Simulation`)."""
    listed = list(tasks.values()) if isinstance(tasks, Mapping) else list(tasks)
    if not listed:
        raise ParameterError("solve_stack: give at least one task")
    for task in listed:
        if not isinstance(task, Task):
            raise ParameterError(f"solve_stack: expected tasks, got {type(task).__name__} {task!r}")
        if issubclass(task.observation, VisionForceObservation):
            raise ParameterError(
                f"solve_stack: task '{task.name}' reads the vision/force observation; run it in "
                "a Simulation, which builds the paper's set-up"
            )
    names = [task.name for task in listed]
    if len(set(names)) != len(names):
        raise ParameterError(f"solve_stack: two tasks share a name in {names}")
    wbc = WholeBodyController.for_robot(robot, listed, names, controller, **options)
    q = robot.check_configuration(q)
    v = robot.check_velocity(v)
    return wbc.step(float(t), KinematicObserver(robot).observe(q, v))
