"""vehicle_attitude (L_pr): roll and pitch of the floating base to a reference (paper Sec. 3.1.4, Table 2
gain 1)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from uvms_wbc.config_reader import Key, Range, within
from uvms_wbc.observation import KinematicObservation
from uvms_wbc.tasks.compiled_levels import kernel, no_cap
from uvms_wbc.tasks.registry import register_task
from uvms_wbc.tasks.task import Reference, ReferenceLike, Task, TaskContext


def euler_rate_rows(roll: float, pitch: float) -> np.ndarray:
    """(2, 3) rows of the ZYX Euler-rate map: ``[roll_dot, pitch_dot] = T omega_B`` (Fossen's T(Theta))."""
    sr, cr, tp = np.sin(roll), np.cos(roll), np.tan(pitch)
    return np.array([[1.0, sr * tp, cr * tp], [0.0, cr, -sr]])


@register_task("vehicle_attitude")
class VehicleAttitudeTask(Task):
    """Rows ``[roll_dot, pitch_dot] = lambda ([roll*, pitch*] - [roll, pitch])``; reference [rad], default 0.

    The base is the model's root joint, a free flyer whatever the vehicle: its angular velocity in B is
    ``zeta[3:6]`` and its Euler angles ``eta[3:6]``."""

    summary = "L_pr: roll and pitch of the floating base (paper Sec. 3.1.4; 2 rows)"
    error_unit = "rad"
    level_unit = "rad/s"
    #: 0.01 rad (0.57 deg) on the norm of (roll, pitch): the orientation's band; at the arm's reach of about a
    #: metre it moves the end-effector by 1 cm, which the arm's own levels take up
    settling_tolerance = 1e-2

    keys = (Key("roll", "number", default=0.0, range=within(-math.pi, math.pi, "rad"), doc="roll reference [rad]"),
            Key("pitch", "number", default=0.0, range=Range(-math.pi / 2, math.pi / 2, True, True, "rad"),
                doc="pitch reference [rad], in (-pi/2, pi/2): the ZYX Euler rates are singular at +-pi/2"))

    def __init__(self, reference: ReferenceLike = (0.0, 0.0), gain: float = 1.0,
                 max_rate: float | None = None, weight: float = 1.0, name: str = "vehicle_attitude"):
        super().__init__(name, gain, max_rate, weight)
        self.reference = Reference(reference, 2, f"{name} reference")

    @classmethod
    def build(cls, context: TaskContext, *, roll: float, pitch: float, **values: Any) -> Task:
        return cls(np.array([roll, pitch]), **values)

    def compute_error(self, obs: KinematicObservation, t: float) -> np.ndarray:
        return self.reference(t) - obs.eta[3:5]

    def compute_jacobian(self, obs: KinematicObservation) -> np.ndarray:
        J = np.zeros((2, obs.v.size))
        J[:, 3:6] = euler_rate_rows(obs.eta[3], obs.eta[4])
        return J

    def kernel_input(self, obs: KinematicObservation, t: float) -> tuple:
        return _KERNEL, self.gain, no_cap(self.max_rate), self.reference(t), obs.eta


_KERNEL = kernel("vehicle_attitude")
