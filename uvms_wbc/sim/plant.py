"""One step of the plant (the true model) on the configuration manifold, compiled (:mod:`uvms_wbc._sim`).

Default method: semi-implicit (symplectic) Euler with the joint friction taken implicitly,

    (M + dt F) zeta' = M zeta + dt (tau + J^T f - n_0),     q' = q (+) zeta' dt,

where ``n_0`` is everything in ``n`` but the viscous joint friction ``F qdot``. Friction of up to
30 N m s on wrist links of ~0.004 kg m^2 makes an explicit step unstable above ~1.2 ms; implicit in ``F``
it is stable at any step, and the rest of the dynamics is slow enough for 1 kHz. ``"rk4"`` is the classical
Runge-Kutta step (4 evaluations), for reference runs; its stages start from the step's start configuration
and move along the stage velocities (``q (+) zeta dt``, Pinocchio's ``integrate``: a Runge-Kutta-Munthe-Kaas
step truncated at first order in the Lie bracket, local error O(dt^3) in q).

Both methods are the compiled step alone. The generalized forces ``tau`` are held over the step, and so is
the wrench of a Python ``external`` function given to :meth:`Plant.step`: it is evaluated once, at the state
the step starts from, and held through the step (a zero-order hold; the semi-implicit step evaluates only that
state anyway). A run's own contact and disturbance do not pass through ``external``: the simulator sets them in
the compiled step, which evaluates the contact at every RK4 stage and holds the disturbance over the step, as
here. For a user's wrench the hold is the one
approximation: each RK4 stage sees the wrench of the step's start instead of its own, off by about ``dt``
times the wrench's rate of change (first order in ``dt``, where the rest of the step is fourth): 0.1 N for a
wrench changing by 100 N/s over a 1 ms step. A wrench that changes much faster within a step belongs in the
compiled step, or needs a smaller ``dt``.

The state lives in the compiled plant; :attr:`Plant.q` and :attr:`Plant.v` are copies of it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from uvms_wbc import _sim
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model.robot import UVMS
from uvms_wbc.sim.compiled import compiled_dynamics
from uvms_wbc.validation import as_scalar, as_vector

ExternalWrench = Callable[[UVMS, np.ndarray], np.ndarray]

INTEGRATORS = ("semi-implicit-euler", "rk4")

MAX_STEP = 1.0
"""The longest step [s] :meth:`Plant.step` takes: a plant step longer than a second is no simulation step
(the compiled step refuses it too)."""


class Plant:
    """The true UVMS and its state.

    ``external(robot, v)`` gives the (6,) wrench on E in I [N, N m], held over the step; it is called once per
    step with ``robot``'s joint kinematics at the step's start configuration (so it can read frames with
    ``robot.frame_state`` at no extra cost) and the start velocity ``v``. ``None``: no wrench.
    """

    def __init__(self, robot: UVMS, q: np.ndarray, v: np.ndarray, method: str = "semi-implicit-euler",
                 thruster_lag: float = 0.0):
        self.robot = robot
        self._no_friction = robot.with_options(friction=False)
        q = robot.check_configuration(q).copy()
        v = robot.check_velocity(v).copy()
        if not isinstance(method, str) or method not in INTEGRATORS:
            raise ParameterError(f"unknown integrator '{method}' (choose from {', '.join(INTEGRATORS)})")
        self.method = method
        self.thruster_lag = as_scalar(thruster_lag, "Plant: thruster_lag", low=0.0)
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
        """Advance the state by ``dt`` [s] under generalized forces ``tau`` and the wrench ``external`` gives at the
        start state, both held over the step; the vehicle part of ``tau`` goes through the thrusters'
        first-order lag when ``thruster_lag`` > 0.

        ``dt`` must be in (0, :data:`MAX_STEP`]; ``tau`` (nv,) and the wrench real and finite. A step whose state
        becomes non-finite raises :class:`~uvms_wbc.exceptions.NonFiniteError` naming the channel (``q`` or
        ``v``) and leaves the plant at the state it started from."""
        dt = as_scalar(dt, "Plant.step: dt", low=0.0, low_open=True, high=MAX_STEP)
        tau = as_vector(tau, self.robot.nv, "Plant.step: tau")
        f = np.zeros(6)
        if external is not None and not callable(external):
            raise ParameterError(f"Plant.step: external must be None or a function (robot, v) -> wrench (6,), "
                                 f"got a {type(external).__name__}")
        if external is not None:
            r, q = self._no_friction, self.core.q
            pin.computeJointJacobians(r.model, r.data, q)      # what frame_state reads
            f = as_vector(external(r, self.core.v), 6, "Plant.step: the wrench of external")
        self.core.step(tau, f, dt)

