"""Test oracle: the velocity controller in Python, as it was before the compiled controller replaced it
(the law is documented in uvms_wbc.control.velocity_controller). Its allocation and dynamics are the Python
oracles'."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from _python_allocation import python_allocate
from _python_dynamics import python_dynamics

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model.robot import UVMS
from uvms_wbc.model.thrusters import Allocation


@dataclass(frozen=True)
class PythonControlOutput:
    """One control step: the commanded generalized forces after saturation, the thrusts, what saturated."""

    tau: np.ndarray            # (nv,) applied: [B u, clipped tau_q]
    tau_requested: np.ndarray  # (nv,) before saturation
    thrust: np.ndarray         # (k,) thruster commands [N]
    allocation: Allocation | None
    saturated: np.ndarray      # (nv,) bool


class PythonVelocityController:
    """Tracks zeta* with the law in the module doc, on the controller's model ``model``."""

    def __init__(self, model: UVMS, omega: float = 6.5, omega_joints: float = 20.0,
                 kp: float | np.ndarray | None = None, ki: float | np.ndarray | None = None, model_every: int = 1):
        if model.thrusters is None:
            raise ParameterError("the velocity controller needs thrusters: give [thrusters] in the parameter file")
        nv = model.nv
        # None on a fully actuated vehicle: no projection, the rank-6 arithmetic as it always was
        self._unactuated = None if model.thrusters.fully_actuated else model.thrusters.unactuated_basis
        self._reach: np.ndarray | None = None      # M_vv^-1 U at the last model evaluation
        w = np.concatenate([np.full(6, omega), np.full(nv - 6, omega_joints)])
        self._omega_q = float(omega_joints)
        self.model = model
        self._model0 = model.with_options(friction=False)
        self._friction = model.joint_friction if model.friction_enabled else np.zeros(model.n_joints)
        self.kp = np.broadcast_to(np.asarray(2.0 * w if kp is None else kp, float), (nv,)).copy()
        self.ki = np.broadcast_to(np.asarray(w**2 if ki is None else ki, float), (nv,)).copy()
        if np.any(self.kp < 0) or np.any(self.ki < 0):
            raise ParameterError("velocity controller gains must be >= 0")
        if int(model_every) < 1:
            raise ParameterError(f"model_every must be >= 1, got {model_every}")
        self.model_every = int(model_every)   # evaluate M^, n^_0 every this many steps, hold them between
        self._calls = 0
        self._terms: tuple[np.ndarray, np.ndarray] | None = None
        self.integral = np.zeros(nv)
        self._eff_lo = model.bounds.effort_lower[6:]
        self._eff_hi = model.bounds.effort_upper[6:]

    def reset(self) -> None:
        """Forget the integral and the cached model terms (a new run)."""
        self.integral[:] = 0.0
        self._calls, self._terms = 0, None

    def _actuated_part(self, M: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``x - M_vv^-1 U U^T M_vv x``: the vehicle velocity ``x`` (6,) without the directions that only the
        unactuated wrenches could change."""
        return x - self._reach @ (self._unactuated.T @ (M[:6, :6] @ x))

    def step(self, q: np.ndarray, v: np.ndarray, zeta_ref: np.ndarray, dt: float) -> PythonControlOutput:
        """The generalized forces for one control period ``dt`` [s]."""
        e = zeta_ref - v
        if self._calls % self.model_every == 0 or self._terms is None:
            self._terms = python_dynamics(self._model0, q, v)   # q, v come from the plant: valid by construction
            if self._unactuated is not None:
                self._reach = np.linalg.solve(self._terms[0][:6, :6], self._unactuated)
        self._calls += 1
        M, n0 = self._terms
        trial = self.integral + e * dt
        if self._unactuated is not None:
            e[:6] = self._actuated_part(M, e[:6])
            trial[:6] = self._actuated_part(M, trial[:6])
        tau_req = M @ (self.kp * e + self.ki * trial) + n0
        tau_req[6:] += self._friction * (zeta_ref[6:] + self._omega_q * trial[6:])
        alloc = python_allocate(self.model.thrusters, tau_req[:6])
        tau_q = np.clip(tau_req[6:], self._eff_lo, self._eff_hi)
        saturated = np.concatenate([np.full(6, alloc.any_saturated), tau_q != tau_req[6:]])
        self.integral = np.where(saturated, self.integral, trial)
        tau = np.concatenate([alloc.wrench, tau_q])
        return PythonControlOutput(tau, tau_req, alloc.thrust, alloc, saturated)
