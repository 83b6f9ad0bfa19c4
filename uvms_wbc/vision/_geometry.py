"""Small private helpers shared by the vision modules: pose arguments and the skew matrix."""

from __future__ import annotations

import math
from typing import TypeAlias

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from uvms_wbc.exceptions import ShapeError
from uvms_wbc.validation import as_matrix, as_vector, check_finite

#: A rigid pose: a ``pinocchio.SE3`` or a pair ``(R, p)`` (3x3 rotation, 3-vector).
Pose: TypeAlias = pin.SE3 | tuple[ArrayLike, ArrayLike]


def pose_arrays(pose: Pose, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(R, p)`` float arrays of a pose given as ``pin.SE3`` or ``(R, p)``.

    Checks shapes and finiteness (not orthonormality, for speed: an ``SE3`` built by
    Pinocchio is a rotation by construction).
    """
    if isinstance(pose, pin.SE3):
        R = pose.rotation
        p = pose.translation
        # Fast test: a sum is finite iff every term is (rotations and positions cannot overflow).
        if not math.isfinite(R.sum() + p.sum()):
            check_finite(R, f"{name}.rotation")
            check_finite(p, f"{name}.translation")
        return R, p
    try:
        R_in, p_in = pose
    except (TypeError, ValueError):
        raise ShapeError(
            f"{name} must be a pinocchio.SE3 or a pair (R, p), got {type(pose).__name__}"
        ) from None
    return as_matrix(R_in, (3, 3), f"{name} rotation"), as_vector(p_in, 3, f"{name} translation")


def skew(v: np.ndarray) -> np.ndarray:
    """Skew matrix ``S(v)`` with ``S(v) w = v x w``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def is_rotation(R: np.ndarray, tol: float = 1e-6) -> bool:
    """True if ``R`` is orthonormal with determinant +1 (to ``tol``)."""
    return bool(np.allclose(R.T @ R, np.eye(3), atol=tol) and abs(np.linalg.det(R) - 1.0) < tol)
