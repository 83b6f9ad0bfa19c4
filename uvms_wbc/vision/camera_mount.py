"""The camera's fixed mount on the end-effector: the transform E -> C and the twist map J_e^c.

The camera frame C is rigidly attached to the end-effector frame E: its origin sits at
``l_c`` [m] (coordinates in E) and its axes are ``R_E_C`` (maps C coordinates to E).
So ``T_I_C = T_I_E * T_E_C`` with ``T_E_C = (R_E_C, l_c)``.

Twists are Pinocchio LOCAL: ``v_E = (v, w)`` is E's linear velocity (of E's origin) and
angular velocity, both in E coordinates; likewise ``v_C`` in C. For the rigid mount

    v_C = J_e^c v_E,   J_e^c = [[R_E_C^T, -R_E_C^T S(l_c)],
                                [0,        R_E_C^T      ]],

since the camera origin moves at ``v + w x l_c = v - S(l_c) w`` (in E), re-expressed in C.
With ``R_E_C = I`` this is the paper's (13), ``[[I, -S(l_c)], [0, I]]``. It equals
Pinocchio's ``T_E_C.toActionMatrixInverse()`` (tested against finite differences of poses).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.validation import as_matrix, as_vector
from uvms_wbc.vision._geometry import Pose, is_rotation, pose_arrays, skew


class CameraMount:
    """Fixed transform from the end-effector frame E to the camera frame C.

    Args:
        l_c_E: camera origin in E [m], shape (3,).
        R_E_C: camera axes in E (maps C coordinates to E), shape (3, 3); identity means
            the camera looks along E's z axis with its x, y along E's x, y.
    """

    def __init__(self, l_c_E: ArrayLike = (0.08, 0.0, 0.0), R_E_C: ArrayLike | None = None) -> None:
        self._l_c_E = as_vector(l_c_E, 3, "l_c_E").copy()
        R = np.eye(3) if R_E_C is None else as_matrix(R_E_C, (3, 3), "R_E_C").copy()
        if not is_rotation(R):
            raise ParameterError("R_E_C must be a rotation matrix (orthonormal, det +1)")
        self._R_E_C = R
        self._T_E_C = pin.SE3(R, self._l_c_E)
        Rt = R.T
        J = np.zeros((6, 6))
        J[:3, :3] = Rt
        J[:3, 3:] = -Rt @ skew(self._l_c_E)
        J[3:, 3:] = Rt
        self._J_e_c = J
        self._J_e_c.setflags(write=False)

    @classmethod
    def from_quaternion(cls, l_c_E: ArrayLike, quat_E_C_wxyz: ArrayLike) -> CameraMount:
        """Mount from the offset [m] and the unit quaternion (w, x, y, z) of C's axes in E."""
        q = as_vector(quat_E_C_wxyz, 4, "quat_E_C_wxyz")
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > 1e-6:
            raise ParameterError(f"quat_E_C_wxyz must have unit norm, got norm {norm}")
        w, x, y, z = q / norm
        # pinocchio.Quaternion takes (w, x, y, z) as separate arguments.
        return cls(l_c_E, pin.Quaternion(w, x, y, z).toRotationMatrix())

    @property
    def l_c_E(self) -> np.ndarray:
        """Camera origin in E [m], shape (3,)."""
        return self._l_c_E.copy()

    @property
    def R_E_C(self) -> np.ndarray:
        """Rotation of C in E (maps C coordinates to E), shape (3, 3)."""
        return self._R_E_C.copy()

    @property
    def T_E_C(self) -> pin.SE3:
        """Pose of C in E."""
        return pin.SE3(self._T_E_C)

    @property
    def twist_matrix(self) -> np.ndarray:
        """``J_e^c`` (6, 6), read-only: ``v_C = J_e^c v_E`` (LOCAL twists, linear first)."""
        return self._J_e_c

    def camera_pose(self, T_I_E: Pose) -> pin.SE3:
        """Pose of the camera in I, ``T_I_C = T_I_E * T_E_C``."""
        R_I_E, p_I_E = pose_arrays(T_I_E, "T_I_E")
        return pin.SE3(R_I_E @ self._R_E_C, p_I_E + R_I_E @ self._l_c_E)

    def camera_twist(self, v_E: ArrayLike) -> np.ndarray:
        """Camera twist ``v_C`` (6,) in C from the end-effector twist ``v_E`` (6,) in E."""
        return self._J_e_c @ as_vector(v_E, 6, "v_E")

    def camera_jacobian(self, J_E: ArrayLike) -> np.ndarray:
        """Camera Jacobian ``J_e^c J_E`` (6, nv) from E's LOCAL Jacobian ``J_E`` (6, nv)."""
        return self._J_e_c @ as_matrix(J_E, (6, None), "J_E")

    def __repr__(self) -> str:
        return f"CameraMount(l_c_E={self._l_c_E.tolist()}, R_E_C={self._R_E_C.tolist()})"
