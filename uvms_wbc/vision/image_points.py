"""Target points in the *real* camera image and their interaction matrix (field-of-view task).

For the field-of-view task (paper Sec. 3.1.5) the constrained quantities are the normalized
image coordinates ``(x_i, y_i) = (X_i / Z_i, Y_i / Z_i)`` of the target points in C (bounds:
:attr:`PinholeCamera.normalized_bounds`), or of their mean (the image centroid).

For a static point and the camera twist ``v_C = (v, w)`` (LOCAL, in C), the classic point
interaction matrix (Chaumette & Hutchinson 2006) gives ``d/dt (x, y) = L_i v_C`` with

    L_i = [[-1/Z,  0,   x/Z,  x y,     -(1 + x^2),  y],
           [ 0,   -1/Z, y/Z,  1 + y^2, -x y,       -x]].

:func:`image_point_jacobian` stacks them as rows ``x_0, y_0, x_1, y_1, ...`` (2N, 6).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.validation import as_matrix
from uvms_wbc.vision._geometry import Pose, pose_arrays
from uvms_wbc.vision.camera import PinholeCamera
from uvms_wbc.vision.camera_mount import CameraMount
from uvms_wbc.vision.target import Target


def points_in_camera(T_I_C: Pose, target: Target) -> np.ndarray:
    """Target points in C [m], shape (N, 3): ``P_C = R_I_C^T (P_I - p_I_C)``."""
    R_I_C, p_I_C = pose_arrays(T_I_C, "T_I_C")
    return (target.points_I - p_I_C) @ R_I_C


def image_points(
    T_I_C: Pose, target: Target, camera: PinholeCamera, require_in_fov: bool = False
) -> np.ndarray:
    """Normalized image coordinates (N, 2) [-] of the target points in the real camera C.

    Raises :class:`~uvms_wbc.vision.exceptions.TargetNotVisibleError` naming the points behind
    the camera (always) or outside the image (only if ``require_in_fov``; the field-of-view
    task needs the coordinates of points that have crossed the border, to bring them back).
    """
    P_C = points_in_camera(T_I_C, target)
    if require_in_fov:
        return camera.normalized_visible(P_C)
    return camera.normalized(P_C)


def image_point_jacobian(T_I_C: Pose, target: Target, camera: PinholeCamera) -> np.ndarray:
    """Stacked point interaction matrices (2N, 6): ``d/dt [x_0, y_0, ...] = L v_C`` (module doc).

    Raises :class:`~uvms_wbc.vision.exceptions.TargetNotVisibleError` for points behind the camera.
    """
    P_C = points_in_camera(T_I_C, target)
    xy = camera.normalized(P_C)
    return point_interaction(xy, P_C[:, 2])


def image_centroid(
    T_I_C: Pose, target: Target, camera: PinholeCamera, require_in_fov: bool = False
) -> np.ndarray:
    """Mean (2,) [-] of the target points' normalized image coordinates in C."""
    return image_points(T_I_C, target, camera, require_in_fov).mean(axis=0)


def image_centroid_jacobian(T_I_C: Pose, target: Target, camera: PinholeCamera) -> np.ndarray:
    """Jacobian (2, 6) of :func:`image_centroid` w.r.t. ``v_C``: the mean of the point matrices."""
    L = image_point_jacobian(T_I_C, target, camera)
    return np.stack((L[0::2].mean(axis=0), L[1::2].mean(axis=0)))


def image_jacobian(
    T_I_C: Pose, target: Target, camera: PinholeCamera, J_E: ArrayLike, mount: CameraMount
) -> np.ndarray:
    """Image-point Jacobian (2N, nv) w.r.t. generalized velocities: ``L J_e^c J_E``.

    ``J_E`` (6, nv) is the end-effector LOCAL Jacobian, ``T_I_C = mount.camera_pose(T_I_E)``.
    """
    J = as_matrix(J_E, (6, None), "J_E")
    return (image_point_jacobian(T_I_C, target, camera) @ mount.twist_matrix) @ J


def point_interaction(xy: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The stacked interaction matrices (2N, 6) (module doc) of normalized points ``xy`` (N, 2) at depths ``z``
    (N,) [m] in C (float arrays, depths > 0: not checked). Built from Python floats: for the few points of a
    target, a handful of numpy calls per column would cost more than the arithmetic."""
    rows = []
    for (x, y), depth in zip(xy.tolist(), z.tolist(), strict=True):
        inv_z = 1.0 / depth
        rows.append((-inv_z, 0.0, x * inv_z, x * y, -(1.0 + x * x), y))
        rows.append((0.0, -inv_z, y * inv_z, 1.0 + y * y, -x * y, -x))
    return np.array(rows, dtype=float).reshape(-1, 6)
