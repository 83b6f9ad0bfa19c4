"""Thrusters: the thrust map ``tau_v = B u`` and allocation of a vehicle wrench within thrust limits.

Allocation: when ``B`` is square and invertible and ``B^-1 tau`` respects the limits, that is the answer
(exact, no QP). Otherwise a small box-constrained least-squares QP, solved with ProxSuite,

    min_u ||B u - tau||^2 + eps ||u||^2    s.t.  u_min <= u <= u_max,

gives the closest achievable wrench; the result reports which thrusters saturated and the wrench error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import proxsuite

from uvms_wbc.exceptions import ThrusterAllocationError
from uvms_wbc.model.parameters import ThrusterLayout
from uvms_wbc.validation import as_vector

_EPS = 1e-9           # regularisation of the allocation QP (makes it strictly convex)
_SAT_TOL = 1e-6       # [N] a command this close to a limit counts as saturated


@dataclass(frozen=True)
class Allocation:
    """Result of :meth:`ThrusterSet.allocate`."""

    thrust: np.ndarray          # (k,) thruster commands [N]
    wrench: np.ndarray          # (6,) wrench they produce, in B [N, N m]
    requested: np.ndarray       # (6,) the requested wrench, in B
    saturated: np.ndarray       # (k,) bool: command at a limit
    error: float                # ||wrench - requested||

    @property
    def any_saturated(self) -> bool:
        return bool(self.saturated.any())


def unactuated_directions(matrix: np.ndarray, rank_tol: float = 1e-9) -> np.ndarray:
    """(6, 6 - r) orthonormal basis of the body wrenches in B that the thrust map ``matrix`` (6, k) of rank ``r``
    cannot produce: the left null space of ``B`` (``U.T @ B = 0``). Empty (6, 0) for a fully actuated vehicle.

    A singular value counts when it exceeds ``rank_tol * max(1, s_max)``.
    """
    B = np.asarray(matrix, float)
    if B.ndim != 2 or B.shape[0] != 6:
        raise ThrusterAllocationError(f"the thrust map must be (6, k), got shape {B.shape}")
    U, s, _ = np.linalg.svd(B, full_matrices=True)
    rank = int(np.sum(s > rank_tol * max(1.0, float(s[0]) if s.size else 0.0)))
    return U[:, rank:].copy()


class ThrusterSet:
    """Thrusters fixed on the vehicle; ``B`` maps commands [N] to the body wrench in B."""

    def __init__(self, layout: ThrusterLayout):
        self.layout = layout
        self.names = layout.names
        d, p = layout.directions, layout.positions
        self.matrix = np.vstack([d.T, np.cross(p, d).T])   # (6, k): column = [d; p x d]
        self.min_thrust = layout.min_thrust.copy()
        self.max_thrust = layout.max_thrust.copy()
        self.count = len(layout.names)
        self.rank = int(np.linalg.matrix_rank(self.matrix))
        self.unactuated_basis = unactuated_directions(self.matrix)
        self._inverse = np.linalg.inv(self.matrix) if self.count == 6 and self.rank == 6 else None
        self._qp = None

    def wrench(self, thrust: np.ndarray) -> np.ndarray:
        """Body wrench in B produced by commands ``thrust`` (k,)."""
        return self.matrix @ as_vector(thrust, self.count, "thrust")

    def axis_capability(self) -> np.ndarray:
        """(6,) largest wrench magnitude along each B axis alone (others zero) within the limits."""
        if self._inverse is None:
            raise ThrusterAllocationError("axis capability needs a square, full-rank thrust map")
        caps = np.empty(6)
        for i in range(6):
            u = self._inverse[:, i]
            with np.errstate(divide="ignore"):
                pos = np.where(u > 0, self.max_thrust / u, np.where(u < 0, self.min_thrust / u, np.inf))
                neg = np.where(u > 0, -self.min_thrust / u, np.where(u < 0, -self.max_thrust / u, np.inf))
            caps[i] = min(pos.min(), neg.min())
        return caps

    def allocate(self, wrench: np.ndarray) -> Allocation:
        """Thruster commands for the requested body wrench (6,) in B, within the limits."""
        tau = as_vector(wrench, 6, "wrench")
        if self._inverse is not None:
            u = self._inverse @ tau
            if np.all(u <= self.max_thrust) and np.all(u >= self.min_thrust):
                return Allocation(u, tau.copy(), tau, np.zeros(self.count, bool), 0.0)
        u = self._solve_qp(tau)
        achieved = self.matrix @ u
        sat = (u >= self.max_thrust - _SAT_TOL) | (u <= self.min_thrust + _SAT_TOL)
        return Allocation(u, achieved, tau, sat, float(np.linalg.norm(achieved - tau)))

    def _solve_qp(self, tau: np.ndarray) -> np.ndarray:
        B = self.matrix
        H = B.T @ B + _EPS * np.eye(self.count)
        g = -B.T @ tau
        if self._qp is None:
            qp = proxsuite.proxqp.dense.QP(self.count, 0, 0, True)
            qp.settings.eps_abs = 1e-9
            qp.settings.max_iter = 1000
            qp.init(H, g, None, None, None, None, None, self.min_thrust, self.max_thrust)
            self._qp = qp
        else:
            self._qp.update(g=g)
        self._qp.solve()
        status = self._qp.results.info.status
        if status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            raise ThrusterAllocationError(f"thrust allocation QP failed: {status}")
        u = np.clip(self._qp.results.x, self.min_thrust, self.max_thrust)
        return u
