"""Joint limits as an inequality task: position limits with a buffer, and rate limits."""

from __future__ import annotations

import numpy as np

from uvms_wbc.model import Bounds
from uvms_wbc.scene import Observation
from uvms_wbc.tasks.task import Task


class JointLimitsTask(Task):
    """Rows ``qdot`` with ``max(lambda (q_min + d - q), -qdot_max) <= qdot <= min(lambda (q_max - d - q),
    qdot_max)`` (a velocity damper). Bounds from :class:`~uvms_wbc.model.Bounds` (paper (6)-(7)).
    Our choice: buffer ``d = 0.05 rad``, ``lambda = 1 /s``."""

    def __init__(self, bounds: Bounds, buffer: float = 0.05, gain: float = 1.0, name: str = "L_jl"):
        super().__init__(name, gain)
        self.buffer = float(buffer)
        self._q_lo, self._q_hi = bounds.pose_lower[6:], bounds.pose_upper[6:]
        self._v_lo, self._v_hi = bounds.velocity_lower[6:], bounds.velocity_upper[6:]

    def compute_jacobian(self, obs: Observation) -> np.ndarray:
        n = self._q_lo.size
        J = np.zeros((n, obs.v.size))
        J[:, obs.v.size - n:] = np.eye(n)
        return J

    def bounds(self, obs: Observation, t: float) -> tuple[np.ndarray, np.ndarray]:
        q = obs.eta[6:]
        lower = np.maximum(self.gain * (self._q_lo + self.buffer - q), self._v_lo)
        upper = np.minimum(self.gain * (self._q_hi - self.buffer - q), self._v_hi)
        return np.minimum(lower, upper), np.maximum(lower, upper)
