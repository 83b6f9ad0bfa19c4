"""L_c: keep every target point inside the camera's field of view (paper Sec. 3.1.5, (24)-(29))."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from uvms_wbc.config_reader import Key, within
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.observation import VisionForceObservation
from uvms_wbc.tasks.compiled_levels import kernel
from uvms_wbc.tasks.registry import register_task
from uvms_wbc.tasks.task import Task, TaskContext

if TYPE_CHECKING:
    from uvms_wbc.vision import PinholeCamera


@register_task("field_of_view")
class FieldOfViewTask(Task):
    """Inequality rows on the normalized image coordinates ``(x_i, y_i)`` of every target point:

        lambda (x_min + d* - x_i) <= x_i_dot <= lambda (x_max - d* - x_i)     (and likewise for y),

    the paper's (29) written as velocity bounds: inside the buffer the rows are inactive, and a point that
    enters the buffer zone is pushed back at rate ``lambda``. Bounds: the camera's image limits.
    Our choice (the paper gives none): ``d* = 0.1`` in normalized units (about 5 deg at the edge of a
    100 deg lens) and ``lambda = 1 /s``.
    """

    summary = ("L_c: every target point inside the camera's image, with a buffer (paper Sec. 3.1.5; inequality, 2 "
               "rows per point)")
    level_unit = "1/s"              # the rate of a point's normalized image coordinates

    observation = VisionForceObservation
    keys = (Key("buffer", "number", default=0.1, range=within(0.0, 1.0),
                doc="d*: width of the zone inside the image edge where points are pushed back [normalized] (at "
                "most 1, the half-width of a 90-degree field of view; the camera's own may allow less)"),)

    def __init__(self, camera: PinholeCamera, buffer: float = 0.1, gain: float = 1.0,
                 max_rate: float | None = None, weight: float = 1.0, name: str = "field_of_view"):
        super().__init__(name, gain, max_rate, weight)
        x_lo, x_hi, y_lo, y_hi = camera.normalized_bounds
        if buffer < 0.0 or 2.0 * buffer >= min(x_hi - x_lo, y_hi - y_lo):
            raise ParameterError(f"{name}: buffer {buffer} leaves no room inside the field of view")
        self.buffer = float(buffer)
        self._lo = np.array([x_lo, y_lo]) + buffer
        self._hi = np.array([x_hi, y_hi]) - buffer
        self._tiled: tuple[np.ndarray, np.ndarray] | None = None
        self._corners = np.concatenate([self._lo, self._hi])      # the kernel's (x_lo, y_lo, x_hi, y_hi)

    @classmethod
    def build(cls, context: TaskContext, *, buffer: float, **values: Any) -> Task:
        return cls(context.scene().camera, buffer=buffer, **values)

    def compute_jacobian(self, obs: VisionForceObservation) -> np.ndarray:
        return obs.J_image

    def bounds(self, obs: VisionForceObservation, t: float) -> tuple[np.ndarray, np.ndarray]:
        xy = obs.image_xy.reshape(-1)            # (x_1, y_1, x_2, ...): the rows of J_image
        lo, hi = self._rows(xy.size)
        return self.gain * (lo - xy), self.gain * (hi - xy)

    def kernel_input(self, obs: VisionForceObservation, t: float) -> tuple:
        return _KERNEL, self.gain, self._corners, obs.image_xy, obs.J_image

    def _rows(self, size: int) -> tuple[np.ndarray, np.ndarray]:
        """The image bounds repeated for ``size / 2`` points, (x_lo + d, y_lo + d, ...) and the upper ones."""
        kept = self._tiled
        if kept is None or kept[0].size != size:
            kept = (np.tile(self._lo, size // 2), np.tile(self._hi, size // 2))
            for rows in kept:
                rows.setflags(write=False)
            self._tiled = kept
        return kept


_KERNEL = kernel("field_of_view")
