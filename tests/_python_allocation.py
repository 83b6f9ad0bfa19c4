"""Test oracle: thrust allocation in Python (scipy's BVLS), as ThrusterSet.allocate was before the compiled
allocation replaced it."""

from __future__ import annotations

import numpy as np
from scipy.optimize import lsq_linear

from uvms_wbc.exceptions import ThrusterAllocationError
from uvms_wbc.model.thrusters import _BVLS_MAX_ITER, _BVLS_TOL, _EPS, _SAT_TOL, Allocation, ThrusterSet
from uvms_wbc.validation import as_vector


def python_allocate(thrusters: ThrusterSet, wrench: np.ndarray) -> Allocation:
    """Thruster commands for the requested body wrench (6,) in B, within the limits."""
    tau = as_vector(wrench, 6, "wrench")
    u = thrusters._inverse @ tau
    if np.all(u <= thrusters.max_thrust) and np.all(u >= thrusters.min_thrust):
        achieved = thrusters.matrix @ u
        return Allocation(u, achieved, tau, np.zeros(thrusters.count, bool), float(np.linalg.norm(achieved - tau)))
    u = bounded_least_squares(thrusters, tau)
    achieved = thrusters.matrix @ u
    sat = (u >= thrusters.max_thrust - _SAT_TOL) | (u <= thrusters.min_thrust + _SAT_TOL)
    return Allocation(u, achieved, tau, sat, float(np.linalg.norm(achieved - tau)))


def bounded_least_squares(thrusters: ThrusterSet, tau: np.ndarray) -> np.ndarray:
    """The optimum of the regularised bounded least squares by scipy's BVLS."""
    augmented = np.vstack([thrusters.matrix, np.sqrt(_EPS) * np.eye(thrusters.count)])
    b = np.concatenate([tau, np.zeros(thrusters.count)])
    res = lsq_linear(augmented, b, bounds=(thrusters.min_thrust, thrusters.max_thrust), method="bvls",
                     tol=_BVLS_TOL, max_iter=_BVLS_MAX_ITER)
    if res.status < 1:
        raise ThrusterAllocationError(f"thrust allocation did not converge: {res.message}")
    return np.clip(res.x, thrusters.min_thrust, thrusters.max_thrust)
