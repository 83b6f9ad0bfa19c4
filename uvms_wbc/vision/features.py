"""Visual features ``s_a = [x_n, y_n, a_n]`` and their Jacobians (paper (10)-(14)).

Pipeline of :func:`features` for a camera pose ``T_I_C`` (C in I):

1. target points in C, ``P_C = R_I_C^T (P_I - p_I_C)``; visibility (in front, in the image);
2. normalized image coordinates ``(x_c, y_c) = (X_C / Z_C, Y_C / Z_C)``;
3. reprojection on A: ``r = R_A_C [x_c, y_c, 1]``, ``p_a = (r_x, r_y) / r_z``, ``R_A_C = R_I_A^T R_I_C``;
4. normalized moments of the ``p_a`` (:mod:`uvms_wbc.vision.moments`);
5. plus an optional constant tangential offset ``(o_x, o_y)`` added to ``(x_n, y_n)``.

Because A's image plane is parallel to the target, with ``a*`` from
:func:`~uvms_wbc.vision.moments.desired_area` at ``Z*`` the features are exactly

    s_a = R_A_I (p_g,I - p_I_C) + (o_x, o_y, 0)

(``p_g`` the target centroid): ``a_n`` is the camera's distance to the plane, ``(x_n, y_n)``
the centroid's offset from the camera along ``x_A, y_A`` [m]. Camera rotation leaves them
unchanged (the decoupling of the paper).

Jacobian, sign derived: for a static target ``d/dt s_a = -R_A_I d/dt p_I_C = -R_A_C v_C,lin``:

    d s_a / dt = L_a J_c^a v_C,   J_c^a = [[R_A_C, 0], [0, 0]],   L_a = -[I_3  0_3],

so ``L_a J_c^a = [-R_A_C, 0_3]`` (3, 6). The sign is negative because the features are the
target's coordinates relative to the camera: moving the camera along ``+x_A`` decreases
``x_n``; moving it towards the wall (``+z_A``) decreases ``a_n``. The paper prints ``L_a`` as
``[I 0]``; the sign follows from its feature definition, and ours is checked against
finite differences. The chain (14): ``J_sa = L_a J_c^a J_e^c J_E`` for an end-effector LOCAL
Jacobian ``J_E`` (6, nv).

Offset (docs/equations.md §5): with ``offset = (0.86, 0.74)`` the features read in the paper's
numbers (target on the optical axis at ``(x_n, y_n) = (0.86, 0.74)``), so the paper's
references apply unchanged. With ``offset = None`` the features are the geometric ones and the
scene subtracts ``(0.86, 0.74)`` from the paper's tangential references instead.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.validation import as_matrix, as_vector
from uvms_wbc.vision._geometry import Pose, pose_arrays
from uvms_wbc.vision.camera import PinholeCamera
from uvms_wbc.vision.camera_mount import CameraMount
from uvms_wbc.vision.exceptions import TargetNotVisibleError
from uvms_wbc.vision.moments import check_positive, normalized_moments_unchecked
from uvms_wbc.vision.reprojection import reproject_unchecked
from uvms_wbc.vision.target import Target

#: ``L_a`` (3, 6): the interaction matrix of the features w.r.t. A's twist (sign in module doc).
L_A = -np.hstack((np.eye(3), np.zeros((3, 3))))
L_A.setflags(write=False)


def features(
    T_I_C: Pose,
    target: Target,
    camera: PinholeCamera,
    a_star: float,
    z_star: float,
    offset: ArrayLike | None = None,
) -> np.ndarray:
    """Visual features ``[x_n, y_n, a_n]`` (3,) [m] of ``target`` seen from the camera pose ``T_I_C``.

    Args:
        T_I_C: camera pose in I (``pin.SE3`` or ``(R_I_C, p_I_C)``).
        target: the planar target.
        camera: intrinsics and field of view.
        a_star: ``a*``, from :func:`~uvms_wbc.vision.moments.desired_area` at ``z_star``.
        z_star: the desired depth ``Z*`` [m].
        offset: optional ``(o_x, o_y)`` [m] added to ``(x_n, y_n)`` (module doc).

    Raises:
        TargetNotVisibleError: a point is behind the camera or outside the image (the error
            lists which), or the camera is on the far side of the target plane.
    """
    R_I_C, p_I_C = pose_arrays(T_I_C, "T_I_C")
    off = None if offset is None else as_vector(offset, 2, "offset")
    return seen_features(R_I_C, p_I_C, target, camera, a_star, z_star, off)[0]


def seen_features(
    R_I_C: np.ndarray,
    p_I_C: np.ndarray,
    target: Target,
    camera: PinholeCamera,
    a_star: float,
    z_star: float,
    offset: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`features` from an already checked camera pose (float arrays ``R_I_C`` (3, 3), ``p_I_C`` (3,)) and
    ``offset`` (a float (2,) array or ``None``), with what it computes on the way: ``(s, xy_C, P_C, R_A_C)``, the
    features (3,), the normalized image points (N, 2) in C, the target points (N, 3) in C [m] and ``R_A_C``.
    Raises as :func:`features`."""
    a_star = check_positive(a_star, "a_star")
    z_star = check_positive(z_star, "z_star")
    depth = float(target.normal_I @ (target.centroid_I - p_I_C))
    if depth <= 0.0:
        raise TargetNotVisibleError(
            f"the camera is on the far side of the target plane (distance {depth:.4g} m along the normal)"
        )
    P_C = (target.points_I - p_I_C) @ R_I_C  # rows: R_I_C^T (P_I - p_I_C)
    xy_C = camera.normalized_visible(P_C)
    R_A_C = target.R_I_A.T @ R_I_C
    s = normalized_moments_unchecked(reproject_unchecked(xy_C, R_A_C), a_star, z_star)
    if offset is not None:
        s[:2] += offset
    return s, xy_C, P_C, R_A_C


