"""Planar target: default pattern, plane axes, degenerate targets refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvms_wbc.exceptions import NonFiniteError, ShapeError
from uvms_wbc.vision import DegenerateTargetError, Target, plane_axes


def test_plane_axes_for_the_wall() -> None:
    R_I_A = plane_axes([2.0, 0.0, 0.0])  # normalized
    np.testing.assert_allclose(R_I_A[:, 2], [1, 0, 0])  # z_A into the wall
    np.testing.assert_allclose(R_I_A[:, 0], [0, 0, 1])  # default hint +z_I
    np.testing.assert_allclose(R_I_A[:, 1], [0, -1, 0])
    assert np.linalg.det(R_I_A) == pytest.approx(1.0)


@pytest.mark.parametrize("normal", [[0, 0, 1], [0, 0, -1], [0.1, 0.0, 1.0], [1, 1, 1], [0, 1, 0]])
def test_plane_axes_are_a_rotation_with_z_on_the_normal(normal: list[float]) -> None:
    R = plane_axes(normal)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    n = np.asarray(normal, float)
    np.testing.assert_allclose(R[:, 2], n / np.linalg.norm(n))


def test_plane_axes_follow_the_hint() -> None:
    R = plane_axes([1, 0, 0], x_axis_hint_I=[0.5, 1.0, 0.0])
    np.testing.assert_allclose(R[:, 0], [0, 1, 0], atol=1e-12)


def test_square_pattern() -> None:
    t = Target.square([1.14, 0.2, -0.1], [1, 0, 0], side=0.1)
    assert t.n_points == 4
    np.testing.assert_allclose(t.centroid_I, [1.14, 0.2, -0.1])
    np.testing.assert_allclose(t.points_I[:, 0], 1.14)  # all on the wall
    sides = np.linalg.norm(np.diff(np.vstack((t.points_I, t.points_I[:1])), axis=0), axis=1)
    np.testing.assert_allclose(sides, 0.1)
    np.testing.assert_allclose(t.planar_points, 0.05 * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]))
    assert t.depth([0.64, 0.0, 0.0]) == pytest.approx(0.5)


def test_extra_point_breaks_symmetry() -> None:
    t = Target.square([1.0, 0.0, 0.0], [1, 0, 0], side=0.2, extra_point=True)
    assert t.n_points == 5
    assert np.linalg.norm(t.centroid_I - [1.0, 0.0, 0.0]) > 1e-3


def test_general_target_on_tilted_plane() -> None:
    n = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    R = plane_axes(n)
    planar = np.array([[0, 0], [0.1, 0], [0.1, 0.05], [0.02, 0.08]])
    pts = np.array([2.0, 1.0, 0.0]) + planar @ R[:, :2].T
    t = Target(pts, n)
    np.testing.assert_allclose(t.planar_points, planar - planar.mean(axis=0), atol=1e-12)


def test_refuses_fewer_than_four_points() -> None:
    with pytest.raises(DegenerateTargetError, match="at least 4"):
        Target([[1, 0, 0], [1, 0.1, 0], [1, 0, 0.1]], [1, 0, 0])


def test_refuses_too_few_distinct_points() -> None:
    pts = [[1, 0, 0], [1, 0, 0], [1, 0.1, 0], [1, 0.1, 0]]
    with pytest.raises(DegenerateTargetError, match="distinct"):
        Target(pts, [1, 0, 0])


def test_refuses_collinear_points() -> None:
    pts = [[1, 0, 0], [1, 0.1, 0.1], [1, 0.2, 0.2], [1, -0.3, -0.3]]
    with pytest.raises(DegenerateTargetError, match="collinear"):
        Target(pts, [1, 0, 0])


def test_refuses_points_off_the_plane() -> None:
    pts = [[1, 0, 0], [1, 0.1, 0], [1, 0.1, 0.1], [1.01, 0, 0.1]]
    with pytest.raises(DegenerateTargetError, match=r"\[3\]"):
        Target(pts, [1, 0, 0])


def test_refuses_hint_parallel_to_normal() -> None:
    with pytest.raises(DegenerateTargetError, match="parallel"):
        Target.square([1, 0, 0], [1, 0, 0], x_axis_hint_I=[-2.0, 0.0, 0.0])
    with pytest.raises(DegenerateTargetError):
        plane_axes([0, 0, 0])


def test_bad_arrays() -> None:
    with pytest.raises(NonFiniteError):
        Target.square([1, math.nan, 0], [1, 0, 0])
    with pytest.raises(ShapeError):
        Target(np.zeros((4, 2)), [1, 0, 0])
    with pytest.raises(ShapeError):
        Target.square([1, 0, 0], [1, 0])
    with pytest.raises(DegenerateTargetError):
        Target.square([1, 0, 0], [1, 0, 0], side=0.0)
