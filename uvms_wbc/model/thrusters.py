"""Thrusters: the thrust map ``tau_v = B u`` and allocation of a vehicle wrench within thrust limits.

``B`` (6, k) may have any number of columns and any rank: a vehicle whose thrusters do not span all six
axes (rank < 6) has *unactuated* wrench directions, the left null space of ``B``
(:func:`unactuated_directions`), which the restoring forces must carry.

Allocation is the bounded least-squares problem

    min_u ||B u - tau||^2 + eps ||u||^2    s.t.  u_min <= u <= u_max,

solved exactly. First the cheap path: ``u = B^+ tau`` (``B^-1`` when B is square and invertible, else the
minimum-norm pseudo-inverse), the unconstrained optimum, is the answer when it respects the limits. Otherwise
the bounded problem goes to an active-set solver (bounded-variable least squares, Stark and Parker 1995:
exact after finitely many active-set changes, no iteration cap reached on these few-variable problems; compiled,
with the initialisation and stopping rules of scipy's ``lsq_linear(method="bvls")``); the
``eps`` term picks the least-effort answer when thrusters are redundant. The result reports which
thrusters saturated; its ``wrench`` is what the thrusts deliver, ``B u``, never the request.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uvms_wbc import _sim
from uvms_wbc.exceptions import NonFiniteError, ThrusterAllocationError
from uvms_wbc.model.parameters import ThrusterLayout
from uvms_wbc.validation import as_vector

_EPS = 1e-9           # regularisation of the bounded least squares (a unique, least-effort answer)
_SAT_TOL = 1e-6       # [N] a command this close to a limit counts as saturated
_RANK_TOL = 1e-9      # a singular value of B below this times the largest counts as zero
_BVLS_TOL = 1e-12     # optimality tolerance of the active-set solver (scipy's definition)
_BVLS_MAX_ITER = 1000  # far above what k <= ~20 variables need: active-set changes are finite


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
        """Whether any thruster is at a limit."""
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
        self.unactuated_basis = unactuated_directions(self.matrix, _RANK_TOL)
        self.rank = 6 - self.unactuated_basis.shape[1]
        self._square = self.count == 6 and self.rank == 6
        self._inverse = (np.linalg.inv(self.matrix) if self._square
                         else np.linalg.pinv(self.matrix, rcond=_RANK_TOL))
        # the allocation, compiled: B^+ within the limits, else the bounded least squares (C++ BVLS)
        self.compiled = _sim.Allocator(self.matrix, self._inverse, self.min_thrust, self.max_thrust, _EPS, _SAT_TOL,
                                       _BVLS_TOL, _BVLS_MAX_ITER)

    @property
    def fully_actuated(self) -> bool:
        """True when the thrusters can produce every body wrench (rank 6)."""
        return self.rank == 6

    def wrench(self, thrust: np.ndarray) -> np.ndarray:
        """Body wrench in B produced by commands ``thrust`` (k,) [N]; raises :class:`NonFiniteError` if it
        overflows."""
        with np.errstate(over="ignore", invalid="ignore"):     # an overflow is named below
            w = self.matrix @ as_vector(thrust, self.count, "thrust")
        if not np.all(np.isfinite(w)):
            raise NonFiniteError("ThrusterSet.wrench: the wrench of these thrusts overflows")
        return w

    def actuated_projector(self) -> np.ndarray:
        """(6, 6) orthogonal projector onto the wrenches in B the thrusters can produce (range of B)."""
        U = self.unactuated_basis
        return np.eye(6) - U @ U.T

    def axis_capability(self) -> np.ndarray:
        """(6,) largest wrench component along each B axis [N, N m] the thrusters deliver within their limits.

        Along axis ``i`` the thrusters are asked for ``t d_i`` with ``d_i = P e_i``, the producible part of the
        unit wrench ``e_i`` (``P``: :meth:`actuated_projector`; ``d_i = e_i`` on a fully actuated vehicle, so the
        other components stay zero), and the capability is ``t* P_ii`` for the largest ``t*`` the limits allow,
        the smaller of the two signs. An axis that no thrust combination reaches (``P_ii = 0``) gets 0. Square
        invertible maps use the closed form ``u = t B^-1 e_i``; any other map one linear programme per sign.
        """
        caps = np.empty(6)
        P = self.actuated_projector()
        for i in range(6):
            if self._square:
                caps[i] = self._closed_form_capability(self._inverse[:, i])
            elif P[i, i] < 1e-9:
                caps[i] = 0.0
            else:
                caps[i] = P[i, i] * min(self._lp_capability(P[:, i], sign) for sign in (1.0, -1.0))
        return caps

    def _closed_form_capability(self, u: np.ndarray) -> float:
        with np.errstate(divide="ignore"):
            pos = np.where(u > 0, self.max_thrust / u, np.where(u < 0, self.min_thrust / u, np.inf))
            neg = np.where(u > 0, -self.min_thrust / u, np.where(u < 0, -self.max_thrust / u, np.inf))
        return float(min(pos.min(), neg.min()))

    def _lp_capability(self, direction: np.ndarray, sign: float) -> float:
        """``max t`` s.t. ``B u = sign t direction``, ``u`` within the limits (variables ``[u, t]``)."""
        from scipy.optimize import linprog  # here, not at import: scipy.optimize alone costs ~0.5 s to load

        k = self.count
        cost = np.zeros(k + 1)
        cost[-1] = -1.0
        a_eq = np.hstack([self.matrix, -sign * direction[:, None]])
        bounds = [(float(lo), float(hi)) for lo, hi in zip(self.min_thrust, self.max_thrust, strict=True)]
        res = linprog(cost, A_eq=a_eq, b_eq=np.zeros(6), bounds=[*bounds, (0.0, None)], method="highs")
        if res.status == 3:        # unbounded: unlimited thrusters along this direction
            return np.inf
        if res.status != 0:
            raise ThrusterAllocationError(f"axis capability LP failed: {res.message}")
        return float(res.x[-1])

    def allocate(self, wrench: np.ndarray) -> Allocation:
        """Thruster commands for the requested body wrench (6,) in B, within the limits (compiled:
        :attr:`compiled`)."""
        tau = as_vector(wrench, 6, "wrench")
        u, sat, converged = self.compiled.allocate(tau)
        if not converged:
            raise ThrusterAllocationError(f"thrust allocation did not converge in {_BVLS_MAX_ITER} active-set changes")
        achieved = self.matrix @ u
        # hypot: the error of a huge request (1e200 N) is finite, where norm's squares overflow
        return Allocation(u, achieved, tau, sat, math.hypot(*(achieved - tau)))
