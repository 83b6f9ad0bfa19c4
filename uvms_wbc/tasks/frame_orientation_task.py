"""frame_orientation: a frame's attitude to a quaternion in I; the quaternion error of paper Sec. 3.1.1."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from uvms_wbc.config_reader import Key, within
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.observation import KinematicObservation
from uvms_wbc.tasks.compiled_levels import kernel, no_cap
from uvms_wbc.tasks.registry import register_task
from uvms_wbc.tasks.task import Reference, ReferenceLike, Task, TaskContext

QUATERNION_KEY = Key("quaternion", "vector", size=4, range=within(-1.0, 1.0),
                     doc="the frame's attitude in I (w, x, y, z), unit norm")


def quaternion_error(q_ref_wxyz: np.ndarray, R_I_F: np.ndarray) -> np.ndarray:
    """``qerr(eta*, eta)``: twice the vector part of ``q* (x) q^-1`` (in I), sign chosen so the scalar part
    is >= 0 (``q`` and ``-q`` are the same attitude). Near the reference it is the rotation vector that
    takes the frame to the reference; its norm is ``2 sin(angle / 2)``."""
    return _quaternion_error(_unit_pin_quaternion(q_ref_wxyz), R_I_F)


def _unit(q_wxyz: np.ndarray) -> np.ndarray:
    """``q / |q|``, (w, x, y, z)."""
    return q_wxyz / np.linalg.norm(q_wxyz)


def _unit_pin_quaternion(q_wxyz: np.ndarray) -> pin.Quaternion:
    """``q / |q|`` as a Pinocchio quaternion (built from (w, x, y, z))."""
    return pin.Quaternion(*_unit(q_wxyz))


def _quaternion_error(ref: pin.Quaternion, R_I_F: np.ndarray) -> np.ndarray:
    """:func:`quaternion_error` for a unit reference already made a Pinocchio quaternion."""
    q = pin.Quaternion(R_I_F)
    err = ref * q.conjugate()
    vec = np.array([err.x, err.y, err.z])
    return 2.0 * vec if err.w >= 0.0 else -2.0 * vec


def unit_quaternion(value, where: str) -> np.ndarray:
    """A quaternion given in a file, normalised; one whose norm is off by more than 1e-3 is refused."""
    quat = np.asarray(value, float)
    norm = float(np.linalg.norm(quat))
    if abs(norm - 1.0) > 1e-3:
        raise ParameterError(f"{where}: not a unit quaternion (norm {norm})")
    return quat / norm


@register_task("frame_orientation")
class FrameOrientationTask(Task):
    """Rows ``omega = J[3:] zeta = lambda qerr(q*, q)``: the angular velocity in I of ``frame`` drives its
    attitude to ``quaternion`` (w, x, y, z) in I (constant or a function of time); ``max_rate`` [rad/s]."""

    summary = "a frame's attitude to a quaternion in I (3 rows)"
    error_unit = "rad"              # ||qerr|| = 2 sin(angle / 2): the angle, to within 0.01 % at 0.01 rad
    level_unit = "rad/s"
    #: 0.01 rad (0.57 deg): 1 mm at 0.1 m, the frame position's band at the length of a tool or a gripper's
    #: fingers beyond the frame
    settling_tolerance = 1e-2

    keys = (Key("frame", "string", nonempty=True, doc="the frame (a URDF link or joint name)"), QUATERNION_KEY)

    def __init__(self, frame: str | None, quaternion: ReferenceLike, gain: float = 1.0,
                 max_rate: float | None = None, weight: float = 1.0, name: str = "frame_orientation"):
        super().__init__(name, gain, max_rate, weight)
        self.frame = frame
        self.reference = Reference(quaternion, 4, f"{name} quaternion")
        # the last reference, normalised: as a Pinocchio quaternion and as the kernel's (w, x, y, z)
        self._unit: tuple[np.ndarray, pin.Quaternion, np.ndarray] | None = None

    @classmethod
    def build(cls, context: TaskContext, **values: Any) -> Task:
        context.robot.frame_id(values["frame"])
        values["quaternion"] = unit_quaternion(values["quaternion"], f"{values['name']}.quaternion")
        return cls(**values)

    def _frame(self, obs: KinematicObservation):
        return self.frame if self.frame is not None else obs.robot.ee_frame_id

    def _unit_reference(self, t: float) -> tuple[np.ndarray, pin.Quaternion, np.ndarray]:
        ref = self.reference(t)        # the same array while the reference stays (constant, or the same t)
        if self._unit is None or self._unit[0] is not ref:
            unit = _unit(ref)
            self._unit = (ref, pin.Quaternion(*unit), unit)
        return self._unit

    def compute_error(self, obs: KinematicObservation, t: float) -> np.ndarray:
        return _quaternion_error(self._unit_reference(t)[1], obs.rotation(self._frame(obs)))

    def compute_jacobian(self, obs: KinematicObservation) -> np.ndarray:
        return obs.jacobian(self._frame(obs))[3:6]

    def kernel_input(self, obs: KinematicObservation, t: float) -> tuple:
        frame = self._frame(obs)
        return (_KERNEL, self.gain, no_cap(self.max_rate), self._unit_reference(t)[2],
                obs.rotation(frame), obs.jacobian(frame))


_KERNEL = kernel("orientation")
