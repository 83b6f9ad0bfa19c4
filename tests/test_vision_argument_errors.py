"""Bad arguments to the vision functions: each raises the package's error and names the argument at fault."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.exceptions import NonFiniteError, ParameterError, ShapeError, UvmsWbcError
from uvms_wbc.vision import (
    CameraMount,
    DegenerateTargetError,
    PinholeCamera,
    Target,
    centred_moments,
    desired_area,
    feature_jacobian,
    feature_jacobian_camera,
    features,
    features_from_image,
    image_jacobian,
    normalized_moments,
    plane_axes,
    points_in_camera,
    reproject,
    rotation_camera_to_virtual,
)

TARGET = Target.square([1.0, 0.0, 0.0], [1.0, 0.0, 0.0])
CAMERA = PinholeCamera.default()
MOUNT = CameraMount()
POSE = pin.SE3(TARGET.R_I_A, np.array([0.6, 0.0, 0.0]))
GOOD_PAIR = (TARGET.R_I_A, np.array([0.6, 0.0, 0.0]))
SQUARE = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
A_STAR = desired_area(TARGET, 0.4)

_NAN_P = pin.SE3(np.eye(3), np.array([0.0, math.nan, 0.0]))
_NAN_R = pin.SE3.Identity()
_NAN_R.rotation = np.full((3, 3), math.nan)

CASES = [
    # (call, error class, the name the message must carry)
    (lambda: centred_moments(np.zeros((3, 3))), ShapeError, "points"),
    (lambda: desired_area(TARGET, -1.0), ParameterError, "z_star"),
    (lambda: normalized_moments(np.zeros((4, 3)), 1.0, 1.0), ShapeError, "points_a"),
    (lambda: normalized_moments(SQUARE, -1.0, 1.0), ParameterError, "a_star"),
    (lambda: normalized_moments(SQUARE, 1.0, 0.0), ParameterError, "z_star"),
    (lambda: rotation_camera_to_virtual(np.eye(2), np.eye(3)), ShapeError, "R_I_A"),
    (lambda: rotation_camera_to_virtual(np.eye(3), np.eye(2)), ShapeError, "R_I_C"),
    (lambda: reproject(np.zeros((2, 3)), np.eye(3)), ShapeError, "xy_C"),
    (lambda: reproject(np.zeros((2, 2)), np.eye(2)), ShapeError, "R_A_C"),
    (lambda: features(_NAN_P, TARGET, CAMERA, A_STAR, 0.4), NonFiniteError, "T_I_C.translation"),
    (lambda: features(_NAN_R, TARGET, CAMERA, A_STAR, 0.4), NonFiniteError, "T_I_C.rotation"),
    (lambda: features((np.eye(2), np.zeros(3)), TARGET, CAMERA, A_STAR, 0.4), ShapeError, "T_I_C rotation"),
    (lambda: features((np.eye(3), np.zeros(2)), TARGET, CAMERA, A_STAR, 0.4), ShapeError, "T_I_C translation"),
    (lambda: features(POSE, TARGET, CAMERA, -A_STAR, 0.4), ParameterError, "a_star"),
    (lambda: features(POSE, TARGET, CAMERA, A_STAR, -0.4), ParameterError, "z_star"),
    (lambda: features(POSE, TARGET, CAMERA, A_STAR, 0.4, offset=[1.0, 2.0, 3.0]), ShapeError, "offset"),
    (lambda: features_from_image(np.zeros((4, 3)), np.eye(3), 1.0, 1.0), ShapeError, "xy_C"),
    (lambda: features_from_image(0.1 * SQUARE, np.eye(2), 1.0, 1.0), ShapeError, "R_A_C"),
    (lambda: features_from_image(0.1 * SQUARE, np.eye(3), -1.0, 1.0), ParameterError, "a_star"),
    (lambda: features_from_image(0.1 * SQUARE, np.eye(3), 1.0, -1.0), ParameterError, "z_star"),
    (lambda: features_from_image(0.1 * SQUARE, np.eye(3), 1.0, 1.0, offset=[1.0, 2.0, 3.0]), ShapeError, "offset"),
    (lambda: feature_jacobian(POSE, TARGET, np.zeros((5, 4)), MOUNT), ShapeError, "J_E"),
    (lambda: feature_jacobian_camera((np.eye(2), np.zeros(3)), TARGET), ShapeError, "T_I_C rotation"),
    (lambda: points_in_camera((np.eye(3), np.zeros(4)), TARGET), ShapeError, "T_I_C translation"),
    (lambda: image_jacobian(POSE, TARGET, CAMERA, np.zeros((5, 4)), MOUNT), ShapeError, "J_E"),
    (lambda: CAMERA.normalized(np.zeros((2, 2))), ShapeError, "points_C"),
    (lambda: CAMERA.visibility(np.zeros((2, 2))), ShapeError, "points_C"),
    (lambda: CAMERA.check_visible(np.zeros((2, 2))), ShapeError, "points_C"),
    (lambda: CAMERA.to_pixels(np.zeros((2, 3))), ShapeError, "xy"),
    (lambda: CAMERA.to_normalized(np.zeros((2, 3))), ShapeError, "uv"),
    (lambda: CameraMount(l_c_E=[0.1, 0.0]), ShapeError, "l_c_E"),
    (lambda: CameraMount(R_E_C=np.eye(2)), ShapeError, "R_E_C"),
    (lambda: CameraMount.from_quaternion([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]), ShapeError, "quat_E_C_wxyz"),
    (lambda: MOUNT.camera_pose((np.eye(3), np.zeros(2))), ShapeError, "T_I_E translation"),
    (lambda: MOUNT.camera_twist(np.zeros(5)), ShapeError, "v_E"),
    (lambda: MOUNT.camera_jacobian(np.zeros((5, 3))), ShapeError, "J_E"),
    (lambda: plane_axes([1.0, 0.0]), ShapeError, "normal_I"),
    (lambda: plane_axes([1.0, 0.0, 0.0], [0.0, 1.0]), ShapeError, "x_axis_hint_I"),
    (lambda: Target(np.zeros((4, 2)), [1.0, 0.0, 0.0]), ShapeError, "points_I"),
    (lambda: Target.square([1.0, 0.0], [1.0, 0.0, 0.0]), ShapeError, "center_I"),
    (lambda: TARGET.depth([0.0, 0.0]), ShapeError, "p_I"),
]


@pytest.mark.parametrize("call, error, name", CASES, ids=[f"{i}-{c[2]}" for i, c in enumerate(CASES)])
def test_a_bad_argument_raises_a_package_error_naming_it(call, error, name):
    with pytest.raises(error) as info:
        call()
    assert isinstance(info.value, UvmsWbcError)
    assert name in str(info.value)


def test_the_pose_pair_form_is_the_se3_form():
    assert np.array_equal(features(GOOD_PAIR, TARGET, CAMERA, A_STAR, 0.4), features(POSE, TARGET, CAMERA, A_STAR, 0.4))


@pytest.mark.parametrize("side", [-0.1, 0.0, math.nan, math.inf])
def test_a_square_needs_a_positive_finite_side(side):
    with pytest.raises(DegenerateTargetError, match="side"):
        Target.square([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], side=side)


def test_centred_moments_need_a_point_and_take_one():
    with pytest.raises(DegenerateTargetError):
        centred_moments(np.zeros((0, 2)))
    assert centred_moments([[0.3, -0.2]]) == (0.3, -0.2, 0.0, 0.0, 0.0)