def features_from_image(
    xy_C: ArrayLike,
    R_A_C: ArrayLike,
    a_star: float,
    z_star: float,
    offset: ArrayLike | None = None,
) -> np.ndarray:
    """Features ``[x_n, y_n, a_n]`` (3,) from measured normalized image points ``xy_C`` (N, 2).

    For image points that come from elsewhere (a detector, noisy measurements); ``R_A_C``
    (3, 3) maps C to A coordinates. No field-of-view check (the points were seen).
    """
    xy = as_matrix(xy_C, (None, 2), "xy_C")
    R = as_matrix(R_A_C, (3, 3), "R_A_C")
    s = normalized_moments_unchecked(
        reproject_unchecked(xy, R), check_positive(a_star, "a_star"), check_positive(z_star, "z_star")
    )
    if offset is not None:
        s[:2] += as_vector(offset, 2, "offset")
    return s


def feature_jacobian_camera(T_I_C: Pose, target: Target) -> np.ndarray:
    """``L_a J_c^a`` (3, 6) = ``[-R_A_C, 0]``: ``d s_a/dt = L v_C`` for the camera twist ``v_C``
    (LOCAL, in C, linear first). Defined for any pose; no visibility check."""
    R_I_C, _ = pose_arrays(T_I_C, "T_I_C")
    L = np.zeros((3, 6))
    L[:, :3] = -(target.R_I_A.T @ R_I_C)
    return L


def feature_jacobian(T_I_C: Pose, target: Target, J_E: ArrayLike, mount: CameraMount) -> np.ndarray:
    """``J_sa = L_a J_c^a J_e^c J_E`` (3, nv): feature rates per generalized velocity (paper (14)).

    ``J_E`` (6, nv) is the end-effector's LOCAL frame Jacobian (``v_E = J_E zeta``, in E);
    ``T_I_C`` is the camera pose (``mount.camera_pose(T_I_E)``). Rows: x_n, y_n, a_n.
    """
    J = as_matrix(J_E, (6, None), "J_E")
    L = feature_jacobian_camera(T_I_C, target)
    return (L[:, :3] @ mount.twist_matrix[:3, :]) @ J
