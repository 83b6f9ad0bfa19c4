"""A task plugin: ``half_space``, an inequality task that keeps a frame's origin on one side of a plane.

The plane is ``n . p = offset`` in I (``n`` a unit normal, ``p`` the frame's origin [m]); the task keeps
``n . p >= offset`` with a velocity damper: one row ``n^T J_p zeta >= gain (offset - n . p)`` and no upper
bound (``+inf``), so it does nothing while the frame is well inside and pushes back at ``gain`` [1/s] times its
depth past the plane. A scenario names it after listing this file under ``plugins`` (see
``half_space.toml`` beside it and docs/guide/own-task.md).
"""

from __future__ import annotations

import numpy as np

from uvms_wbc.config_reader import Key, within
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.tasks import Task, TaskContext, register_task


@register_task("half_space")
class HalfSpaceTask(Task):
    """One row ``n^T J_p zeta >= gain (offset - n . p)``, upper bound ``+inf``: the origin ``p`` of ``frame``
    stays where ``n . p >= offset`` [m] in I."""

    summary = "a frame's origin kept on one side of a plane n . p >= offset (inequality, 1 row, one-sided)"
    level_unit = "m/s"
    keys = (Key("frame", "string", nonempty=True, doc="the frame (a URDF link or joint name)"),
            Key("normal", "vector", size=3, range=within(-1.0, 1.0), doc="the plane's normal n in I (made unit)"),
            Key("offset", "number", range=within(-1e4, 1e4, "m"), doc="n . p on the plane [m]"))

    def __init__(self, frame: str, normal, offset: float, gain: float = 1.0, max_rate: float | None = None,
                 name: str = "half_space"):
        super().__init__(name, gain, max_rate)
        n = np.asarray(normal, dtype=float)
        length = float(np.linalg.norm(n))
        if not length > 0.0:
            raise ParameterError(f"{name}: the normal must not be zero")
        self.frame, self.normal, self.offset = frame, n / length, float(offset)

    @classmethod
    def build(cls, context: TaskContext, **values) -> Task:
        context.robot.frame_id(values["frame"])            # a frame the model has (the message lists them)
        return cls(**values)

    def compute_jacobian(self, obs) -> np.ndarray:
        """(1, nv): ``n^T`` times the linear rows of the frame's Jacobian in I."""
        return (self.normal @ obs.jacobian(self.frame)[:3])[None, :]

    def bounds(self, obs, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``lower = gain (offset - n . p)`` [m/s], ``upper = +inf``."""
        lower = self.gain * (self.offset - float(self.normal @ obs.position(self.frame)))
        return np.array([lower]), np.array([np.inf])
