"""Normalized moments: centred moments, a* and a_n = depth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvms_wbc.exceptions import NonFiniteError, ParameterError, ShapeError
from uvms_wbc.vision import DegenerateTargetError, Target, centred_moments, desired_area, normalized_moments


def test_centred_moments_of_a_known_set() -> None:
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    x_g, y_g, mu20, mu02, mu11 = centred_moments(pts)
    assert (x_g, y_g) == (1.0, 0.5)
    assert mu20 == pytest.approx(4.0)  # 4 * 1^2
    assert mu02 == pytest.approx(1.0)  # 4 * 0.5^2
    assert mu11 == pytest.approx(0.0)


def test_desired_area_of_the_square() -> None:
    t = Target.square([1, 0, 0], [1, 0, 0], side=0.1)
    # 4 corners at distance 0.05 sqrt(2) from the centroid: sum r^2 = 4 * 0.005 = 0.02
    assert desired_area(t, 0.5) == pytest.approx(0.02 / 0.25)


@pytest.mark.parametrize("depth", [0.2, 0.3516, 0.5, 1.7])
def test_a_n_is_the_depth_and_tangential_features_are_metric(depth: float) -> None:
    t = Target.square([1, 0, 0], [1, 0, 0], side=0.12)
    z_star = 0.3516
    a_star = desired_area(t, z_star)
    offset = np.array([0.07, -0.03])  # centroid offset from the camera, along x_A, y_A [m]
    p_a = (t.planar_points + offset) / depth
    x_n, y_n, a_n = normalized_moments(p_a, a_star, z_star)
    assert a_n == pytest.approx(depth)
    assert (x_n, y_n) == pytest.approx(tuple(offset))


def test_coincident_points_are_refused() -> None:
    with pytest.raises(DegenerateTargetError):
        normalized_moments(np.ones((4, 2)), 1.0, 1.0)
    with pytest.raises(DegenerateTargetError):
        normalized_moments(np.zeros((2, 2)), 1.0, 1.0)


def test_bad_parameters() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(ParameterError):
        normalized_moments(pts, 0.0, 1.0)
    with pytest.raises(ParameterError):
        normalized_moments(pts, 1.0, -1.0)
    with pytest.raises(NonFiniteError):
        normalized_moments(pts, math.nan, 1.0)
    with pytest.raises(NonFiniteError):
        normalized_moments([[0.0, math.inf], [1.0, 0.0], [0.0, 1.0]], 1.0, 1.0)
    with pytest.raises(ShapeError):
        normalized_moments(np.zeros(6), 1.0, 1.0)
    with pytest.raises(ParameterError):
        desired_area(Target.square([1, 0, 0], [1, 0, 0]), 0.0)
