"""Pinhole camera: intrinsics, projection, visibility, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvms_wbc.exceptions import NonFiniteError, ParameterError, ShapeError
from uvms_wbc.vision import PinholeCamera, TargetNotVisibleError


def test_from_fov_gives_requested_fields_of_view() -> None:
    cam = PinholeCamera.from_fov(math.radians(90.0), math.radians(60.0), 800, 600)
    assert cam.h_fov == pytest.approx(math.radians(90.0))
    assert cam.v_fov == pytest.approx(math.radians(60.0))
    assert cam.fx == pytest.approx(400.0)  # (800/2) / tan(45 deg)
    assert (cam.cx, cam.cy) == (400.0, 300.0)


def test_square_pixels_when_no_vertical_fov() -> None:
    cam = PinholeCamera.from_fov(math.radians(100.0), None, 1280, 960)
    assert cam.fy == cam.fx
    assert cam.v_fov < cam.h_fov


def test_default_camera_is_wide_angle_square() -> None:
    cam = PinholeCamera.default()
    assert math.degrees(cam.h_fov) == pytest.approx(100.0)
    assert math.degrees(cam.v_fov) == pytest.approx(100.0)
    x_lo, x_hi, y_lo, y_hi = cam.normalized_bounds
    assert x_hi == pytest.approx(math.tan(math.radians(50.0)))
    assert x_lo == pytest.approx(-x_hi) and y_lo == pytest.approx(-y_hi)


def test_projection_to_normalized_and_pixels() -> None:
    cam = PinholeCamera(fx=500.0, fy=400.0, cx=320.0, cy=240.0, width=640.0, height=480.0)
    P_C = np.array([[0.2, -0.1, 2.0], [0.0, 0.0, 1.0]])
    xy = cam.normalized(P_C)
    np.testing.assert_allclose(xy, [[0.1, -0.05], [0.0, 0.0]])
    uv = cam.project(P_C)
    np.testing.assert_allclose(uv, [[370.0, 220.0], [320.0, 240.0]])  # x right, y down
    np.testing.assert_allclose(cam.to_normalized(uv), xy)


def test_visibility_masks() -> None:
    cam = PinholeCamera.from_fov(math.radians(90.0), math.radians(90.0), 100, 100)
    P_C = np.array(
        [
            [0.0, 0.0, 1.0],  # centre
            [0.0, 0.0, -1.0],  # behind
            [0.0, 0.0, 0.01],  # closer than z_min = 0.02
            [1.5, 0.0, 1.0],  # right of the image (x = 1.5 > tan 45 deg)
            [0.0, -0.99, 1.0],  # just inside, top
        ]
    )
    in_front, in_fov = cam.visibility(P_C)
    np.testing.assert_array_equal(in_front, [True, False, False, True, True])
    np.testing.assert_array_equal(in_fov, [True, False, False, False, True])


def test_check_visible_names_the_points() -> None:
    cam = PinholeCamera.default()
    P_C = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -0.5], [3.0, 0.0, 1.0], [0.0, 0.1, 1.0]])
    with pytest.raises(TargetNotVisibleError, match=r"\[1\].*behind.*\[2\].*outside") as info:
        cam.check_visible(P_C)
    assert info.value.behind == (1,)
    assert info.value.outside == (2,)
    np.testing.assert_allclose(cam.check_visible(P_C[[0, 3]]), [[0.0, 0.0], [0.0, 0.1]])


def test_normalized_refuses_points_behind() -> None:
    cam = PinholeCamera.default()
    with pytest.raises(TargetNotVisibleError) as info:
        cam.normalized([[0.0, 0.0, 1.0], [0.1, 0.0, 0.0]])
    assert info.value.behind == (1,)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"fx": 0.0},
        {"fy": -1.0},
        {"width": 0.0},
        {"cx": 700.0},
        {"cy": -1.0},
        {"z_min": 0.0},
        {"fx": math.nan},
    ],
)
def test_bad_intrinsics_are_refused(kwargs: dict[str, float]) -> None:
    base = {"fx": 500.0, "fy": 500.0, "cx": 320.0, "cy": 240.0, "width": 640.0, "height": 480.0}
    base.update(kwargs)
    with pytest.raises(ParameterError):
        PinholeCamera(**base)


def test_bad_fov_is_refused() -> None:
    with pytest.raises(ParameterError):
        PinholeCamera.from_fov(math.pi, None, 640, 480)
    with pytest.raises(ParameterError):
        PinholeCamera.from_fov(1.0, 0.0, 640, 480)


def test_bad_point_arrays() -> None:
    cam = PinholeCamera.default()
    with pytest.raises(ShapeError):
        cam.normalized([0.0, 0.0, 1.0])
    with pytest.raises(ShapeError):
        cam.visibility(np.zeros((3, 2)))
    with pytest.raises(NonFiniteError):
        cam.check_visible([[0.0, math.nan, 1.0]])
