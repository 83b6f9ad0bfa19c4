"""ee_orientation (L_q): the end-effector's orientation (paper Sec. 3.1.1, Table 2 gain 1.5)."""

from __future__ import annotations

from typing import Any

from uvms_wbc.tasks.frame_orientation_task import (
    QUATERNION_KEY,
    FrameOrientationTask,
    quaternion_error,
    unit_quaternion,
)
from uvms_wbc.tasks.registry import register_task
from uvms_wbc.tasks.task import ReferenceLike, Task, TaskContext

__all__ = ["OrientationTask", "quaternion_error"]


@register_task("ee_orientation")
class OrientationTask(FrameOrientationTask):
    """Rows ``w_e = J_m^I[3:] zeta = lambda qerr(eta_eq*, eta_eq)``: E's angular velocity in I.

    ``reference``: quaternion (w, x, y, z) of E in I, constant or a function of time.
    """

    summary = "L_q: the end-effector E's attitude to a quaternion in I (paper Sec. 3.1.1; 3 rows)"

    keys = (QUATERNION_KEY,)

    def __init__(self, reference: ReferenceLike, gain: float = 1.5,
                 max_rate: float | None = None, weight: float = 1.0, name: str = "ee_orientation"):
        super().__init__(None, reference, gain, max_rate, weight, name)

    @classmethod
    def build(cls, context: TaskContext, *, quaternion, **values: Any) -> Task:
        return cls(unit_quaternion(quaternion, f"{values['name']}.quaternion"), **values)
