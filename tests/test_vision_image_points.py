"""Real-camera image points and their interaction matrix (field-of-view task)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.vision import (
    CameraMount,
    PinholeCamera,
    Target,
    TargetNotVisibleError,
    image_centroid,
    image_centroid_jacobian,
    image_jacobian,
    image_point_jacobian,
    image_points,
    points_in_camera,
)

TARGET = Target.square([1.14, 0.0, 0.0], [1.0, 0.0, 0.0], side=0.15)
CAMERA = PinholeCamera.default()


def _pose(rng: np.random.Generator) -> pin.SE3:
    R = TARGET.R_I_A @ pin.utils.rpyToMatrix(*rng.uniform(-0.3, 0.3, size=3))
    return pin.SE3(R, np.array([rng.uniform(0.5, 0.8), *rng.uniform(-0.1, 0.1, 2)]))


def _rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12))


def test_image_points_are_normalized_coordinates() -> None:
    T = _pose(np.random.default_rng(0))
    P_C = points_in_camera(T, TARGET)
    np.testing.assert_allclose(P_C, [T.actInv(p) for p in TARGET.points_I], atol=1e-12)
    np.testing.assert_allclose(image_points(T, TARGET, CAMERA), P_C[:, :2] / P_C[:, 2:3])
    np.testing.assert_allclose(image_centroid(T, TARGET, CAMERA), (P_C[:, :2] / P_C[:, 2:3]).mean(axis=0))


@pytest.mark.parametrize("seed", range(4))
def test_point_jacobian_matches_finite_differences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    T = _pose(rng)
    L = image_point_jacobian(T, TARGET, CAMERA)
    Lg = image_centroid_jacobian(T, TARGET, CAMERA)
    assert L.shape == (8, 6) and Lg.shape == (2, 6)
    h = 1e-6
    for _ in range(4):
        v_C = rng.normal(size=6)
        Tp, Tm = T * pin.exp6(v_C * h), T * pin.exp6(-v_C * h)
        fd = (image_points(Tp, TARGET, CAMERA) - image_points(Tm, TARGET, CAMERA)).ravel() / (2 * h)
        assert _rel_err(L @ v_C, fd) <= 1e-6
        fd_g = (image_centroid(Tp, TARGET, CAMERA) - image_centroid(Tm, TARGET, CAMERA)) / (2 * h)
        assert _rel_err(Lg @ v_C, fd_g) <= 1e-6


def test_chain_through_end_effector_jacobian() -> None:
    rng = np.random.default_rng(11)
    mount = CameraMount([0.08, 0.0, 0.0], pin.exp3(rng.normal(scale=0.1, size=3)))
    T_I_E = _pose(rng) * mount.T_E_C.inverse()
    J_E = rng.normal(size=(6, 12))
    T_I_C = mount.camera_pose(T_I_E)
    J = image_jacobian(T_I_C, TARGET, CAMERA, J_E, mount)
    assert J.shape == (8, 12)
    zeta = rng.normal(size=12)
    h = 1e-6
    xp = image_points(mount.camera_pose(T_I_E * pin.exp6(J_E @ zeta * h)), TARGET, CAMERA)
    xm = image_points(mount.camera_pose(T_I_E * pin.exp6(-J_E @ zeta * h)), TARGET, CAMERA)
    assert _rel_err(J @ zeta, (xp - xm).ravel() / (2 * h)) <= 1e-6


def test_outside_points_only_raise_when_required() -> None:
    # camera turned 60 deg about its y axis: the target (about 0 deg in A) sits near x = -tan 60 deg
    T = pin.SE3(TARGET.R_I_A @ pin.utils.rpyToMatrix(0.0, np.radians(60.0), 0.0), np.array([0.64, 0.0, 0.0]))
    xy = image_points(T, TARGET, CAMERA)
    assert np.all(xy[:, 0] < CAMERA.normalized_bounds[0])  # all left of the image
    with pytest.raises(TargetNotVisibleError) as info:
        image_points(T, TARGET, CAMERA, require_in_fov=True)
    assert info.value.outside == (0, 1, 2, 3)


def test_points_behind_always_raise() -> None:
    T = pin.SE3(TARGET.R_I_A @ pin.utils.rpyToMatrix(0.0, np.pi, 0.0), np.array([0.64, 0.0, 0.0]))
    with pytest.raises(TargetNotVisibleError, match="behind"):
        image_points(T, TARGET, CAMERA)
    with pytest.raises(TargetNotVisibleError, match="behind"):
        image_point_jacobian(T, TARGET, CAMERA)
