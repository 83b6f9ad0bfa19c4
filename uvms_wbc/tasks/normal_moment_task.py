"""L_pn: the normal image moment a_n, the camera's distance to the wall (paper Sec. 3.1.2, gain 0.7)."""

from __future__ import annotations

from typing import Any

import numpy as np

from uvms_wbc.config_reader import Key, above
from uvms_wbc.observation import VisionForceObservation
from uvms_wbc.tasks.compiled_levels import kernel, no_cap
from uvms_wbc.tasks.registry import register_task
from uvms_wbc.tasks.task import Reference, ReferenceLike, Task, TaskContext

#: the normal image moment a_n, the camera's distance to the wall [m] (a reference, the scenario's initial
#: features): > 0, the wall in front of the camera, and at most 100 m, far beyond what a camera resolves
#: underwater
NORMAL_MOMENT = above(0.0, 100.0, "m")


@register_task("normal_moment")
class NormalMomentTask(Task):
    """Row ``J_sa[2] zeta = lambda (a_n* - a_n)``; ``reference``: ``a_n*`` [m]."""

    summary = "L_pn: the normal image moment a_n to a_n* (paper Sec. 3.1.2; 1 row)"
    error_unit = "m"
    level_unit = "m/s"
    #: 1 mm of the camera's distance to the wall: about a pixel of the paper's camera (1024 px over 100 deg,
    #: f = 430 px) at the contact distance of 0.35 m, where a_n comes from the image
    settling_tolerance = 1e-3

    observation = VisionForceObservation
    keys = (Key("a_n", "number", range=NORMAL_MOMENT,
                doc="a_n*: the normal image moment to reach, the camera's distance to the wall [m] (> 0, at most "
                "100 m)"),)

    @classmethod
    def build(cls, context: TaskContext, *, a_n: float, **values: Any) -> Task:
        return cls(a_n, **values)

    def __init__(self, reference: ReferenceLike, gain: float = 0.7,
                 max_rate: float | None = None, weight: float = 1.0, name: str = "normal_moment"):
        super().__init__(name, gain, max_rate, weight)
        self.reference = Reference(reference, 1, f"{name} reference")

    def compute_error(self, obs: VisionForceObservation, t: float) -> np.ndarray:
        return self.reference(t) - obs.s[2:3]

    def compute_jacobian(self, obs: VisionForceObservation) -> np.ndarray:
        return obs.J_sa[2:3]

    def kernel_input(self, obs: VisionForceObservation, t: float) -> tuple:
        return _KERNEL, self.gain, no_cap(self.max_rate), self.reference(t), obs.s, obs.J_sa


_KERNEL = kernel("normal_moment")
