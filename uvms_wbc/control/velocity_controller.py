"""Dynamic velocity controller: the whole-body solution zeta* -> generalized forces tau.

The paper's controller ([42] in the paper) is not available; this is the law we use instead, a model-based
velocity tracker with integral action on the controller's own (10 % wrong) model:

    e     = zeta* - zeta
    tau   = M^(q) (K_p e + K_i int(e) dt) + n^_0(q, zeta) + F^ (qdot* + omega_q int(e_q) dt)   (12,)

``M^`` and ``n^_0`` (Coriolis, damping, restoring: hydrodynamics included, joint friction excluded) come from
the controller's model, so the model error shows as a disturbance, which the integral removes together with
the contact force and the end-effector disturbance f_d. The joint friction ``F^`` is compensated on the
*reference* rates, not the measured ones: on the wrist, friction (6 N m s) over inertia (~0.004 kg m^2) is
~1500 /s, so cancelling it on measured rates with a 10 % error is positive feedback of ~150 /s, far above
any velocity gain a 1 kHz loop can hold (we saw the wrist run away at once). Uncompensated, the passive
friction only adds damping, and its feed-forward on ``qdot*`` keeps tracking exact when the model is. Where
friction dominates a joint (``F >> M K_p``), the error obeys ``F e_dot ~ -M K_i int e``: a slow pole at
``M K_i / F`` (seconds on the wrist), so the integral also acts through ``F^ omega_q``, which puts that
pole back near ``omega_q``.

For the closed loop ``e_dot = -K_p e - K_i int e`` (exact model) we choose ``K_p = 2 omega``,
``K_i = omega^2`` (critically damped) with ``omega = 6.5 rad/s`` on the vehicle
(over four times the fastest task gain, 1.5 /s, and three times below its thrusters' 20 rad/s: a 0.05 s lag;
at 5 rad/s the force loop of the Sec. 5.3 high-gain case, lambda_f b_e = 5.4, grows an oscillation through
the vehicle's lag) and ``omega = 20 rad/s``
on the joints: the wrist links weigh grams of inertia against newton-metres of coupling torque (the 10 N
disturbance on E alone puts ~2 N m on them), so their integral must act within ~0.1 s. Both are far
below the 1 kHz loop rate (``K_p dt <= 0.04``). Why this law: it is the velocity-level
counterpart of computed torque, it needs no force model, and its integral term is what lets a kinematic
force task regulate a contact force through velocities.

Effort limits: the vehicle part ``tau_v`` (a wrench in B) is allocated to the thrusters within their limits;
the joint part is clipped to the joints' effort limits. Anti-windup: the integral stops on the components
whose effort saturated (all six vehicle components when any thruster saturates).

Any thruster set: a vehicle whose thrust map ``B`` has rank < 6 cannot produce the wrenches of ``U``, the
left null space of ``B``; the allocation (the best bounded least-squares thrust) drops them from the request,
so they are left to the restoring forces. The velocity errors those wrenches alone would correct are the
directions ``M_vv^-1 U`` (``M_vv``: the model's vehicle block of the mass matrix): the vehicle part of the
error, and of the integral, is projected off them,

    e_v <- e_v - M_vv^-1 U U^T M_vv e_v      (so U^T M_vv e_v = 0 after it),

an oblique projection that leaves ``M_vv e_v`` with exactly the part the allocation delivers: the thrusters get
what they would get without it, the joint torques no longer brace for vehicle accelerations the thrusters
cannot make (the ``M_qv e_v`` coupling), and the integral cannot wind up on the unactuated axes.
(With the vehicle gains equal on its six components, the default; a Euclidean projection of the velocity
error would instead mix the roll rate into the sway request through ``U``'s force components.) A fully
actuated vehicle skips the projection: its arithmetic is unchanged.

The law runs compiled (:mod:`uvms_wbc._sim`: the model terms on Pinocchio's C++ API, the allocation of
:meth:`~uvms_wbc.model.ThrusterSet.allocate`); this class holds its settings and wraps it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_wbc import _sim
from uvms_wbc.exceptions import ParameterError, ShapeError, ThrusterAllocationError
from uvms_wbc.model.robot import UVMS
from uvms_wbc.model.thrusters import Allocation
from uvms_wbc.sim.compiled import compiled_dynamics, joint_friction
from uvms_wbc.validation import as_count, as_real_array, as_scalar, as_vector


@dataclass(frozen=True)
class ControlOutput:
    """One control step: the commanded generalized forces after saturation, the thrusts, what saturated."""

    tau: np.ndarray            # (nv,) applied: [B u, clipped tau_q]
    tau_requested: np.ndarray  # (nv,) before saturation
    thrust: np.ndarray         # (k,) thruster commands [N]
    allocation: Allocation | None
    saturated: np.ndarray      # (nv,) bool


class VelocityController:
    """Tracks zeta* with the law in the module doc, on the controller's model ``model``."""

    def __init__(self, model: UVMS, omega: float = 6.5, omega_joints: float = 20.0,
                 kp: float | np.ndarray | None = None, ki: float | np.ndarray | None = None, model_every: int = 1):
        if model.thrusters is None:
            raise ParameterError("the velocity controller needs thrusters: give [thrusters] in the parameter file")
        nv = model.nv
        omega = as_scalar(omega, "VelocityController: omega [rad/s]", low=0.0)
        omega_joints = as_scalar(omega_joints, "VelocityController: omega_joints [rad/s]", low=0.0)
        w = np.concatenate([np.full(6, omega), np.full(nv - 6, omega_joints)])
        self.model = model
        self.kp = _gains(2.0 * w if kp is None else kp, nv, "kp")
        self.ki = _gains(w**2 if ki is None else ki, nv, "ki")
        # evaluate M^, n^_0 every this many steps, hold them between
        self.model_every = as_count(model_every, "VelocityController: model_every", low=1, high=1_000_000)
        thrusters = model.thrusters
        # no columns on a fully actuated vehicle: no projection, the rank-6 arithmetic as it always was
        unactuated = np.zeros((6, 0)) if thrusters.fully_actuated else thrusters.unactuated_basis
        self.dynamics = compiled_dynamics(model, friction=False)    # M^, n^_0; its friction vector is F^
        self.core = _sim.VelocityController(self.dynamics, thrusters.compiled, self.kp, self.ki, float(omega_joints),
                                            joint_friction(model), np.ascontiguousarray(unactuated),
                                            model.bounds.effort_lower[6:], model.bounds.effort_upper[6:],
                                            self.model_every)

    @property
    def integral(self) -> np.ndarray:
        """(nv,) the integral of the velocity error (a copy)."""
        return self.core.integral

    @integral.setter
    def integral(self, value: np.ndarray) -> None:
        self.core.integral = np.asarray(value, float)

    def reset(self) -> None:
        """Forget the integral and the cached model terms (a new run)."""
        self.core.reset()

    def step(self, q: np.ndarray, v: np.ndarray, zeta_ref: np.ndarray, dt: float) -> ControlOutput:
        """The generalized forces for one control period ``dt`` [s]."""
        q = self.model.check_configuration(q)
        v = self.model.check_velocity(v)
        zeta_ref = self.model.check_velocity(zeta_ref, "VelocityController.step: zeta_ref")
        dt = as_scalar(dt, "VelocityController.step: dt [s]", low=0.0, low_open=True)
        ok, tau, tau_req, thrust, thrust_sat, saturated = self.core.step(q, v, zeta_ref, dt)
        if not ok:
            raise ThrusterAllocationError("thrust allocation did not converge")
        wrench = tau[:6].copy()
        alloc = Allocation(thrust, wrench, tau_req[:6].copy(), thrust_sat,
                           float(np.linalg.norm(wrench - tau_req[:6])))
        return ControlOutput(tau, tau_req, thrust, alloc, saturated)


def _gains(x: object, nv: int, name: str) -> np.ndarray:
    """A gain (a scalar or (nv,)) as a fresh (nv,) vector of finite values >= 0 [1/s or 1/s^2]."""
    arr = as_real_array(x, f"VelocityController: {name}")
    if arr.ndim > 1 or arr.size not in (1, nv):
        raise ShapeError(f"VelocityController: {name} must be a scalar or have shape ({nv},), got {arr.shape}")
    arr = as_vector(np.broadcast_to(arr, (nv,)).copy(), nv, f"VelocityController: {name}")
    if np.any(arr < 0):
        raise ParameterError(f"VelocityController: {name}: gains must be >= 0, got {arr.min():g}")
    return arr
