"""posture: the joint angles to a reference."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uvms_wbc.config_reader import Key, within
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.observation import KinematicObservation
from uvms_wbc.tasks.compiled_levels import kernel, no_cap
from uvms_wbc.tasks.registry import register_task
from uvms_wbc.tasks.task import Reference, ReferenceLike, Task, TaskContext


def joint_rows(nv: int, n_joints: int) -> np.ndarray:
    """(n, nv) the rows of zeta that are joint rates (the floating base takes the first ``nv - n``)."""
    J = np.zeros((n_joints, nv))
    J[:, nv - n_joints:] = np.eye(n_joints)
    return J


#: the most joints a list of joint values may hold (also the scenario's initial joints)
MAX_JOINTS = 100
#: a joint angle: two turns either way (a continuous joint beyond that is the same angle)
JOINT_ANGLE = within(-4 * math.pi, 4 * math.pi, "rad")
JOINT_ANGLE_DEG = within(-720.0, 720.0, "deg")


@register_task("posture")
class PostureTask(Task):
    """Rows ``q_dot = lambda (q* - q)`` on every joint: ``joints`` (n,) [rad], constant or a function of time;
    ``max_rate`` caps the norm of the joint-rate vector [rad/s]."""

    summary = "the joint angles to a reference (n rows)"
    error_unit = "rad"
    level_unit = "rad/s"
    #: 0.01 rad on the norm over the joints: the orientation's band; a posture is a secondary task, and a
    #: tighter band would ask it for what the arm's friction and the higher levels leave it
    settling_tolerance = 1e-2

    keys = (Key("joints", "vector", default=None, range=JOINT_ANGLE, min_len=1, max_len=MAX_JOINTS,
                doc="reference joint angles [rad], one per joint (within two turns, 4 pi, either way)"),
            Key("joints_deg", "vector", default=None, range=JOINT_ANGLE_DEG, min_len=1, max_len=MAX_JOINTS,
                doc="the same in degrees (give one of the two)"))

    def __init__(self, joints: ReferenceLike, gain: float = 1.0, max_rate: float | None = None,
                 weight: float = 1.0, name: str = "posture", *, n_joints: int | None = None):
        super().__init__(name, gain, max_rate, weight)
        size = n_joints if n_joints is not None else np.atleast_1d(joints).size
        self.reference = Reference(joints, size, f"{name} joints")

    @classmethod
    def build(cls, context: TaskContext, *, joints, joints_deg, **values: Any) -> Task:
        if (joints is None) == (joints_deg is None):
            raise ParameterError(f"{values['name']}: give the reference as joints [rad] or joints_deg, one of them")
        ref = joints if joints is not None else np.deg2rad(joints_deg)
        n = context.robot.n_joints
        if ref.size != n:
            raise ParameterError(f"{values['name']}.joints: {ref.size} angles for a robot with {n} joints")
        return cls(ref, n_joints=n, **values)

    def compute_error(self, obs: KinematicObservation, t: float) -> np.ndarray:
        return self.reference(t) - obs.joint_angles

    def compute_jacobian(self, obs: KinematicObservation) -> np.ndarray:
        return joint_rows(obs.v.size, obs.joint_angles.size)

    def kernel_input(self, obs: KinematicObservation, t: float) -> tuple:
        return _KERNEL, self.gain, no_cap(self.max_rate), self.reference(t), obs.joint_angles


_KERNEL = kernel("posture")
