"""L_pn: the normal image moment a_n, the camera's distance to the wall (paper Sec. 3.1.2, gain 0.7)."""

from __future__ import annotations

import numpy as np

from uvms_wbc.scene import Observation
from uvms_wbc.tasks.task import Reference, ReferenceLike, Task


class NormalMomentTask(Task):
    """Row ``J_sa[2] zeta = lambda (a_n* - a_n)``; ``reference``: ``a_n*`` [m]."""

    def __init__(self, reference: ReferenceLike, gain: float = 0.7,
                 max_rate: float | None = None, name: str = "L_pn"):
        super().__init__(name, gain, max_rate)
        self.reference = Reference(reference, 1, f"{name} reference")

    def compute_error(self, obs: Observation, t: float) -> np.ndarray:
        return self.reference(t) - obs.s[2:3]

    def compute_jacobian(self, obs: Observation) -> np.ndarray:
        return obs.J_sa[2:3]
