"""L_q: end-effector orientation (paper Sec. 3.1.1, Table 2 gain 1.5)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from uvms_wbc.scene import Observation
from uvms_wbc.tasks.task import Reference, ReferenceLike, Task


def quaternion_error(q_ref_wxyz: np.ndarray, R_I_E: np.ndarray) -> np.ndarray:
    """``qerr(eta*, eta)``: twice the vector part of ``q* (x) q^-1`` (in I), sign chosen so the scalar part
    is >= 0 (``q`` and ``-q`` are the same attitude). Near the reference it is the rotation vector that
    takes E to the reference; its norm is ``2 sin(angle / 2)``."""
    w, x, y, z = q_ref_wxyz / np.linalg.norm(q_ref_wxyz)
    q = pin.Quaternion(R_I_E)
    ref = pin.Quaternion(w, x, y, z)
    err = ref * q.conjugate()
    vec = np.array([err.x, err.y, err.z])
    return 2.0 * vec if err.w >= 0.0 else -2.0 * vec


class OrientationTask(Task):
    """Rows ``w_e = J_m^I[3:] zeta = lambda qerr(eta_eq*, eta_eq)``: E's angular velocity in I.

    ``reference``: quaternion (w, x, y, z) of E in I, constant or a function of time.
    """

    def __init__(self, reference: ReferenceLike, gain: float = 1.5,
                 max_rate: float | None = None, name: str = "L_q"):
        super().__init__(name, gain, max_rate)
        self.reference = Reference(reference, 4, f"{name} reference")

    def compute_error(self, obs: Observation, t: float) -> np.ndarray:
        return quaternion_error(self.reference(t), obs.T_I_E.rotation)

    def compute_jacobian(self, obs: Observation) -> np.ndarray:
        return obs.J_m_I[3:6]
