"""L_f: the normal contact force, through the a_n row of J_sa (paper Sec. 3.1.3, Table 2 gain 0.0036)."""

from __future__ import annotations

import numpy as np

from uvms_wbc.scene import Observation
from uvms_wbc.tasks.task import Reference, ReferenceLike, Task


class NormalForceTask(Task):
    """Row ``J_sa[2] zeta = -lambda (f* - f)`` [m/s], ``lambda`` in m/s per N.

    The sign: ``a_n`` is the camera's distance to the wall, so pressing harder means ``a_n`` decreasing.
    The paper prints ``x_dot = lambda e`` with ``J = J_sa(a_n)``; with ``e = f* - f > 0`` (too little force)
    that would back away from the wall, so the extraction has lost a minus sign (PAPER-EQUATIONS §7 notes
    that it drops them). ``f`` is the *measured* force of the observation.
    """

    def __init__(self, reference: ReferenceLike = 10.0, gain: float = 0.0036,
                 max_rate: float | None = None, name: str = "L_f"):
        super().__init__(name, gain, max_rate)
        self.reference = Reference(reference, 1, f"{name} reference")

    def compute_error(self, obs: Observation, t: float) -> np.ndarray:
        """``f* - f`` [N]."""
        return self.reference(t) - np.array([obs.force])

    def bounds(self, obs: Observation, t: float) -> tuple[np.ndarray, np.ndarray]:
        target = self.saturate(-self.gain * self.compute_error(obs, t))
        return target, target

    def compute_jacobian(self, obs: Observation) -> np.ndarray:
        return obs.J_sa[2:3]
