"""The controller's own model: the plant's with its parameters 10 % off (paper Sec. 5).

How they are off (our choice, seeded): every parameter is multiplied by ``1 + s * relative`` with a random
sign ``s = +-1`` per parameter (exactly 10 % off, never by chance almost right):

- each body's mass and rotational inertia (one sign for the body) *and its displaced volume with the same
  factor*: a vehicle is weighed and trimmed, so its weight and buoyancy are known together; perturbing them
  apart would turn 10 % of 4.5 kN into a 450 N phantom net force no real ROV would be ballasted with;
- every diagonal entry of every body's added mass, linear and quadratic damping (the truly uncertain
  hydrodynamic coefficients), each with its own sign;
- every joint's viscous friction coefficient.

Kinematics (link lengths, frames, centres of mass and buoyancy) are left exact: the camera and the joint
encoders measure them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model.hydrodynamics import HydroElements
from uvms_wbc.model.robot import UVMS


def perturbed_model(robot: UVMS, relative: float = 0.1, seed: int = 0) -> UVMS:
    """A copy of ``robot`` whose parameters are ``relative`` off (signs drawn from ``seed``)."""
    if not 0.0 <= relative < 1.0:
        raise ParameterError(f"model error must be in [0, 1), got {relative}")
    rng = np.random.default_rng(seed)

    def factor(shape=()) -> np.ndarray:
        return 1.0 + relative * rng.choice([-1.0, 1.0], size=shape)

    model = robot.model.copy()
    body_factor = np.ones(model.njoints)
    for j in range(1, model.njoints):
        f = float(factor())
        body_factor[j] = f
        inertia = model.inertias[j]
        model.inertias[j] = pin.Inertia(inertia.mass * f, inertia.lever, inertia.inertia * f)
    el = robot.hydro
    # S M_A S with S = diag(sqrt(factor)): a diagonal entry is scaled by its factor, and the matrix stays
    # symmetric positive semidefinite
    root = np.sqrt(factor((el.count, 6)))
    elements = HydroElements(
        names=list(el.names), joint=el.joint.copy(), placement=list(el.placement),
        added_mass=root[:, :, None] * el.added_mass * root[:, None, :],
        linear_damping=el.linear_damping * factor(el.linear_damping.shape),
        quadratic_damping=el.quadratic_damping * factor(el.quadratic_damping.shape),
        volume=el.volume * body_factor[el.joint],
        center_of_buoyancy=el.center_of_buoyancy.copy(),
    )
    params = replace(robot.params, joint_friction=robot.joint_friction * factor(robot.joint_friction.shape))
    return UVMS(model, robot.visual_model, elements, params, robot.urdf_text,
                damping=robot.damping_enabled, friction=robot.friction_enabled)

