"""The compiled plant's objects (:mod:`uvms_wbc._sim`) built from a :class:`~uvms_wbc.model.UVMS`.

The Pinocchio models cross once, as Pinocchio's string serialization (``Model.saveToString``): the rigid-body
model and its displaced-water copy (buoyancy); the hydrodynamic elements as arrays.
"""

from __future__ import annotations

import numpy as np

from uvms_wbc import _sim
from uvms_wbc.model import hydrodynamics as hydro
from uvms_wbc.model.robot import UVMS


def compiled_dynamics(robot: UVMS, friction: bool | None = None) -> _sim.Dynamics:
    """``robot``'s ``(M, n)`` in C++ (``friction``: the joint friction in ``n``, default the robot's setting). Its
    friction vector is :func:`joint_friction`: what the compiled plant takes implicitly and the controller feeds
    forward."""
    el = robot.hydro
    water = hydro.displaced_water_model(robot.model, el, robot.params.water_density)
    on = robot.friction_enabled if friction is None else bool(friction)
    return _sim.Dynamics(robot.model.saveToString(), water.saveToString(), np.asarray(el.joint, np.int64),
                         np.ascontiguousarray(el.action_stack()), np.ascontiguousarray(el.added_mass, float),
                         np.ascontiguousarray(el.linear_damping, float),
                         np.ascontiguousarray(el.quadratic_damping, float), joint_friction(robot),
                         robot.damping_enabled, on)


def joint_friction(robot: UVMS) -> np.ndarray:
    """(n,) the viscous joint friction [N m s] the robot applies (zeros when its friction is off)."""
    return robot.joint_friction if robot.friction_enabled else np.zeros(robot.n_joints)
