"""frame_position: a frame's origin to a point in I."""

from __future__ import annotations

from typing import Any

import numpy as np

from uvms_wbc.config_reader import Key, within
from uvms_wbc.observation import KinematicObservation
from uvms_wbc.tasks.compiled_levels import kernel, no_cap
from uvms_wbc.tasks.registry import register_task
from uvms_wbc.tasks.task import Reference, ReferenceLike, Task, TaskContext

#: a position in I [m]: 10 km either way from its origin (the deepest sea is 11 km deep); also the vehicle's
#: initial position
POSITION = within(-1e4, 1e4, "m")


@register_task("frame_position")
class FramePositionTask(Task):
    """Rows ``p_dot = J[:3] zeta = lambda (p* - p)``: the origin ``p`` of ``frame`` in I [m] to ``target``
    (constant or a function of time); ``max_rate`` caps the speed [m/s]."""

    summary = "a frame's origin to a point in I (3 rows)"
    error_unit = "m"
    level_unit = "m/s"
    #: 1 mm: the repeatability of an electric arm such as the Bravo 7 (its joint encoders resolve a fraction of
    #: a milliradian, a fraction of a millimetre at its reach), so a tighter band would test the arm's sensing
    #: rather than the controller, and the play a contact or a grasp still feels
    settling_tolerance = 1e-3

    keys = (Key("frame", "string", nonempty=True, doc="the frame (a URDF link or joint name)"),
            Key("target", "vector", size=3, range=POSITION, doc="the point in I [m], within 10 km of its origin"))

    def __init__(self, frame: str, target: ReferenceLike, gain: float = 1.0, max_rate: float | None = None,
                 weight: float = 1.0, name: str = "frame_position"):
        super().__init__(name, gain, max_rate, weight)
        self.frame = frame
        self.reference = Reference(target, 3, f"{name} target")

    @classmethod
    def build(cls, context: TaskContext, **values: Any) -> Task:
        context.robot.frame_id(values["frame"])          # a frame the model has (the message lists them)
        return cls(**values)

    def compute_error(self, obs: KinematicObservation, t: float) -> np.ndarray:
        """``p* - p`` [m] in I."""
        return self.reference(t) - obs.position(self.frame)

    def compute_jacobian(self, obs: KinematicObservation) -> np.ndarray:
        return obs.jacobian(self.frame)[:3]

    def kernel_input(self, obs: KinematicObservation, t: float) -> tuple:
        return (_KERNEL, self.gain, no_cap(self.max_rate), self.reference(t), obs.position(self.frame),
                obs.jacobian(self.frame))


_KERNEL = kernel("frame_position")
