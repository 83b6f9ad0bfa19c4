"""The target's plane axes and point checks against their definitions (module doc of uvms_wbc.vision.target), and
the visual features at arbitrary camera poses against their closed form s_a = R_A_I (p_g - p_C) + offset."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.vision import (
    DegenerateTargetError,
    PinholeCamera,
    Target,
    desired_area,
    features,
    features_from_image,
    image_points,
    plane_axes,
    rotation_camera_to_virtual,
)


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _projection_axis(hint, n) -> np.ndarray:
    """Reference x_A: the hint minus its component along n, normalized."""
    n = _unit(n)
    h = np.asarray(hint, float)
    return _unit(h - (h @ n) * n)


def _check_frame(R, n, x):
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
    assert math.isclose(np.linalg.det(R), 1.0, abs_tol=1e-14)
    np.testing.assert_allclose(R[:, 2], _unit(n), atol=1e-15)
    np.testing.assert_allclose(R[:, 0], x, atol=1e-15)


@pytest.mark.parametrize("n", [(1, 0, 0), (0, 1, 0), (0, -1, 0), (1, 1, 0.3), (-2, 0.5, -1.0), (0.5, 0, 0.86)])
def test_the_default_hint_is_plus_z_away_from_the_vertical(n):
    _check_frame(plane_axes(n), n, _projection_axis([0, 0, 1], n))


@pytest.mark.parametrize("n", [(0, 0, 1), (0, 0, -1), (math.sin(0.35), 0, math.cos(0.35)), (0.1, -0.2, -1.0)])
def test_the_default_hint_is_plus_x_near_the_vertical(n):
    _check_frame(plane_axes(n), n, _projection_axis([1, 0, 0], n))


@pytest.mark.parametrize("scale", [1e-3, 1.0, 50.0])
def test_an_explicit_hint_of_any_length_gives_its_projection(scale):
    n = np.array([1.0, 0.0, 0.0])
    h = scale * np.array([0.5, math.sin(math.pi / 3) * 0.6, math.sin(math.pi / 3) * 0.8])   # 60 deg from n
    _check_frame(plane_axes(n, h), n, _projection_axis(h, n))


@pytest.mark.parametrize("scale", [1e-3, 1.0, 50.0])
def test_a_hint_nearly_along_the_normal_is_refused_whatever_its_length(scale):
    n = np.array([0.0, 1.0, 0.0])
    h = scale * np.array([0.08, 0.995, 0.0])
    with pytest.raises(DegenerateTargetError, match="parallel"):
        plane_axes(n, h)


def test_a_target_takes_its_x_axis_from_the_hint():
    n, h = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 1.0])
    points = np.array([[1.0, 0.0, 0.0], [1.0, 0.1, 0.0], [1.0, 0.1, 0.1], [1.0, 0.0, 0.1]])
    t = Target(points, n, h)
    _check_frame(t.R_I_A, n, _projection_axis(h, n))
    np.testing.assert_allclose(t.planar_points, (points - points.mean(axis=0)) @ t.R_I_A[:, :2], atol=1e-15)
    sq = Target.square([1.0, 0.0, 0.0], n, side=0.2, x_axis_hint_I=h)
    _check_frame(sq.R_I_A, n, _projection_axis(h, n))


def test_the_square_pattern_and_its_fifth_point():
    c, n = np.array([2.0, -1.0, 0.5]), np.array([0.0, -1.0, 0.0])
    side = 0.2
    t = Target.square(c, n, side=side, extra_point=True)
    xA, yA = t.R_I_A[:, 0], t.R_I_A[:, 1]
    h = side / 2
    want = [c + a * xA + b * yA for a, b in [(-h, -h), (h, -h), (h, h), (-h, h), (side / 4, 3 * side / 4)]]
    np.testing.assert_allclose(t.points_I, want, atol=1e-15)
    default = Target.square(c, n)
    assert math.isclose(np.linalg.norm(default.points_I[1] - default.points_I[0]), 0.10, rel_tol=1e-12)


def test_repeated_points_count_once_and_three_distinct_suffice():
    base = [[1.0, 0.0, 0.0], [1.0, 0.1, 0.0], [1.0, 0.0, 0.1]]
    t = Target([*base, base[1]], [1.0, 0.0, 0.0])                         # 3 distinct points of 4
    assert t.n_points == 4
    Target([*base, [1.0, 0.1, 0.1], base[0]], [1.0, 0.0, 0.0])          # 4 distinct of 5
    with pytest.raises(DegenerateTargetError, match="3 distinct"):
        Target([base[0], base[0], base[1], base[1]], [1.0, 0.0, 0.0])


def test_collinearity_is_judged_relative_to_the_target_size():
    # a thin rectangle, 1e-4 as wide as long, is a target at any scale; 1e-7 as wide is a line at any scale
    for length in (0.05, 1.0, 40.0):
        for aspect, ok in ((1e-4, True), (1e-7, False)):
            w = aspect * length
            if w <= 1e-6:       # narrower than the distinct-point tolerance: make it a long line of points
                pts = [[1.0, y, z] for y, z in [(0.0, 0.0), (length, w), (length / 3, 0.0), (2 * length / 3, w)]]
            else:
                pts = [[1.0, 0.0, 0.0], [1.0, length, 0.0], [1.0, length, w], [1.0, 0.0, w]]
            if ok:
                Target(pts, [1.0, 0.0, 0.0])
            else:
                with pytest.raises(DegenerateTargetError, match="collinear"):
                    Target(pts, [1.0, 0.0, 0.0])


def test_the_target_arrays_are_read_only():
    t = Target.square([1.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    for arr in (t.points_I, t.R_I_A, t.centroid_I, t.planar_points):
        with pytest.raises(ValueError):
            arr[0] = 0.0
    assert "n_points=4" in repr(t)


# ---------------------------------------------------------------------- features in closed form
def test_features_at_arbitrary_poses_are_the_centroid_offset_in_A():
    rng = np.random.default_rng(11)
    cam = PinholeCamera.from_fov(math.radians(150.0), math.radians(150.0), 800.0, 800.0)
    for trial in range(30):
        n = _unit(rng.normal(size=3))
        centre = rng.uniform(-3.0, 3.0, 3)
        target = Target.square(centre, n, side=rng.uniform(0.05, 0.3), extra_point=bool(trial % 2))
        z_star = rng.uniform(0.2, 1.0)
        a_star = desired_area(target, z_star)
        dist = rng.uniform(0.3, 2.0)
        lateral = 0.1 * rng.normal(size=2)
        p_C = target.centroid_I - dist * n + lateral[0] * target.R_I_A[:, 0] + lateral[1] * target.R_I_A[:, 1]
        R_I_C = target.R_I_A @ pin.utils.rpyToMatrix(*rng.uniform(-0.25, 0.25, 3))
        offset = rng.normal(size=2)
        s = features((R_I_C, p_C), target, cam, a_star, z_star, offset=offset)
        want = target.R_I_A.T @ (target.centroid_I - p_C) + np.array([*offset, 0.0])
        np.testing.assert_allclose(s, want, rtol=1e-10, atol=1e-12)
        # the same from the image points the camera sees
        xy = image_points((R_I_C, p_C), target, cam)
        s_img = features_from_image(xy, rotation_camera_to_virtual(target.R_I_A, R_I_C), a_star, z_star, offset)
        np.testing.assert_allclose(s_img, want, rtol=1e-10, atol=1e-12)


def test_features_from_a_camera_far_behind_the_origin():
    # wall at x = 0.3, camera at x = -1.0: 1.3 m from the plane, although the wall's coordinate is smaller
    target = Target.square([0.3, 0.2, -0.1], [1.0, 0.0, 0.0])
    cam = PinholeCamera.default()
    s = features((target.R_I_A, np.array([-1.0, 0.2, -0.1])), target, cam, desired_area(target, 0.5), 0.5)
    np.testing.assert_allclose(s, [0.0, 0.0, 1.3], atol=1e-12)
