"""Visual features s_a = [x_n, y_n, a_n] and their Jacobians, against finite differences."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uvms_wbc.exceptions import NonFiniteError, ShapeError
from uvms_wbc.vision import (
    L_A,
    CameraMount,
    PinholeCamera,
    Target,
    TargetNotVisibleError,
    desired_area,
    feature_jacobian,
    feature_jacobian_camera,
    features,
    features_from_image,
    image_points,
    rotation_camera_to_virtual,
)

X_WALL = 1.14
TARGET = Target.square([X_WALL, 0.03, -0.02], [1.0, 0.0, 0.0], side=0.1)
CAMERA = PinholeCamera.default()
Z_STAR = 0.3516
A_STAR = desired_area(TARGET, Z_STAR)


def _camera_pose(rpy: tuple[float, float, float], p: tuple[float, float, float]) -> pin.SE3:
    """Camera aligned with A (looking into the wall), turned by rpy about its own axes, at p in I."""
    return pin.SE3(TARGET.R_I_A @ pin.utils.rpyToMatrix(*rpy), np.array(p, dtype=float))


def _s(T: pin.SE3, offset: np.ndarray | None = None) -> np.ndarray:
    return features(T, TARGET, CAMERA, A_STAR, Z_STAR, offset)


def _rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12))


def test_a_n_is_the_distance_to_the_wall() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        p = (rng.uniform(0.4, 0.9), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1))
        T = _camera_pose(tuple(rng.uniform(-0.3, 0.3, size=3)), p)
        assert _s(T)[2] == pytest.approx(X_WALL - p[0], rel=1e-12)


def test_features_are_the_centroid_offset_in_A() -> None:
    T = _camera_pose((0.1, -0.2, 0.3), (0.6, 0.05, 0.04))
    expected = TARGET.R_I_A.T @ (TARGET.centroid_I - T.translation)
    np.testing.assert_allclose(_s(T), expected, atol=1e-12)


@pytest.mark.parametrize("rpy", [(0.4, 0.0, 0.0), (0.0, -0.4, 0.0), (0.0, 0.0, 2.0), (0.25, -0.3, 0.9)])
def test_rotation_about_the_camera_centre_leaves_features_unchanged(rpy: tuple[float, float, float]) -> None:
    p = (0.64, 0.0, 0.01)
    np.testing.assert_allclose(_s(_camera_pose(rpy, p)), _s(_camera_pose((0, 0, 0), p)), atol=1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_translation_along_an_A_axis_changes_one_feature(axis: int) -> None:
    rpy = (0.2, -0.1, 0.7)  # the camera itself is tilted: the decoupling is along A, not C
    T0 = _camera_pose(rpy, (0.64, 0.0, 0.01))
    step = 0.03
    T1 = pin.SE3(T0.rotation, T0.translation + step * TARGET.R_I_A[:, axis])
    ds = _s(T1) - _s(T0)
    expected = np.zeros(3)
    expected[axis] = -step  # moving the camera along +axis decreases that feature
    np.testing.assert_allclose(ds, expected, atol=1e-12)


def test_sign_of_L_a() -> None:
    np.testing.assert_array_equal(L_A, -np.hstack((np.eye(3), np.zeros((3, 3)))))
    T = _camera_pose((0.0, 0.0, 0.0), (0.64, 0.0, 0.0))  # C aligned with A
    np.testing.assert_allclose(feature_jacobian_camera(T, TARGET), L_A, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_camera_jacobian_matches_finite_differences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    T = _camera_pose(tuple(rng.uniform(-0.4, 0.4, size=3)), (rng.uniform(0.5, 0.8), *rng.uniform(-0.1, 0.1, 2)))
    L = feature_jacobian_camera(T, TARGET)
    assert L.shape == (3, 6)
    np.testing.assert_allclose(L[:, 3:], 0.0)
    h = 1e-6
    for _ in range(5):
        v_C = rng.normal(size=6)
        fd = (_s(T * pin.exp6(v_C * h)) - _s(T * pin.exp6(-v_C * h))) / (2 * h)
        assert _rel_err(L @ v_C, fd) <= 1e-6


@pytest.mark.parametrize("seed", range(4))
def test_chain_through_an_end_effector_jacobian_matches_finite_differences(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    mount = CameraMount(rng.normal(scale=0.1, size=3), pin.exp3(rng.normal(scale=0.2, size=3)))
    T_I_C_wanted = _camera_pose(tuple(rng.uniform(-0.3, 0.3, size=3)), (0.6, *rng.uniform(-0.05, 0.05, 2)))
    T_I_E = T_I_C_wanted * mount.T_E_C.inverse()
    J_E = rng.normal(size=(6, 12))  # any LOCAL end-effector Jacobian
    T_I_C = mount.camera_pose(T_I_E)
    J_sa = feature_jacobian(T_I_C, TARGET, J_E, mount)
    assert J_sa.shape == (3, 12)
    h = 1e-6
    for _ in range(3):
        zeta = rng.normal(size=12)
        v_E = J_E @ zeta
        sp = _s(mount.camera_pose(T_I_E * pin.exp6(v_E * h)))
        sm = _s(mount.camera_pose(T_I_E * pin.exp6(-v_E * h)))
        assert _rel_err(J_sa @ zeta, (sp - sm) / (2 * h)) <= 1e-6


def test_offset_shifts_tangential_features_only() -> None:
    T = _camera_pose((0.1, 0.0, 0.0), (0.7, 0.03, -0.02))  # target on the optical axis of A
    s0 = _s(T)
    np.testing.assert_allclose(s0[:2], 0.0, atol=1e-12)
    s1 = _s(T, offset=np.array([0.86, 0.74]))
    np.testing.assert_allclose(s1, [0.86, 0.74, s0[2]], atol=1e-12)
    with pytest.raises(ShapeError):
        _s(T, offset=np.zeros(3))


def test_features_from_measured_image_points_agree() -> None:
    T = _camera_pose((0.2, 0.1, -0.3), (0.6, 0.0, 0.05))
    xy = image_points(T, TARGET, CAMERA)
    R_A_C = rotation_camera_to_virtual(TARGET.R_I_A, T.rotation)
    np.testing.assert_allclose(features_from_image(xy, R_A_C, A_STAR, Z_STAR), _s(T), atol=1e-12)


def test_point_behind_the_camera_is_named() -> None:
    # camera 0.1 m from the wall, turned 80 deg: part of the target falls behind it
    T = _camera_pose((0.0, math.radians(80.0), 0.0), (X_WALL - 0.01, 0.03, -0.02))
    with pytest.raises(TargetNotVisibleError, match="behind") as info:
        _s(T)
    assert len(info.value.behind) > 0
    assert all(0 <= i < 4 for i in info.value.behind)


def test_points_outside_the_field_of_view_are_named() -> None:
    # target at 0.3 m, shifted sideways so only the two far-side points leave the image
    x_hi = CAMERA.normalized_bounds[1]
    depth = 0.3
    shift = x_hi * depth - 0.02  # centroid 0.02 m inside the edge along x_A: corners at +-0.05 straddle it
    p = TARGET.centroid_I - depth * TARGET.R_I_A[:, 2] - shift * TARGET.R_I_A[:, 0]
    T = pin.SE3(TARGET.R_I_A, p)
    with pytest.raises(TargetNotVisibleError, match="outside the field of view") as info:
        _s(T)
    assert info.value.outside == (1, 2)  # the corners at +s/2 along x_A
    assert info.value.behind == ()


def test_camera_beyond_the_wall_is_reported() -> None:
    T = pin.SE3(TARGET.R_I_A @ pin.utils.rpyToMatrix(0.0, math.pi, 0.0), np.array([1.5, 0.03, -0.02]))
    with pytest.raises(TargetNotVisibleError, match="far side"):
        _s(T)


@settings(max_examples=60, deadline=None)
@given(
    rpy=st.tuples(*[st.floats(-math.pi, math.pi)] * 3),
    p=st.tuples(st.floats(0.0, 1.6), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)),
)
def test_never_a_nan_feature(rpy: tuple[float, float, float], p: tuple[float, float, float]) -> None:
    try:
        s = _s(_camera_pose(rpy, p))
    except TargetNotVisibleError:
        return
    assert np.all(np.isfinite(s))
    assert s[2] > 0.0


def test_never_a_nan_feature_near_the_field_of_view_border() -> None:
    rng = np.random.default_rng(21)
    seen = hidden = 0
    for _ in range(1500):
        T = _camera_pose(tuple(rng.uniform(-1.2, 1.2, size=3)), (rng.uniform(0.9, 1.2), *rng.uniform(-0.3, 0.3, 2)))
        try:
            s = _s(T)
        except TargetNotVisibleError as err:
            hidden += 1
            assert err.behind or err.outside or "far side" in str(err)
            continue
        seen += 1
        assert np.all(np.isfinite(s)) and s[2] > 0.0
    assert seen > 50 and hidden > 50  # both branches exercised


def test_bad_inputs() -> None:
    T = _camera_pose((0, 0, 0), (0.6, 0, 0))
    with pytest.raises(NonFiniteError):
        features((np.eye(3), [math.nan, 0.0, 0.0]), TARGET, CAMERA, A_STAR, Z_STAR)
    bad = pin.SE3(T)
    bad.translation = np.array([0.6, math.inf, 0.0])
    with pytest.raises(NonFiniteError):
        features(bad, TARGET, CAMERA, A_STAR, Z_STAR)
    with pytest.raises(ShapeError):
        features((np.eye(3), [0.6, 0.0]), TARGET, CAMERA, A_STAR, Z_STAR)
    with pytest.raises(ShapeError):
        features(np.eye(4), TARGET, CAMERA, A_STAR, Z_STAR)
    with pytest.raises(NonFiniteError):
        features(T, TARGET, CAMERA, math.nan, Z_STAR)
    with pytest.raises(ShapeError):
        feature_jacobian(T, TARGET, np.zeros((5, 12)), CameraMount())
    with pytest.raises(NonFiniteError):
        feature_jacobian(T, TARGET, np.full((6, 12), math.nan), CameraMount())


def test_the_offset_shifts_only_the_tangential_features():
    from uvms_wbc.vision.features import features_from_image

    xy = np.array([[0.1, 0.2], [-0.1, 0.2], [-0.1, -0.05], [0.1, -0.05]])
    R = np.eye(3)
    plain = features_from_image(xy, R, 0.35, 0.35)
    shifted = features_from_image(xy, R, 0.35, 0.35, offset=[0.86, 0.74])
    np.testing.assert_allclose(shifted - plain, [0.86, 0.74, 0.0], atol=1e-15)
