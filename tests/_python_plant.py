"""Test oracle: the plant step in Python, as it was before the compiled plant (uvms_wbc._sim) replaced it.

Kept only to check :class:`uvms_wbc.sim.plant.Plant` against; its dynamics are the Python oracle's
(tests/_python_dynamics.py). ``hold=True`` evaluates ``external`` once per step, at the start state, and holds
its wrench through the RK4 stages, as the compiled plant does with a Python wrench; ``hold=False`` (the
original) evaluates it at every stage, as the compiled plant does with its own contact. The text below is the
original's.

One step of the plant (the true model) on the configuration manifold.

Default method: semi-implicit (symplectic) Euler with the joint friction taken implicitly,

    (M + dt F) zeta' = M zeta + dt (tau + J^T f - n_0),     q' = q (+) zeta' dt,

where ``n_0`` is everything in ``n`` but the viscous joint friction ``F qdot``. Friction of up to
30 N m s on wrist links of ~0.004 kg m^2 makes an explicit step unstable above ~1.2 ms; implicit in ``F``
it is stable at any step, and the rest of the dynamics is slow enough for 1 kHz. ``"rk4"`` is the classical
Runge-Kutta step (4 evaluations), for reference runs.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
from _python_dynamics import python_dynamics
from _python_integrators import rk4_step

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model.robot import UVMS

ExternalWrench = Callable[[UVMS, np.ndarray], np.ndarray]

INTEGRATORS = ("semi-implicit-euler", "rk4")


class PythonPlant:
    """The true UVMS and its state.

    ``external(robot, v)`` gives the (6,) wrench on E in I; it is called right after ``robot``'s dynamics at
    the current configuration, so it can read frames with ``robot.frame_state`` at no extra cost.
    """

    def __init__(self, robot: UVMS, q: np.ndarray, v: np.ndarray, method: str = "semi-implicit-euler",
                 thruster_lag: float = 0.0, hold: bool = False):
        self.robot = robot
        self.hold = hold
        self._no_friction = robot.with_options(friction=False)
        self._F = np.concatenate([np.zeros(6), robot.joint_friction if robot.friction_enabled else
                                  np.zeros(robot.n_joints)])
        self._diag = np.diag_indices(robot.nv)
        self.q = robot.check_configuration(q).copy()
        self.v = robot.check_velocity(v).copy()
        if method not in INTEGRATORS:
            raise ParameterError(f"unknown integrator '{method}' (choose from {', '.join(INTEGRATORS)})")
        self.method = method
        self.thruster_lag = float(thruster_lag)
        self.tau_v = np.zeros(6)      # wrench the thrusters deliver now, in B (first-order lag on the command)

    def step(self, tau: np.ndarray, external: ExternalWrench, dt: float) -> None:
        """Advance the state by ``dt`` [s] under generalized forces ``tau`` (held over the step); the vehicle
        part goes through the thrusters' first-order lag when ``thruster_lag`` > 0."""
        if self.thruster_lag > 0.0:
            self.tau_v += (dt / (self.thruster_lag + dt)) * (tau[:6] - self.tau_v)
            tau = np.concatenate([self.tau_v, tau[6:]])
        else:
            self.tau_v = np.asarray(tau[:6], float).copy()
        if self.method == "rk4":
            robot = self.robot
            held = None
            if self.hold:
                python_dynamics(robot, self.q, self.v)             # the start state's kinematics
                held = np.asarray(external(robot, self.v), float)

            def accel(q, v):
                M, n = python_dynamics(robot, q, v)
                f = held if held is not None else external(robot, v)
                return np.linalg.solve(M, tau - n + robot.frame_state(robot.ee_frame_id)[1].T @ f)

            self.q, self.v = rk4_step(robot.model, self.q, self.v, accel, dt)
            return
        r = self._no_friction
        q, v = self.q, self.v
        M, n0 = python_dynamics(r, q, v)
        f = external(r, v)
        rhs = tau - n0 - self._F * v + r.frame_state(r.ee_frame_id)[1].T @ f
        M[self._diag] += dt * self._F
        self.v = v + dt * np.linalg.solve(M, rhs)
        self.q = pin.integrate(r.model, q, self.v * dt)
