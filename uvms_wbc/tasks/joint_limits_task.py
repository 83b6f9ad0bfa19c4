"""joint_limits (L_jl): joint position limits with a buffer, and rate limits, as an inequality task."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from uvms_wbc.config_reader import Key, within
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model import UVMS, Bounds
from uvms_wbc.observation import KinematicObservation
from uvms_wbc.tasks.compiled_levels import kernel
from uvms_wbc.tasks.registry import register_task
from uvms_wbc.tasks.task import Task, TaskContext


def joint_indices(robot: UVMS, names: Sequence[str]) -> list[int]:
    """Indices into the joint angles (0..n-1) of the named one-DOF joints of ``robot``."""
    m = robot.model
    base = robot.nv - robot.n_joints
    known = [m.names[j] for j in range(1, m.njoints) if m.joints[j].nv == 1]
    out = []
    for name in names:
        if name not in known:
            raise ParameterError(f"no one-DOF joint '{name}' in the model (joints: {', '.join(known)})")
        out.append(m.joints[m.getJointId(name)].idx_v - base)
    return out


@register_task("joint_limits")
class JointLimitsTask(Task):
    """Rows ``qdot_i`` with ``max(lambda (q_min + d - q), -qdot_max) <= qdot <= min(lambda (q_max - d - q),
    qdot_max)`` (a velocity damper) for the joints ``joints`` (indices into the joint angles; default all).
    Bounds from :class:`~uvms_wbc.model.Bounds` (paper (6)-(7)); the floating base's part (the first
    ``6 + n`` minus ``n`` entries) is skipped, whatever the robot. Our choice: buffer ``d = 0.05 rad``,
    ``lambda = 1 /s``.

    ``limits``: the robot (its :attr:`~uvms_wbc.model.UVMS.bounds`) or a :class:`~uvms_wbc.model.Bounds`;
    ``joints``: indices, or with a robot also joint names."""

    summary = "L_jl: joint position and rate limits, a velocity damper (inequality, one row per joint)"
    level_unit = "rad/s"

    keys = (Key("joints", "strings", default=None, min_len=1, max_len=100,
                doc="names of the joints to keep in their limits (default: all)"),
            Key("buffer", "number", default=0.05, range=within(0.0, math.pi, "rad"),
                doc="distance from each limit at which the damper starts [rad] (at most pi: half a turn)"))

    def __init__(self, limits: UVMS | Bounds, joints: Sequence[int | str] | None = None, buffer: float = 0.05,
                 gain: float = 1.0, max_rate: float | None = None, weight: float = 1.0,
                 name: str = "joint_limits"):
        super().__init__(name, gain, max_rate, weight)
        self.buffer = float(buffer)
        bounds = limits if isinstance(limits, Bounds) else getattr(limits, "bounds", None)
        if not isinstance(bounds, Bounds):
            raise ParameterError(f"{name}: the limits are a robot (UVMS) or its Bounds, got {type(limits).__name__}")
        n = bounds.velocity_lower.size - 6          # the bounds hold 6 vehicle entries, then the joints
        if joints is not None and any(isinstance(j, str) for j in joints):
            if isinstance(limits, Bounds):
                raise ParameterError(f"{name}: joints by name need the robot, not its Bounds")
            joints = joint_indices(limits, [str(j) for j in joints])
        self.joints = np.arange(n) if joints is None else np.asarray(joints, dtype=int)
        if self.joints.size == 0 or self.joints.min() < 0 or self.joints.max() >= n:
            raise ParameterError(f"{name}: joint indices {self.joints.tolist()} out of range for {n} joints")
        sel = 6 + self.joints
        self._q_lo, self._q_hi = bounds.pose_lower[sel], bounds.pose_upper[sel]
        self._v_lo, self._v_hi = bounds.velocity_lower[sel], bounds.velocity_upper[sel]
        self._n = n
        self._limits = np.array([self._q_lo, self._q_hi, self._v_lo, self._v_hi])     # the kernel's rows

    @classmethod
    def build(cls, context: TaskContext, *, joints, buffer, name: str, gain: float,
              max_rate: float | None) -> Task:
        robot = context.robot
        idx = None if joints is None else joint_indices(robot, joints)
        return cls(robot.bounds, idx, buffer=buffer, gain=gain, max_rate=max_rate, name=name)

    def compute_jacobian(self, obs: KinematicObservation) -> np.ndarray:
        nv = obs.v.size
        J = np.zeros((self.joints.size, nv))
        J[np.arange(self.joints.size), nv - self._n + self.joints] = 1.0
        return J

    def kernel_input(self, obs: KinematicObservation, t: float) -> tuple:
        return _KERNEL, self.gain, self.buffer, self._limits, self.joints, obs.joint_angles

    def bounds(self, obs: KinematicObservation, t: float) -> tuple[np.ndarray, np.ndarray]:
        q = obs.joint_angles[self.joints]
        lower = np.maximum(self.gain * (self._q_lo + self.buffer - q), self._v_lo)
        upper = np.minimum(self.gain * (self._q_hi - self.buffer - q), self._v_hi)
        return np.minimum(lower, upper), np.maximum(lower, upper)


_KERNEL = kernel("joint_limits")
