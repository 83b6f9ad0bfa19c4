"""Normalized image moments of discrete points (Tahri & Chaumette 2005).

For N reprojected points ``p_a,i = (x_i, y_i)`` (virtual camera A, normalized units):

    x_g = (1/N) sum x_i,   y_g = (1/N) sum y_i                         centroid
    mu_20 = sum (x_i - x_g)^2,   mu_02 = sum (y_i - y_g)^2,
    mu_11 = sum (x_i - x_g)(y_i - y_g)                                  centred moments
    a = mu_20 + mu_02
    a_n = Z* sqrt(a* / a),   x_n = a_n x_g,   y_n = a_n y_g,

with ``a*`` the value of ``a`` when the virtual camera is at the desired depth ``Z*`` [m]
from the target. The centred moments are sums, as for discrete points in Tahri &
Chaumette; only the ratio ``a*/a`` enters, so a mean would give the same features.

On the virtual image (parallel to the target plane) every point has the same depth ``Z``,
so ``a = a_plane / Z^2`` with ``a_plane`` the target's own (metric) centred second moment:
``a_n = Z`` exactly, and ``(x_n, y_n)`` is the centroid's metric offset from the camera along
``(x_A, y_A)`` [m].
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.exceptions import NonFiniteError, ParameterError
from uvms_wbc.validation import as_matrix
from uvms_wbc.vision.exceptions import DegenerateTargetError
from uvms_wbc.vision.target import Target

MIN_AREA = 1e-18  # a below this: the points coincide


def centred_moments(points: ArrayLike) -> tuple[float, float, float, float, float]:
    """``(x_g, y_g, mu_20, mu_02, mu_11)`` of 2-D points (N, 2) (module doc)."""
    P = as_matrix(points, (None, 2), "points")
    if P.shape[0] == 0:
        raise DegenerateTargetError("centred moments need at least one point")
    g = P.mean(axis=0)
    d = P - g
    return (
        float(g[0]),
        float(g[1]),
        float(d[:, 0] @ d[:, 0]),
        float(d[:, 1] @ d[:, 1]),
        float(d[:, 0] @ d[:, 1]),
    )


def desired_area(target: Target, z_star: float) -> float:
    """``a*`` [-]: the value of ``a = mu_20 + mu_02`` seen by the virtual camera at depth ``z_star`` [m].

    ``a* = sum |q_i - q_g|^2 / Z*^2`` with ``q_i`` the in-plane coordinates of the points [m].
    """
    z_star = check_positive(z_star, "z_star")
    planar = target.planar_points
    return float(np.sum(planar * planar)) / (z_star * z_star)


def normalized_moments(points_a: ArrayLike, a_star: float, z_star: float) -> np.ndarray:
    """``[x_n, y_n, a_n]`` (3,) of reprojected points (N, 2); ``a_n``, ``x_n``, ``y_n`` in [m].

    Raises :class:`DegenerateTargetError` when the points coincide (``a`` ~ 0).
    """
    P = as_matrix(points_a, (None, 2), "points_a")
    if P.shape[0] < 3:
        raise DegenerateTargetError(f"normalized moments need at least 3 points, got {P.shape[0]}")
    return normalized_moments_unchecked(P, check_positive(a_star, "a_star"), check_positive(z_star, "z_star"))


def normalized_moments_unchecked(P: np.ndarray, a_star: float, z_star: float) -> np.ndarray:
    """:func:`normalized_moments` without the argument checks."""
    g = P.sum(axis=0) / P.shape[0]         # = P.mean(axis=0), bit for bit, without mean's overhead
    d = P - g
    a = float(np.einsum("ij,ij->", d, d))  # mu_20 + mu_02
    if a < MIN_AREA:
        raise DegenerateTargetError(f"the image points coincide (a = {a:.3g}): no moments")
    a_n = z_star * math.sqrt(a_star / a)
    g_x, g_y = g.tolist()
    return np.array([a_n * g_x, a_n * g_y, a_n])


def check_positive(value: float, name: str) -> float:
    """Return ``value`` as a float; :class:`NonFiniteError` if NaN/Inf, :class:`ParameterError` if <= 0."""
    v = float(value)
    if not math.isfinite(v):
        raise NonFiniteError(f"{name} must be finite, got {value}")
    if v <= 0.0:
        raise ParameterError(f"{name} must be > 0, got {value}")
    return v
