"""Reprojection of image points onto the virtual camera A (paper Sec. 2.3, (10)).

The virtual camera A shares C's origin; its axes are the target plane's (``R_I_A``,
:func:`uvms_wbc.vision.target.plane_axes`): ``z_A`` along the plane normal into the wall,
``x_A, y_A`` in the plane. Its image plane is therefore always parallel to the target.

Rotation directions (naming: ``R_X_Y`` maps Y coordinates to X coordinates):

    R_A_C = R_I_A^T R_I_C      (the paper's R_C^A of (10))

maps a direction in C to the same direction in A. An image point of normalized coordinates
``(x_c, y_c)`` in C is the ray ``[x_c, y_c, 1]`` in C; in A it is ``r = R_A_C [x_c, y_c, 1]``
and its reprojected coordinates are ``p_a = (r_x / r_z, r_y / r_z)``. For a target point at
``P_A = (X_A, Y_A, Z_A)`` in A, ``p_a = (X_A / Z_A, Y_A / Z_A)`` and ``Z_A`` is the same for all
points: the camera's distance to the plane.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.validation import as_matrix
from uvms_wbc.vision.exceptions import TargetNotVisibleError

MIN_RAY_Z = 1e-9  # rays with r_z below this do not reach A's image plane in front


def rotation_camera_to_virtual(R_I_A: ArrayLike, R_I_C: ArrayLike) -> np.ndarray:
    """``R_A_C = R_I_A^T R_I_C`` (3, 3): maps C coordinates to A coordinates (paper's R_C^A)."""
    return as_matrix(R_I_A, (3, 3), "R_I_A").T @ as_matrix(R_I_C, (3, 3), "R_I_C")


def reproject(xy_C: ArrayLike, R_A_C: ArrayLike) -> np.ndarray:
    """Reprojected coordinates ``p_a`` (N, 2) [-] of normalized image points ``xy_C`` (N, 2) in C.

    ``r = R_A_C [x_c, y_c, 1]``, ``p_a = (r_x, r_y) / r_z``. Raises
    :class:`TargetNotVisibleError` naming the points whose ray has ``r_z <= 0`` (they do not
    lie in front of the virtual image plane: the camera is on the far side of the plane).
    """
    xy = as_matrix(xy_C, (None, 2), "xy_C")
    R = as_matrix(R_A_C, (3, 3), "R_A_C")
    return reproject_unchecked(xy, R)


def reproject_unchecked(xy: np.ndarray, R_A_C: np.ndarray) -> np.ndarray:
    """:func:`reproject` without the argument checks (float arrays of the right shapes)."""
    # r_i = R_A_C @ [x_i, y_i, 1]  for every row i, written as one product.
    r = xy @ R_A_C[:, :2].T + R_A_C[:, 2]
    rz = r[:, 2]
    if rz.size and not rz.min() > MIN_RAY_Z:        # (a NaN fails too)
        bad = np.flatnonzero(~(rz > MIN_RAY_Z))
        raise TargetNotVisibleError(
            f"points {bad.tolist()} do not reproject in front of the virtual camera "
            "(the camera is on the far side of the target plane)",
            behind=bad,
        )
    return r[:, :2] / rz[:, None]
