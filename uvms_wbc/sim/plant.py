"""One step of the plant (the true model) on the configuration manifold, compiled (:mod:`uvms_wbc._sim`).

Default method: semi-implicit (symplectic) Euler with the joint friction taken implicitly,

    (M + dt F) zeta' = M zeta + dt (tau + J^T f - n_0),     q' = q (+) zeta' dt,

where ``n_0`` is everything in ``n`` but the viscous joint friction ``F qdot``. Friction of up to
30 N m s on wrist links of ~0.004 kg m^2 makes an explicit step unstable above ~1.2 ms; implicit in ``F``
it is stable at any step, and the rest of the dynamics is slow enough for 1 kHz. ``"rk4"`` is the classical
Runge-Kutta step (4 evaluations), for reference runs: compiled too when the simulator drives it (the contact
and disturbance are the compiled ones), in Python (:func:`uvms_wbc.model.integrators.rk4_step`) when
:meth:`Plant.step` is given a Python ``external`` function, which it must evaluate at every stage.

The state lives in the compiled plant; :attr:`Plant.q` and :attr:`Plant.v` are copies of it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from uvms_wbc import _sim
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model.integrators import rk4_step
from uvms_wbc.model.robot import UVMS
from uvms_wbc.sim.compiled import compiled_dynamics
from uvms_wbc.validation import as_vector

ExternalWrench = Callable[[UVMS, np.ndarray], np.ndarray]

INTEGRATORS = ("semi-implicit-euler", "rk4")


class Plant:
    """The true UVMS and its state.

    ``external(robot, v)`` gives the (6,) wrench on E in I; it is called with ``robot``'s joint kinematics at the
    current configuration, so it can read frames with ``robot.frame_state`` at no extra cost. ``None``: no wrench.
    """

    def __init__(self, robot: UVMS, q: np.ndarray, v: np.ndarray, method: str = "semi-implicit-euler",
                 thruster_lag: float = 0.0):
        self.robot = robot
        self._no_friction = robot.with_options(friction=False)
        q = robot.check_configuration(q).copy()
        v = robot.check_velocity(v).copy()
        if method not in INTEGRATORS:
            raise ParameterError(f"unknown integrator '{method}' (choose from {', '.join(INTEGRATORS)})")
        self.method = method
        self.thruster_lag = float(thruster_lag)
        self.dynamics = compiled_dynamics(robot, friction=False)   # its friction vector is the plant's F
        tool = robot.tool_frame_id if robot.tool_frame_id is not None else -1
        self.core = _sim.Plant(self.dynamics, robot.ee_frame_id, tool, q, v, INTEGRATORS.index(method),
                               self.thruster_lag)

    @property
    def q(self) -> np.ndarray:
        """(nq,) configuration (a copy)."""
        return self.core.q

    @q.setter
    def q(self, value: np.ndarray) -> None:
        self.core.set_state(self.robot.check_configuration(value), self.core.v)

    @property
    def v(self) -> np.ndarray:
        """(nv,) velocity ``zeta`` (a copy)."""
        return self.core.v

    @v.setter
    def v(self, value: np.ndarray) -> None:
        self.core.set_state(self.core.q, self.robot.check_velocity(value))

    @property
    def tau_v(self) -> np.ndarray:
        """(6,) wrench the thrusters deliver now, in B (first-order lag on the command)."""
        return self.core.tau_v

    @tau_v.setter
    def tau_v(self, value: np.ndarray) -> None:
        self.core.tau_v = as_vector(value, 6, "tau_v")

    def step(self, tau: np.ndarray, external: ExternalWrench | None, dt: float) -> None:
        """Advance the state by ``dt`` [s] under generalized forces ``tau`` (held over the step); the vehicle
        part goes through the thrusters' first-order lag when ``thruster_lag`` > 0."""
        tau = np.asarray(tau, float)
        if self.method == "rk4" and external is not None:
            self._python_rk4(tau, external, float(dt))
            return
        f = np.zeros(6)
        if external is not None:
            r, q = self._no_friction, self.core.q
            pin.computeJointJacobians(r.model, r.data, q)      # what frame_state reads
            f = np.asarray(external(r, self.core.v), float)
        self.core.step(tau, f, float(dt))

    def _python_rk4(self, tau: np.ndarray, external: ExternalWrench, dt: float) -> None:
        if self.thruster_lag > 0.0:
            tau_v = self.tau_v + (dt / (self.thruster_lag + dt)) * (tau[:6] - self.tau_v)
        else:
            tau_v = tau[:6].copy()
        self.tau_v = tau_v
        tau = np.concatenate([tau_v, tau[6:]])
        robot = self.robot

        def accel(q, v):
            M, n = robot.dynamics_unchecked(q, v)
            f = external(robot, v)
            return np.linalg.solve(M, tau - n + robot.frame_state(robot.ee_frame_id)[1].T @ f)

        q, v = rk4_step(robot.model, self.core.q, self.core.v, accel, dt)
        self.core.set_state(q, v)
