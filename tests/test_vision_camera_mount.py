"""Camera mount: T_E_C and the twist transform J_e^c against finite differences of poses."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.exceptions import ParameterError, ShapeError
from uvms_wbc.vision import CameraMount


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _fd_camera_twist(mount: CameraMount, T_I_E: pin.SE3, v_E: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central difference of the camera pose along the end-effector twist v_E (LOCAL)."""
    T0 = mount.camera_pose(T_I_E)
    Tp = mount.camera_pose(T_I_E * pin.exp6(v_E * h))
    Tm = mount.camera_pose(T_I_E * pin.exp6(-v_E * h))
    return (pin.log6(T0.actInv(Tp)).vector - pin.log6(T0.actInv(Tm)).vector) / (2 * h)


def test_identity_rotation_gives_paper_form() -> None:
    l_c = np.array([0.08, -0.02, 0.05])
    J = CameraMount(l_c).twist_matrix
    expected = np.block([[np.eye(3), -_skew(l_c)], [np.zeros((3, 3)), np.eye(3)]])
    np.testing.assert_allclose(J, expected)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_twist_matrix_matches_finite_differences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    R_E_C = pin.exp3(rng.normal(size=3))
    mount = CameraMount(rng.normal(scale=0.2, size=3), R_E_C)
    T_I_E = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
    for _ in range(5):
        v_E = rng.normal(size=6)
        expected = mount.camera_twist(v_E)
        fd = _fd_camera_twist(mount, T_I_E, v_E)
        assert np.linalg.norm(fd - expected) <= 1e-6 * np.linalg.norm(expected)


def test_twist_matrix_equals_pinocchio_action() -> None:
    mount = CameraMount([0.1, 0.2, -0.3], pin.utils.rpyToMatrix(0.3, -0.2, 1.0))
    np.testing.assert_allclose(mount.twist_matrix, mount.T_E_C.toActionMatrixInverse(), atol=1e-12)


def test_camera_pose_composes_mount() -> None:
    mount = CameraMount([0.08, 0.0, 0.0], pin.utils.rpyToMatrix(0.0, 0.0, math.pi / 2))
    T_I_E = pin.SE3(pin.utils.rpyToMatrix(0.1, 0.2, 0.3), np.array([1.0, 2.0, 3.0]))
    T_I_C = mount.camera_pose(T_I_E)
    assert T_I_C.isApprox(T_I_E * mount.T_E_C)
    # the camera origin is l_c in E
    np.testing.assert_allclose(T_I_E.actInv(T_I_C.translation), [0.08, 0.0, 0.0], atol=1e-12)
    # tuple pose gives the same
    assert mount.camera_pose((T_I_E.rotation, T_I_E.translation)).isApprox(T_I_C)


def test_camera_jacobian_is_product() -> None:
    rng = np.random.default_rng(7)
    mount = CameraMount(rng.normal(size=3), pin.exp3(rng.normal(size=3)))
    J_E = rng.normal(size=(6, 12))
    np.testing.assert_allclose(mount.camera_jacobian(J_E), mount.twist_matrix @ J_E)


def test_quaternion_is_w_first() -> None:
    s = math.sqrt(0.5)
    mount = CameraMount.from_quaternion([0, 0, 0], [s, 0.0, s, 0.0])  # 90 deg about y
    np.testing.assert_allclose(mount.R_E_C @ [0, 0, 1], [1, 0, 0], atol=1e-12)


def test_bad_mounts_are_refused() -> None:
    with pytest.raises(ParameterError):
        CameraMount([0, 0, 0], np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ParameterError):
        CameraMount([0, 0, 0], 2 * np.eye(3))
    with pytest.raises(ParameterError):
        CameraMount.from_quaternion([0, 0, 0], [1.0, 1.0, 0.0, 0.0])
    with pytest.raises(ShapeError):
        CameraMount([0, 0])
    with pytest.raises(ShapeError):
        CameraMount().camera_twist(np.zeros(5))
