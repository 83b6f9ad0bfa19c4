"""L_c: keep every target point inside the camera's field of view (paper Sec. 3.1.5, (24)-(29))."""

from __future__ import annotations

import numpy as np

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.scene import Observation
from uvms_wbc.tasks.task import Task
from uvms_wbc.vision import PinholeCamera


class FieldOfViewTask(Task):
    """Inequality rows on the normalized image coordinates ``(x_i, y_i)`` of every target point:

        lambda (x_min + d* - x_i) <= x_i_dot <= lambda (x_max - d* - x_i)     (and likewise for y),

    the paper's (29) written as velocity bounds: inside the buffer the rows are inactive, and a point that
    enters the buffer zone is pushed back at rate ``lambda``. Bounds: the camera's image limits.
    Our choice (the paper gives none): ``d* = 0.1`` in normalized units (about 5 deg at the edge of a
    100 deg lens) and ``lambda = 1 /s``.
    """

    def __init__(self, camera: PinholeCamera, buffer: float = 0.1, gain: float = 1.0, name: str = "L_c"):
        super().__init__(name, gain)
        x_lo, x_hi, y_lo, y_hi = camera.normalized_bounds
        if buffer < 0.0 or 2.0 * buffer >= min(x_hi - x_lo, y_hi - y_lo):
            raise ParameterError(f"{name}: buffer {buffer} leaves no room inside the field of view")
        self.buffer = float(buffer)
        self._lo = np.array([x_lo, y_lo]) + buffer
        self._hi = np.array([x_hi, y_hi]) - buffer

    def compute_jacobian(self, obs: Observation) -> np.ndarray:
        return obs.J_image

    def bounds(self, obs: Observation, t: float) -> tuple[np.ndarray, np.ndarray]:
        xy = obs.image_xy
        lower = self.gain * (self._lo[None, :] - xy)
        upper = self.gain * (self._hi[None, :] - xy)
        return lower.reshape(-1), upper.reshape(-1)
