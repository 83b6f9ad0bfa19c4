"""The pinhole camera at the edges of its definition: image borders, the z_min plane, the principal point and
field-of-view ranges, the default camera in closed form, and the camera mount's inputs."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.vision import CameraMount, PinholeCamera, Target, TargetNotVisibleError, image_centroid, image_points

# fx = 100 px, cx = 50 px, width 100 px: the image spans x in [-0.5, 0.5] and y in [-0.25, 0.75] exactly
CAM = PinholeCamera(fx=100.0, fy=100.0, cx=50.0, cy=25.0, width=100.0, height=100.0, z_min=0.25)


def _inside_by_pixels(cam: PinholeCamera, P: np.ndarray) -> np.ndarray:
    """Reference: in front of z_min, and the pixel (u = fx X/Z + cx, v = fy Y/Z + cy) inside the image."""
    out = np.zeros(len(P), dtype=bool)
    for i, (X, Y, Z) in enumerate(P):
        if Z > cam.z_min:
            u, v = cam.fx * X / Z + cam.cx, cam.fy * Y / Z + cam.cy
            out[i] = 0.0 <= u <= cam.width and 0.0 <= v <= cam.height
    return out


def test_visibility_against_pixel_coordinates_on_random_points():
    rng = np.random.default_rng(4)
    P = np.column_stack((rng.uniform(-2, 2, 400), rng.uniform(-2, 2, 400), rng.uniform(-0.5, 3, 400)))
    in_front, in_fov = CAM.visibility(P)
    assert np.array_equal(in_front, P[:, 2] > CAM.z_min)
    assert np.array_equal(in_fov, _inside_by_pixels(CAM, P))
    assert 50 < in_fov.sum() < 350   # both kinds occur


@pytest.mark.parametrize("xy", [(-0.5, 0.0), (0.5, 0.0), (0.0, -0.25), (0.0, 0.75), (0.5, 0.75), (-0.5, -0.25)])
def test_a_point_on_the_image_border_is_visible(xy):
    z = 2.0
    P = np.array([[xy[0] * z, xy[1] * z, z], [0.0, 0.0, 1.0], [0.1, 0.1, 1.0]])
    assert CAM.visibility(P)[1].all()
    np.testing.assert_allclose(CAM.check_visible(P)[0], xy, rtol=0, atol=1e-15)


@pytest.mark.parametrize("xy", [(-0.5001, 0.0), (0.5001, 0.0), (0.0, -0.2501), (0.0, 0.7501)])
def test_a_point_just_past_the_border_is_named(xy):
    P = np.array([[0.0, 0.0, 1.0], [0.1, 0.1, 1.0], [0.0, 0.1, 1.0], [xy[0], xy[1], 1.0]])
    with pytest.raises(TargetNotVisibleError) as info:
        CAM.check_visible(P)
    assert list(info.value.outside) == [3] and list(info.value.behind) == []


def test_a_point_exactly_at_z_min_is_behind():
    P = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, CAM.z_min], [0.1, 0.0, 1.0]])
    assert CAM.visibility(P)[0].tolist() == [True, False, True]
    with pytest.raises(TargetNotVisibleError) as info:
        CAM.normalized(P)
    assert list(info.value.behind) == [1]
    with pytest.raises(TargetNotVisibleError) as info:
        CAM.check_visible(P)
    assert list(info.value.behind) == [1]


def test_no_points_give_no_coordinates():
    xy = CAM.check_visible(np.zeros((0, 3)))
    assert xy.shape == (0, 2)


def test_normalized_coordinates_are_x_over_z_and_y_over_z():
    P = np.array([[0.2, -0.1, 0.5], [1.0, 2.0, 4.0]])
    np.testing.assert_allclose(CAM.normalized(P), [[0.4, -0.2], [0.25, 0.5]], rtol=1e-15)


@pytest.mark.parametrize("cx, cy", [(0.0, 25.0), (100.0, 25.0), (50.0, 0.0), (50.0, 100.0)])
def test_the_principal_point_on_the_image_border_is_refused(cx, cy):
    with pytest.raises(ParameterError, match="principal point"):
        PinholeCamera(100.0, 100.0, cx, cy, 100.0, 100.0)


def test_a_principal_point_half_a_pixel_from_the_corner_is_accepted():
    cam = PinholeCamera(100.0, 100.0, 0.5, 0.5, 100.0, 100.0)
    assert cam.normalized_bounds == (-0.005, 0.995, -0.005, 0.995)


@pytest.mark.parametrize("h, v", [(0.0, None), (math.pi, None), (1.0, 0.0), (1.0, math.pi), (-0.5, None)])
def test_a_field_of_view_outside_zero_to_pi_is_refused(h, v):
    with pytest.raises(ParameterError, match="fov"):
        PinholeCamera.from_fov(h, v, 640.0, 480.0)


def test_from_fov_in_closed_form_for_narrow_and_wide_lenses():
    for h, v in [(0.5, 0.4), (0.2, 0.9), (3.0, 2.5)]:
        cam = PinholeCamera.from_fov(h, v, 640.0, 480.0, z_min=0.1)
        assert math.isclose(cam.h_fov, h, rel_tol=1e-12) and math.isclose(cam.v_fov, v, rel_tol=1e-12)
        assert math.isclose(cam.fx, 320.0 / math.tan(h / 2), rel_tol=1e-12)
        # z_min is the given one: a point at 0.05 m is behind, one at 0.15 m in front
        assert cam.visibility([[0.0, 0.0, 0.05], [0.0, 0.0, 0.15]])[0].tolist() == [False, True]
    square = PinholeCamera.from_fov(1.2, None, 640.0, 480.0)
    assert square.fy == square.fx


def test_the_default_camera_is_100_by_100_degrees_on_1024_px_square():
    cam = PinholeCamera.default()
    t = math.tan(math.radians(50.0))
    np.testing.assert_allclose(cam.normalized_bounds, (-t, t, -t, t), rtol=1e-12)
    # the optical axis hits the image centre; the 50 deg corner ray hits the far corner pixel
    np.testing.assert_allclose(cam.to_pixels([[0.0, 0.0], [t, t], [-t, -t]]), [[512, 512], [1024, 1024], [0, 0]],
                               atol=1e-9)
    assert cam.z_min == 0.02


def test_pixels_and_normalized_coordinates_are_inverse():
    xy = np.array([[0.1, -0.2], [-0.4, 0.7]])
    uv = CAM.to_pixels(xy)
    np.testing.assert_allclose(uv, [[60.0, 5.0], [10.0, 95.0]])
    np.testing.assert_allclose(CAM.to_normalized(uv), xy, atol=1e-15)


def test_the_image_centroid_by_default_includes_points_past_the_border():
    # the field-of-view task needs the coordinates of points that left the image, to bring them back
    target = Target.square([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], side=0.4)
    T = pin.SE3(target.R_I_A, np.array([0.8, 0.0, 0.0]))     # 0.2 m from the wall: corners at +-1 > tan 50 deg
    narrow = PinholeCamera.from_fov(math.radians(60.0), None, 100.0, 100.0)
    xy = image_points(T, target, narrow)
    assert np.abs(xy).max() > 0.6
    np.testing.assert_allclose(image_centroid(T, target, narrow), xy.mean(axis=0), atol=1e-15)
    with pytest.raises(TargetNotVisibleError):
        image_centroid(T, target, narrow, require_in_fov=True)


# ---------------------------------------------------------------------- the camera mount's inputs
def test_the_mount_accepts_a_rotation_given_to_seven_decimals():
    R = np.round(pin.utils.rpyToMatrix(0.3, -0.2, 0.5), 7)      # orthonormal to ~1e-7, as typed in a file
    np.testing.assert_array_equal(CameraMount(R_E_C=R).R_E_C, R)


@pytest.mark.parametrize("R", [1.001 * np.eye(3), np.diag([1.0, 1.0, -1.0]), np.eye(3) + 1e-4 * np.ones((3, 3))])
def test_the_mount_refuses_a_matrix_that_is_not_a_rotation(R):
    with pytest.raises(ParameterError, match="rotation"):
        CameraMount(R_E_C=R)


def test_a_nearly_unit_quaternion_gives_the_rotation_of_its_normalization():
    q = np.array([0.9, 0.1, -0.3, 0.2])
    q_unit = q / np.linalg.norm(q)
    R = pin.Quaternion(*q_unit).toRotationMatrix()
    mount = CameraMount.from_quaternion([0.0, 0.0, 0.0], q_unit * (1.0 + 8e-7))
    np.testing.assert_allclose(mount.R_E_C, R, rtol=0, atol=1e-13)
    with pytest.raises(ParameterError, match="unit norm"):
        CameraMount.from_quaternion([0.0, 0.0, 0.0], q_unit * 1.01)


def test_the_mount_twist_matrix_is_read_only():
    J = CameraMount().twist_matrix
    with pytest.raises(ValueError):
        J[0, 0] = 2.0
