"""Free decay: the UVMS released with an initial velocity and no control, and its energy over time.

The motion is the compiled plant's (:class:`uvms_wbc.sim.plant.Plant`, RK4, zero generalized force and no
external wrench): the same step the reference runs take, with the robot's damping and joint friction settings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_wbc.model.robot import UVMS
from uvms_wbc.sim.plant import Plant


@dataclass(frozen=True)
class EnergyTrace:
    """Samples of a free decay: time [s], kinetic, potential and total energy [J]."""

    t: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Kinetic plus potential energy [J] at each sample."""
        return self.kinetic + self.potential


def default_initial_state(robot: UVMS) -> tuple[np.ndarray, np.ndarray]:
    """The paper's initial posture, with 0.5 m/s surge, 0.2 rad/s yaw and 0.3 rad/s on every joint."""
    joints = np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0])[: robot.n_joints]
    if joints.size < robot.n_joints:
        joints = np.zeros(robot.n_joints)
    q = robot.configuration(joints=joints)
    v = np.zeros(robot.nv)
    v[0], v[5], v[6:] = 0.5, 0.2, 0.3
    return q, v


def free_decay(robot: UVMS, q: np.ndarray, v: np.ndarray, duration: float = 1.0, dt: float = 1e-3,
               every: int = 100) -> EnergyTrace:
    """Integrate with zero input (RK4, step ``dt`` [s], for ``duration`` [s]) and sample the energies every
    ``every`` steps and at the end."""
    plant = Plant(robot, q, v, method="rk4")
    zero = np.zeros(robot.nv)
    steps = round(duration / dt)
    t, ke, pe = [0.0], [robot.kinetic_energy(q, v)], [robot.potential_energy(q)]
    for k in range(1, steps + 1):
        plant.step(zero, None, dt)
        if k % every == 0 or k == steps:
            q, v = plant.q, plant.v
            t.append(k * dt)
            ke.append(robot.kinetic_energy(q, v))
            pe.append(robot.potential_energy(q))
    return EnergyTrace(np.array(t), np.array(ke), np.array(pe))
