"""L_ps: tangential image moments (x_n, y_n) (paper Sec. 3.1.2, Table 2 gain 1.5)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.scene import Observation
from uvms_wbc.tasks.task import Reference, ReferenceLike, Task


class TangentialMomentsTask(Task):
    """Rows ``J_sa[0:2] zeta = lambda (s* - s) + ds*/dt``: the motion along the wall's plane.

    ``reference``: ``(x_n*, y_n*)`` [m], constant or a function of time; ``rate``: its time derivative
    (feed-forward, optional: the paper's law has none).
    """

    def __init__(self, reference: ReferenceLike, gain: float = 1.5, max_rate: float | None = None, name: str = "L_ps",
                 rate: Callable[[float], ArrayLike] | None = None):
        super().__init__(name, gain, max_rate)
        self.reference = Reference(reference, 2, f"{name} reference", rate)

    def compute_error(self, obs: Observation, t: float) -> np.ndarray:
        return self.reference(t) - obs.s[0:2]

    def feedforward(self, t: float) -> np.ndarray:
        return self.reference.rate(t)

    def compute_jacobian(self, obs: Observation) -> np.ndarray:
        return obs.J_sa[0:2]
