"""Test helpers: the fixed-step integrators in Python, as ``uvms_wbc.model.integrators`` held them before the
compiled plant (uvms_wbc._sim.Plant) became their one implementation in the package. Used by the Python plant
oracle (tests/_python_plant.py) and to integrate a given acceleration (the energy tests); checked against closed
forms in tests/test_integrators_reference.py. The text below is the original's.

Fixed-step integrators of ``zeta_dot = f(q, zeta)`` on the configuration manifold.

``q`` lives on SE(3) x R^n, so every position update is ``q (+) zeta dt`` (Pinocchio's ``integrate``), never
a plain sum. RK4 stages are taken from the step's start configuration with the stage velocities (a
Runge-Kutta-Munthe-Kaas scheme truncated at first order in the Lie bracket: local error O(dt^3) in q,
which is below the plant's other modelling errors at 1 kHz). The semi-implicit Euler step (velocity first,
then position with the new velocity) costs one evaluation and is symplectic for the conservative part.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

Acceleration = Callable[[np.ndarray, np.ndarray], np.ndarray]


def rk4_step(model: pin.Model, q: np.ndarray, v: np.ndarray, accel: Acceleration,
             dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of ``(q, v)`` with ``v_dot = accel(q, v)``; returns ``(q_next, v_next)``."""
    a1 = accel(q, v)
    v2 = v + 0.5 * dt * a1
    q2 = pin.integrate(model, q, 0.5 * dt * v)
    a2 = accel(q2, v2)
    v3 = v + 0.5 * dt * a2
    q3 = pin.integrate(model, q, 0.5 * dt * v2)
    a3 = accel(q3, v3)
    v4 = v + dt * a3
    q4 = pin.integrate(model, q, dt * v3)
    a4 = accel(q4, v4)
    q_next = pin.integrate(model, q, dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4))
    v_next = v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_next, v_next


def semi_implicit_euler_step(model: pin.Model, q: np.ndarray, v: np.ndarray, accel: Acceleration,
                             dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``v' = v + dt accel(q, v)``, ``q' = q (+) v' dt``."""
    v_next = v + dt * accel(q, v)
    return pin.integrate(model, q, dt * v_next), v_next
