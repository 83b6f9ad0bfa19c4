"""Reprojection on the virtual camera A: rotation direction and invariance to camera rotation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.exceptions import ShapeError
from uvms_wbc.vision import (
    PinholeCamera,
    Target,
    TargetNotVisibleError,
    points_in_camera,
    reproject,
    rotation_camera_to_virtual,
)

TARGET = Target.square([1.14, 0.03, -0.02], [1.0, 0.0, 0.0], side=0.1)
CAMERA = PinholeCamera.default()


def _pose(rpy: tuple[float, float, float], p: tuple[float, float, float]) -> pin.SE3:
    """Camera looking at the wall (aligned with A), then turned by rpy about its own axes."""
    return pin.SE3(TARGET.R_I_A @ pin.utils.rpyToMatrix(*rpy), np.array(p))


def test_rotation_direction_maps_camera_to_virtual_coordinates() -> None:
    T = _pose((0.2, -0.3, 0.5), (0.6, 0.1, 0.05))
    R_A_C = rotation_camera_to_virtual(TARGET.R_I_A, T.rotation)
    P_C = points_in_camera(T, TARGET)
    P_A = (TARGET.points_I - T.translation) @ TARGET.R_I_A  # R_I_A^T (P_I - p_I_C)
    np.testing.assert_allclose(P_C @ R_A_C.T, P_A, atol=1e-12)


def test_reprojected_points_are_metric_over_depth() -> None:
    T = _pose((0.1, 0.2, -0.4), (0.7, -0.05, 0.02))
    xy = CAMERA.check_visible(points_in_camera(T, TARGET))
    p_a = reproject(xy, rotation_camera_to_virtual(TARGET.R_I_A, T.rotation))
    P_A = (TARGET.points_I - T.translation) @ TARGET.R_I_A
    np.testing.assert_allclose(P_A[:, 2], 1.14 - 0.7)  # same depth for all: the distance to the wall
    np.testing.assert_allclose(p_a, P_A[:, :2] / P_A[:, 2:3], atol=1e-12)


@pytest.mark.parametrize("rpy", [(0.3, 0.0, 0.0), (0.0, -0.4, 0.0), (0.0, 0.0, 1.2), (0.2, 0.3, -0.7)])
def test_camera_rotation_about_its_centre_leaves_reprojection_unchanged(
    rpy: tuple[float, float, float],
) -> None:
    p = (0.6, 0.02, -0.04)
    ref = _pose((0.0, 0.0, 0.0), p)
    turned = _pose(rpy, p)

    def p_a(T: pin.SE3) -> np.ndarray:
        xy = CAMERA.check_visible(points_in_camera(T, TARGET))
        return reproject(xy, rotation_camera_to_virtual(TARGET.R_I_A, T.rotation))

    before, after = p_a(ref), p_a(turned)
    assert not np.allclose(points_in_camera(ref, TARGET), points_in_camera(turned, TARGET))
    np.testing.assert_allclose(after, before, atol=1e-12)


def test_far_side_of_the_plane_is_reported() -> None:
    # A camera beyond the wall, looking back at it: its rays reach A's image plane from behind.
    R = TARGET.R_I_A @ pin.utils.rpyToMatrix(0.0, np.pi, 0.0)
    T = pin.SE3(R, np.array([1.6, 0.0, 0.0]))
    xy = CAMERA.check_visible(points_in_camera(T, TARGET))
    with pytest.raises(TargetNotVisibleError, match="far side") as info:
        reproject(xy, rotation_camera_to_virtual(TARGET.R_I_A, R))
    assert info.value.behind == (0, 1, 2, 3)


def test_bad_shapes() -> None:
    with pytest.raises(ShapeError):
        reproject(np.zeros((4, 3)), np.eye(3))
    with pytest.raises(ShapeError):
        rotation_camera_to_virtual(np.eye(3), np.eye(2))
