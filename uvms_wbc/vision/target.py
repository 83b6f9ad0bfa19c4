"""Planar visual target: N >= 4 points on a plane, and the plane's virtual-camera axes.

The target lies on a plane given by its points and a unit normal ``n_I`` in I, pointing
*into* the wall, i.e. away from the side the camera looks from. The virtual camera A
(:mod:`uvms_wbc.vision.reprojection`) takes ``z_A = n_I``, and its in-plane axes from a
hint vector ``h`` (in I)::

    x_A = (h - (h . n) n) / |h - (h . n) n|,   y_A = z_A x x_A,   z_A = n,
    R_I_A = [x_A  y_A  z_A]   (columns; constant for a fixed plane).

Default hint: ``h = +z_I``; if the normal is within about 25 deg of ``+-z_I`` the default
falls back to ``h = +x_I``. For the paper's wall (plane x = x_e, ``n = +x_I``) this gives
``x_A = +z_I``, ``y_A = -y_I``. A hint passed explicitly must not be (nearly) parallel to
the normal.

Default pattern (:meth:`Target.square`): the 4 corners of a square of side 0.10 m centred
on a given point, listed counter-clockwise in A's image (x_A right, y_A down):
``(-s/2, -s/2), (s/2, -s/2), (s/2, s/2), (-s/2, s/2)``. Moments of discrete points need no
point matching, so 4 symmetric points suffice; an optional 5th point at ``(s/4, 3s/4)``
breaks the symmetry (useful to tell the target's orientation, not needed by the
moments). 0.10 m keeps every point within 45 deg of the optical axis over the Sec. 5.2
reference circle (see :mod:`uvms_wbc.vision.camera`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.validation import as_matrix, as_vector
from uvms_wbc.vision.exceptions import DegenerateTargetError

_MIN_POINTS = 4
_DISTINCT_TOL = 1e-6  # [m] points closer than this count as one
_PLANE_TOL = 1e-6  # [m] largest distance of a point from the plane
_COLLINEAR_TOL = 1e-6  # smallest / largest singular value of the centred in-plane points
_DEFAULT_HINT_COS = 0.9  # |n . z_I| above this: use +x_I as the default hint
_HINT_PARALLEL_COS = 0.99  # |n . h| above this: an explicit hint is refused


def plane_axes(normal_I: ArrayLike, x_axis_hint_I: ArrayLike | None = None) -> np.ndarray:
    """``R_I_A`` (3, 3): axes of the virtual camera A for a plane of unit normal ``normal_I``.

    Columns ``x_A, y_A, z_A`` in I, with ``z_A`` = the normal (into the wall) and ``x_A`` the
    normalized projection of the hint on the plane (module doc for the default hint).
    """
    n = as_vector(normal_I, 3, "normal_I")
    norm = float(np.linalg.norm(n))
    if norm < 1e-12:
        raise DegenerateTargetError("normal_I must be a non-zero vector")
    n = n / norm
    if x_axis_hint_I is None:
        h = np.array([0.0, 0.0, 1.0]) if abs(n[2]) <= _DEFAULT_HINT_COS else np.array([1.0, 0.0, 0.0])
    else:
        h = as_vector(x_axis_hint_I, 3, "x_axis_hint_I")
        h_norm = float(np.linalg.norm(h))
        if h_norm < 1e-12 or abs(float(h @ n)) / h_norm > _HINT_PARALLEL_COS:
            raise DegenerateTargetError(
                f"x_axis_hint_I {h.tolist()} is zero or (nearly) parallel to the normal {n.tolist()}"
            )
    x = h - (h @ n) * n
    x /= np.linalg.norm(x)
    y = np.cross(n, x)
    return np.column_stack((x, y, n))


class Target:
    """N >= 4 coplanar points in I and the axes of their plane.

    Args:
        points_I: target points in I [m], shape (N, 3), N >= 4, on one plane.
        normal_I: plane normal in I (normalized here), pointing into the wall.
        x_axis_hint_I: optional vector fixing A's in-plane x axis (module doc).

    Raises:
        DegenerateTargetError: fewer than 4 points, fewer than 3 distinct points, all
            collinear, points off the plane (> 1e-6 m), or a bad hint.
    """

    def __init__(
        self, points_I: ArrayLike, normal_I: ArrayLike, x_axis_hint_I: ArrayLike | None = None
    ) -> None:
        P = as_matrix(points_I, (None, 3), "points_I").copy()
        if P.shape[0] < _MIN_POINTS:
            raise DegenerateTargetError(f"a target needs at least {_MIN_POINTS} points, got {P.shape[0]}")
        R_I_A = plane_axes(normal_I, x_axis_hint_I)
        n = R_I_A[:, 2]
        centroid = P.mean(axis=0)
        local = (P - centroid) @ R_I_A  # coordinates in A's axes, relative to the centroid
        # Distance of each point from the plane through the median offset, so a single
        # stray point is the one named.
        heights = local[:, 2] - np.median(local[:, 2])
        off_plane = np.flatnonzero(np.abs(heights) > _PLANE_TOL)
        if off_plane.size:
            raise DegenerateTargetError(
                f"target points {off_plane.tolist()} are off the plane of normal {n.tolist()} "
                f"(largest distance {np.abs(heights).max():.3g} m)"
            )
        planar = local[:, :2]
        dist = np.linalg.norm(planar[:, None, :] - planar[None, :, :], axis=-1)
        duplicate = np.triu(dist <= _DISTINCT_TOL, k=1).any(axis=0)  # a point matching an earlier one
        n_distinct = int(P.shape[0] - np.count_nonzero(duplicate))
        if n_distinct < 3:
            raise DegenerateTargetError(f"a target needs at least 3 distinct points, got {n_distinct}")
        sv = np.linalg.svd(planar, compute_uv=False)
        if sv[1] <= _COLLINEAR_TOL * sv[0]:
            raise DegenerateTargetError("the target points are collinear")
        self._points_I = P
        self._points_I.setflags(write=False)
        self._R_I_A = R_I_A
        self._R_I_A.setflags(write=False)
        self._centroid_I = centroid
        self._centroid_I.setflags(write=False)
        self._planar = np.ascontiguousarray(planar)
        self._planar.setflags(write=False)

    @classmethod
    def square(
        cls,
        center_I: ArrayLike,
        normal_I: ArrayLike,
        side: float = 0.10,
        x_axis_hint_I: ArrayLike | None = None,
        extra_point: bool = False,
    ) -> Target:
        """The default pattern: a square of side ``side`` [m] centred at ``center_I`` (module doc)."""
        c = as_vector(center_I, 3, "center_I")
        side = float(side)
        if not np.isfinite(side) or side <= 0.0:
            raise DegenerateTargetError(f"side must be > 0, got {side}")
        R_I_A = plane_axes(normal_I, x_axis_hint_I)
        h = 0.5 * side
        planar = [(-h, -h), (h, -h), (h, h), (-h, h)]
        if extra_point:
            planar.append((0.25 * side, 0.75 * side))
        xy = np.array(planar)
        points = c + xy[:, 0:1] * R_I_A[:, 0] + xy[:, 1:2] * R_I_A[:, 1]
        return cls(points, R_I_A[:, 2], R_I_A[:, 0])

    @property
    def points_I(self) -> np.ndarray:
        """Target points in I [m], shape (N, 3), read-only."""
        return self._points_I

    @property
    def n_points(self) -> int:
        """Number of points N."""
        return int(self._points_I.shape[0])

    @property
    def normal_I(self) -> np.ndarray:
        """Unit plane normal in I, pointing into the wall (= z_A), read-only."""
        return self._R_I_A[:, 2]

    @property
    def centroid_I(self) -> np.ndarray:
        """Mean of the points in I [m], read-only; it lies on the plane."""
        return self._centroid_I

    @property
    def R_I_A(self) -> np.ndarray:
        """Axes of the virtual camera A in I (maps A coordinates to I), read-only."""
        return self._R_I_A

    @property
    def planar_points(self) -> np.ndarray:
        """In-plane coordinates (along x_A, y_A) of the points relative to the centroid [m], (N, 2)."""
        return self._planar

    def depth(self, p_I: ArrayLike) -> float:
        """Distance [m] from a point in I to the plane along the normal, positive on the
        viewing side: ``n . (centroid - p)``."""
        p = as_vector(p_I, 3, "p_I")
        return float(self.normal_I @ (self._centroid_I - p))

    def __repr__(self) -> str:
        c, n = self._centroid_I.tolist(), self.normal_I.tolist()
        return f"Target(n_points={self.n_points}, centroid_I={c}, normal_I={n})"
