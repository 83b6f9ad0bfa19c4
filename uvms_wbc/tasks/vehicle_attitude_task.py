"""L_pr: keep the vehicle level, roll and pitch to zero (paper Sec. 3.1.4, Table 2 gain 1)."""

from __future__ import annotations

import numpy as np

from uvms_wbc.scene import Observation
from uvms_wbc.tasks.task import Reference, ReferenceLike, Task


def euler_rate_rows(roll: float, pitch: float) -> np.ndarray:
    """(2, 3) rows of the ZYX Euler-rate map: ``[roll_dot, pitch_dot] = T omega_B`` (Fossen's T(Theta))."""
    sr, cr, tp = np.sin(roll), np.cos(roll), np.tan(pitch)
    return np.array([[1.0, sr * tp, cr * tp], [0.0, cr, -sr]])


class VehicleAttitudeTask(Task):
    """Rows ``[roll_dot, pitch_dot] = lambda ([roll*, pitch*] - [roll, pitch])``; reference [rad], default 0."""

    def __init__(self, reference: ReferenceLike = (0.0, 0.0), gain: float = 1.0,
                 max_rate: float | None = None, name: str = "L_pr"):
        super().__init__(name, gain, max_rate)
        self.reference = Reference(reference, 2, f"{name} reference")

    def compute_error(self, obs: Observation, t: float) -> np.ndarray:
        return self.reference(t) - obs.eta[3:5]

    def compute_jacobian(self, obs: Observation) -> np.ndarray:
        J = np.zeros((2, obs.v.size))
        J[:, 3:6] = euler_rate_rows(obs.eta[3], obs.eta[4])
        return J
