"""L_ps: tangential image moments (x_n, y_n) (paper Sec. 3.1.2, Table 2 gain 1.5)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.config_reader import Key, within
from uvms_wbc.observation import VisionForceObservation
from uvms_wbc.tasks.compiled_levels import kernel, no_cap
from uvms_wbc.tasks.registry import register_task
from uvms_wbc.tasks.task import Reference, ReferenceLike, Task, TaskContext


def circle(center, radius: float, rate: float, phase: float) -> tuple[Callable, Callable]:
    """The paper's circle ``x_n* = c_x + r sin(w t + phi)``, ``y_n* = c_y + r cos(w t + phi)`` (Sec. 5.2) and
    its time derivative, as functions of t [s]."""
    c, r, w, phi = np.asarray(center, float), float(radius), float(rate), float(phase)

    def value(t: float) -> np.ndarray:
        return np.array([c[0] + r * np.sin(w * t + phi), c[1] + r * np.cos(w * t + phi)])

    def derivative(t: float) -> np.ndarray:
        return np.array([r * w * np.cos(w * t + phi), -r * w * np.sin(w * t + phi)])

    return value, derivative


#: a tangential image moment x_n, y_n [m] (a reference, a circle's centre, the scenario's initial features): within
#: 100 m, far beyond what a camera resolves underwater
TANGENTIAL_MOMENT = within(-100.0, 100.0, "m")


@register_task("tangential_moments")
class TangentialMomentsTask(Task):
    """Rows ``J_sa[0:2] zeta = lambda (s* - s) + ds*/dt``: the motion along the wall's plane.

    ``reference``: ``(x_n*, y_n*)`` [m], constant or a function of time; ``rate``: its time derivative
    (feed-forward, optional: the paper's law has none).
    """

    summary = "L_ps: the tangential image moments (x_n, y_n) to a point or the paper's circle (Sec. 3.1.2; 2 rows)"
    error_unit = "m"
    level_unit = "m/s"
    #: 1 mm along the wall: about a pixel of the paper's camera at the contact distance (as L_pn's band)
    settling_tolerance = 1e-3

    observation = VisionForceObservation
    keys = (Key("center", "vector", size=2, range=TANGENTIAL_MOMENT,
                doc="(x_n*, y_n*) or, with a radius, the circle's centre [m] (each within 100 m)"),
            Key("radius", "number", default=0.0, range=within(0.0, 100.0, "m"),
                doc="r of the reference circle [m]; 0: fixed"),
            Key("rate", "number", default=0.0, range=within(-100.0, 100.0, "rad/s"),
                doc="w: the circle's angular rate [rad/s] (within 100 rad/s: a turn in 63 ms, beyond any vehicle)"),
            Key("phase", "number", default=0.0, range=within(-2 * math.pi, 2 * math.pi, "rad"),
                doc="phi: its phase at t = 0 [rad], within a turn either way"),
            Key("feedforward", "flag", default=False, doc="add ds*/dt to the law (the paper's has none)"))

    @classmethod
    def build(cls, context: TaskContext, *, center, radius: float, rate: float, phase: float,
              feedforward: bool, **values: Any) -> Task:
        value, derivative = circle(center, radius, rate, phase)
        return cls(value, rate=derivative if feedforward else None, **values)

    def __init__(self, reference: ReferenceLike, gain: float = 1.5, max_rate: float | None = None,
                 weight: float = 1.0, name: str = "tangential_moments", *,
                 rate: Callable[[float], ArrayLike] | None = None):
        super().__init__(name, gain, max_rate, weight)
        self.reference = Reference(reference, 2, f"{name} reference", rate)

    def compute_error(self, obs: VisionForceObservation, t: float) -> np.ndarray:
        return self.reference(t) - obs.s[0:2]

    def feedforward(self, t: float) -> np.ndarray:
        return self.reference.rate(t)

    def compute_jacobian(self, obs: VisionForceObservation) -> np.ndarray:
        return obs.J_sa[0:2]

    def kernel_input(self, obs: VisionForceObservation, t: float) -> tuple:
        return (_KERNEL, self.gain, no_cap(self.max_rate), self.reference(t), self.feedforward(t), obs.s,
                obs.J_sa)


_KERNEL = kernel("tangential_moments")
