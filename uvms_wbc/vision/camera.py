"""Pinhole camera: intrinsics, projection and visibility.

Camera frame C: origin at the optical centre, z forward (optical axis), x right, y down
(the image convention). A point ``P_C = (X, Y, Z)`` in C [m] has normalized image
coordinates ``(x, y) = (X / Z, Y / Z)`` [-] and pixel coordinates
``u = fx x + cx``, ``v = fy y + cy`` [px]. The image spans ``0 <= u <= width`` and
``0 <= v <= height``; a point is visible when ``Z > z_min`` and its pixel lies in the image.

Default camera (:meth:`PinholeCamera.default`): 100 deg horizontal and 100 deg vertical
field of view on a square 1024 x 1024 sensor, centred principal point, ``z_min`` = 0.02 m.
Why: the paper (docs/equations.md §5) needs a wide-angle underwater camera of about 100 deg. The moving
contact case (Sec. 5.2) sweeps the target centroid on a 0.3 m circle at 0.35 m depth, i.e.
up to 40.6 deg off axis along both image axes, and the corners of the 0.10 m default target
reach 45 deg (normalized coordinate 1.0): a square sensor with 50 deg half-angles keeps them
inside, with a margin of 0.19 in normalized coordinates for the field-of-view task's buffer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.validation import as_matrix
from uvms_wbc.vision.exceptions import TargetNotVisibleError


@dataclass(frozen=True)
class PinholeCamera:
    """Ideal pinhole camera (no distortion).

    Attributes:
        fx, fy: focal lengths [px].
        cx, cy: principal point [px].
        width, height: image size [px].
        z_min: smallest depth along the optical axis counted as "in front" [m].
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: float
    height: float
    z_min: float = 0.02

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy", "width", "height", "z_min"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ParameterError(f"PinholeCamera.{name} must be finite, got {value}")
            object.__setattr__(self, name, value)
        for name in ("fx", "fy", "width", "height", "z_min"):
            if getattr(self, name) <= 0.0:
                raise ParameterError(f"PinholeCamera.{name} must be > 0, got {getattr(self, name)}")
        if not (0.0 < self.cx < self.width and 0.0 < self.cy < self.height):
            raise ParameterError(
                f"principal point ({self.cx}, {self.cy}) px must lie inside the "
                f"{self.width} x {self.height} px image"
            )
        bounds = (
            -self.cx / self.fx,
            (self.width - self.cx) / self.fx,
            -self.cy / self.fy,
            (self.height - self.cy) / self.fy,
        )
        object.__setattr__(self, "_bounds", bounds)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_fov(
        cls,
        h_fov: float,
        v_fov: float | None,
        width: float,
        height: float,
        z_min: float = 0.02,
    ) -> PinholeCamera:
        """Camera with a centred principal point and the given full fields of view [rad].

        ``fx = (width / 2) / tan(h_fov / 2)``, ``fy = (height / 2) / tan(v_fov / 2)``;
        ``v_fov = None`` means square pixels (``fy = fx``).
        """
        h_fov = float(h_fov)
        if not (0.0 < h_fov < math.pi):
            raise ParameterError(f"h_fov must be in (0, pi) rad, got {h_fov}")
        fx = 0.5 * width / math.tan(0.5 * h_fov)
        if v_fov is None:
            fy = fx
        else:
            v_fov = float(v_fov)
            if not (0.0 < v_fov < math.pi):
                raise ParameterError(f"v_fov must be in (0, pi) rad, got {v_fov}")
            fy = 0.5 * height / math.tan(0.5 * v_fov)
        return cls(fx, fy, 0.5 * width, 0.5 * height, width, height, z_min)

    @classmethod
    def default(cls) -> PinholeCamera:
        """The project's wide-angle underwater camera: 100 x 100 deg, 1024 x 1024 px (module doc)."""
        return cls.from_fov(math.radians(100.0), math.radians(100.0), 1024.0, 1024.0)

    # ------------------------------------------------------------------ geometry
    @property
    def h_fov(self) -> float:
        """Full horizontal field of view [rad] (exact for a centred principal point)."""
        return math.atan(self.cx / self.fx) + math.atan((self.width - self.cx) / self.fx)

    @property
    def v_fov(self) -> float:
        """Full vertical field of view [rad]."""
        return math.atan(self.cy / self.fy) + math.atan((self.height - self.cy) / self.fy)

    @property
    def normalized_bounds(self) -> tuple[float, float, float, float]:
        """Image limits in normalized coordinates: ``(x_min, x_max, y_min, y_max)`` [-].

        These are the field-of-view bounds of the normalized image coordinates
        (``x_c`` in ``[x_min, x_max]``, ``y_c`` in ``[y_min, y_max]``).
        """
        return self._bounds  # type: ignore[attr-defined]

    def normalized(self, points_C: ArrayLike) -> np.ndarray:
        """Normalized coordinates ``(X/Z, Y/Z)`` of points ``(N, 3)`` in C [m] -> ``(N, 2)`` [-].

        Raises :class:`TargetNotVisibleError` naming the points with ``Z <= z_min``
        (no projection is defined for them).
        """
        P = as_matrix(points_C, (None, 3), "points_C")
        self._check_in_front(P[:, 2])
        return P[:, :2] / P[:, 2:3]

    def to_pixels(self, xy: ArrayLike) -> np.ndarray:
        """Pixel coordinates ``(u, v)`` [px] of normalized coordinates ``(N, 2)``."""
        n = as_matrix(xy, (None, 2), "xy")
        return n * np.array([self.fx, self.fy]) + np.array([self.cx, self.cy])

    def to_normalized(self, uv: ArrayLike) -> np.ndarray:
        """Normalized coordinates of pixel coordinates ``(N, 2)`` [px]."""
        m = as_matrix(uv, (None, 2), "uv")
        return (m - np.array([self.cx, self.cy])) / np.array([self.fx, self.fy])

    def project(self, points_C: ArrayLike) -> np.ndarray:
        """Pixel coordinates ``(N, 2)`` [px] of points ``(N, 3)`` in C [m] (in front only)."""
        return self.to_pixels(self.normalized(points_C))

    def visibility(self, points_C: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Boolean masks ``(in_front, in_fov)`` of points ``(N, 3)`` in C.

        ``in_front``: ``Z > z_min``. ``in_fov``: in front and the pixel inside the image
        (borders included). Never raises on geometry.
        """
        P = as_matrix(points_C, (None, 3), "points_C")
        return self._masks(P)

    def check_visible(self, points_C: ArrayLike) -> np.ndarray:
        """Return the normalized coordinates ``(N, 2)`` of points in C, or raise
        :class:`TargetNotVisibleError` listing the points behind the camera and those
        outside the field of view."""
        P = as_matrix(points_C, (None, 3), "points_C")
        return self.normalized_visible(P)

    # ------------------------------------------------------------------ fast paths (arrays already checked)
    def normalized_visible(self, P: np.ndarray) -> np.ndarray:
        """As :meth:`check_visible`, for a float ``(N, 3)`` array already validated."""
        if P.shape[0] and P[:, 2].min() > self.z_min:
            xy = P[:, :2] / P[:, 2:3]
            x_lo, x_hi, y_lo, y_hi = self._bounds  # type: ignore[attr-defined]
            # the few points of a target compared as Python floats (a NaN fails, as in the masks below)
            if all(x_lo <= x <= x_hi and y_lo <= y <= y_hi for x, y in xy.tolist()):
                return xy
        in_front, in_fov = self._masks(P)
        behind = np.flatnonzero(~in_front)
        outside = np.flatnonzero(in_front & ~in_fov)
        if not behind.size and not outside.size:  # only for an empty set of points
            return P[:, :2] / P[:, 2:3]
        parts = []
        if behind.size:
            parts.append(f"points {behind.tolist()} are behind the camera (z_C <= z_min = {self.z_min} m)")
        if outside.size:
            parts.append(f"points {outside.tolist()} are outside the field of view")
        raise TargetNotVisibleError("target not visible: " + "; ".join(parts), behind, outside)

    def _check_in_front(self, z: np.ndarray) -> None:
        if not np.all(z > self.z_min):
            behind = np.flatnonzero(~(z > self.z_min))
            raise TargetNotVisibleError(
                f"points {behind.tolist()} are behind the camera (z_C <= z_min = {self.z_min} m)", behind
            )

    def _masks(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = P[:, 2]
        in_front = z > self.z_min
        safe_z = np.where(in_front, z, 1.0)
        x = P[:, 0] / safe_z
        y = P[:, 1] / safe_z
        x_lo, x_hi, y_lo, y_hi = self.normalized_bounds
        in_fov = in_front & (x >= x_lo) & (x <= x_hi) & (y >= y_lo) & (y <= y_hi)
        return in_front, in_fov
