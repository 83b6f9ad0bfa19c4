"""The velocity controller's closed loop and the plant's friction step against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from uvms_wbc.control.velocity_controller import VelocityController
from uvms_wbc.sim.plant import Plant


def _no_wrench(robot, v):
    return np.zeros(6)


def _closed_loop_error(robot, ref: np.ndarray, duration: float, dt: float = 1e-3):
    """Run the controller on the exact model (its own, no friction, no disturbance) from rest towards the
    constant reference ``ref``; returns times and the velocity errors (K, nv)."""
    q0 = robot.configuration(position=[0.0, 0.0, 2.0], joints=np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0]))
    plant = Plant(robot, q0, np.zeros(robot.nv))
    ctrl = VelocityController(robot)
    ts, errors = [], []
    for k in range(round(duration / dt) + 1):
        ts.append(k * dt)
        errors.append(ref - plant.v)
        out = ctrl.step(plant.q, plant.v, ref, dt)
        assert not out.saturated.any()
        plant.step(out.tau, _no_wrench, dt)
    return np.array(ts), np.array(errors)


@pytest.mark.parametrize(("index", "size", "omega", "tol"), [
    (0, 0.02, 6.5, 0.01),      # vehicle surge [m/s]
    (5, 0.02, 6.5, 0.01),      # vehicle yaw rate [rad/s]
    (7, 0.1, 20.0, 0.025),     # shoulder joint rate [rad/s]
    (10, 0.1, 20.0, 0.025),    # wrist joint rate [rad/s]
])
def test_a_velocity_step_is_the_critically_damped_closed_form(robot, index, size, omega, tol):
    """With an exact model the loop is e' = -K_p e - K_i int e per component; the gains are chosen for
    K_p = 2 omega, K_i = omega^2, so a step e(0) = e0 decays as e0 (1 - omega t) exp(-omega t) (omega =
    6.5 rad/s on the vehicle, 20 rad/s on the joints), and the other components stay at rest. ``tol``
    (of e0) covers the 1 kHz discretisation, O(omega dt)."""
    exact = robot.with_options(friction=False)
    ref = np.zeros(exact.nv)
    ref[index] = size
    t, e = _closed_loop_error(exact, ref, duration=6.0 / omega)
    closed = size * (1.0 - omega * t) * np.exp(-omega * t)
    assert np.max(np.abs(e[:, index] - closed)) <= tol * size
    others = np.delete(np.arange(exact.nv), index)
    assert np.max(np.abs(e[:, others])) <= 1e-9
    # the closed form crosses zero at t = 1 / omega and undershoots by e0 / e^2 at t = 2 / omega
    assert np.min(e[:, index]) == pytest.approx(-size * np.exp(-2.0), abs=tol * size)


def test_the_default_gains_are_two_omega_and_omega_squared(robot):
    ctrl = VelocityController(robot, omega=3.0, omega_joints=7.0)
    np.testing.assert_allclose(ctrl.kp, [6.0] * 6 + [14.0] * 6)
    np.testing.assert_allclose(ctrl.ki, [9.0] * 6 + [49.0] * 6)


# ---------------------------------------------------------------------- plant
def _frozen_step(robot, q, v, tau, dt):
    """Backward Euler in F and the exact solution of M v' = r - F v over one step, with M and
    r = tau - n_0(q, v) frozen at the step's start (n_0: everything but the joint friction)."""
    M, n = robot.dynamics(q, v)
    F = np.concatenate([np.zeros(6), robot.joint_friction])
    r = tau - (n - F * v)
    backward = np.linalg.solve(M + dt * np.diag(F), M @ v + dt * r)
    A = -np.linalg.solve(M, np.diag(F))
    b = np.linalg.solve(M, r)
    aug = np.zeros((robot.nv + 1, robot.nv + 1))
    aug[:-1, :-1], aug[:-1, -1] = A, b
    exact = (expm(aug * dt) @ np.append(v, 1.0))[:-1]
    return backward, exact


@pytest.mark.parametrize("seed", range(3))
def test_the_plant_takes_the_friction_implicitly(robot, seed):
    """The plant's step is backward Euler in the friction (stable however stiff), forward in the rest, and
    the position follows with the new velocity."""
    rng = np.random.default_rng(seed)
    q = robot.configuration(position=rng.normal(size=3), rpy=rng.uniform(-0.4, 0.4, 3),
                            joints=rng.uniform(-1.5, 1.5, robot.n_joints))
    v = 0.3 * rng.normal(size=robot.nv)
    tau = robot.restoring_forces(q) + rng.normal(size=robot.nv) * np.r_[[20.0] * 6, [2.0] * 6]
    for dt in (1e-3, 2e-2):
        plant = Plant(robot, q, v)
        plant.step(tau, _no_wrench, dt)
        backward, exact = _frozen_step(robot, q, v, tau, dt)
        np.testing.assert_allclose(plant.v, backward, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(plant.q, robot.integrate(q, plant.v, dt), rtol=0, atol=1e-14)
        # the stiff wrist: its exact rate change is bounded by the free decay; backward Euler's too
        assert np.all(np.isfinite(plant.v)) and np.linalg.norm(plant.v - exact) < np.linalg.norm(plant.v - v) + 1.0


def test_the_friction_step_converges_to_the_exact_one_at_first_order(robot):
    """Backward Euler's one-step error against exp(A dt) is O(dt^2): halving dt quarters it (the wrist's
    F/M ~ 1500 /s is resolved only below ~1e-4 s, so the ratio is taken there)."""
    rng = np.random.default_rng(4)
    q = robot.configuration(joints=rng.uniform(-1.0, 1.0, robot.n_joints))
    v = 0.3 * rng.normal(size=robot.nv)
    tau = robot.restoring_forces(q)
    errs = []
    for dt in (4e-5, 2e-5, 1e-5):
        plant = Plant(robot, q, v)
        plant.step(tau, _no_wrench, dt)
        errs.append(np.linalg.norm(plant.v - _frozen_step(robot, q, v, tau, dt)[1]))
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.15)
    assert errs[1] / errs[2] == pytest.approx(4.0, rel=0.15)



@pytest.mark.parametrize("index", [7, 10])
def test_with_friction_the_step_response_is_the_compensated_closed_form(robot, index):
    """With the joint friction F in the (exact) model and its compensation F (qdot* + omega_q int e), the
    loop is M (e' + K_p e + K_i int e) = -F (e + W int e), W = diag(omega). With y = e + W int e this is
    y' = -(W + M^-1 F) y and (int e)' = y - W int e: a linear system whose solution (M frozen at the start:
    the arm moves by ~0.01 rad) the simulated error must follow, the wrist's F / M ~ 1500 /s included."""
    ref = np.zeros(robot.nv)
    ref[index] = 0.1
    t, e = _closed_loop_error(robot, ref, duration=0.3)
    q0 = robot.configuration(position=[0.0, 0.0, 2.0], joints=np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0]))
    M = robot.mass_matrix(q0)
    F = np.diag(np.concatenate([np.zeros(6), robot.joint_friction]))
    W = np.diag(np.concatenate([np.full(6, 6.5), np.full(6, 20.0)]))
    nv = robot.nv
    A = np.block([[-W, np.eye(nv)], [np.zeros((nv, nv)), -(W + np.linalg.solve(M, F))]])
    z0 = np.concatenate([np.zeros(nv), ref])                   # int e = 0, y = e0
    step = expm(A * (t[1] - t[0]))                             # exact over one uniform sample interval
    z = [z0]
    for _ in t[1:]:
        z.append(step @ z[-1])
    closed = np.array([zk[nv:] - W @ zk[:nv] for zk in z])
    assert np.max(np.abs(e - closed)) <= 0.03 * 0.1
    assert abs(e[250, index]) < 0.05 * 0.1                     # within 5 % of the step by t = 0.25 s


def test_reset_forgets_the_integral_and_the_held_model_terms(robot):
    exact = robot.with_options(friction=False)
    ctrl = VelocityController(exact, model_every=1000)
    q = exact.configuration(position=[0.0, 0.0, 2.0])
    ref = np.zeros(exact.nv)
    ref[0] = 0.02
    first = ctrl.step(q, np.zeros(exact.nv), ref, 1e-3).tau
    q2 = exact.configuration(position=[0.0, 0.0, 2.0], rpy=[0.3, 0.0, 0.0])
    held = ctrl.step(q2, np.zeros(exact.nv), ref, 1e-3).tau       # M and n of the first call, held
    ctrl.reset()
    assert np.all(ctrl.integral == 0.0)
    again = ctrl.step(q2, np.zeros(exact.nv), ref, 1e-3).tau      # re-evaluated at q2, integral restarted
    fresh = VelocityController(exact).step(q2, np.zeros(exact.nv), ref, 1e-3).tau
    np.testing.assert_allclose(again, fresh, rtol=1e-12, atol=1e-9)
    assert not np.allclose(held, fresh, atol=1e-3)                  # held terms differ (rolled: restoring)
    assert not np.allclose(first, held)                             # the integral grew between the steps


def test_given_gains_are_used_and_negative_ones_refused(robot):
    from uvms_wbc.exceptions import ParameterError

    ctrl = VelocityController(robot, kp=0.5, ki=np.linspace(0.0, 0.9, robot.nv))
    np.testing.assert_array_equal(ctrl.kp, np.full(robot.nv, 0.5))
    np.testing.assert_array_equal(ctrl.ki, np.linspace(0.0, 0.9, robot.nv))
    VelocityController(robot, kp=0.0, ki=0.0)                                  # zero is allowed
    for kwargs in ({"kp": -0.1}, {"ki": -0.1}):
        with pytest.raises(ParameterError, match="gains must be >= 0"):
            VelocityController(robot, **kwargs)
    with pytest.raises(ParameterError, match="model_every"):
        VelocityController(robot, model_every=0)


def test_model_terms_are_held_for_model_every_steps(robot):
    """At zero error the request is n^_0 of the configuration whose terms are held: with model_every = 4,
    calls 0-3 use the first configuration, calls 4-5 the fifth (n^_0 at rest = the restoring forces)."""
    exact = robot.with_options(friction=False)
    ctrl = VelocityController(exact, model_every=4)
    qs = [exact.configuration(position=[0.0, 0.0, 2.0], rpy=[0.1 * k, -0.05 * k, 0.0]) for k in range(6)]
    zero = np.zeros(exact.nv)
    got = [ctrl.step(q, zero, zero, 1e-3).tau_requested for q in qs]
    held = [0, 0, 0, 0, 4, 4]
    for k, j in enumerate(held):
        np.testing.assert_allclose(got[k], exact.restoring_forces(qs[j]), rtol=1e-12, atol=1e-9)
    assert not np.allclose(got[0], got[4], atol=1e-3)


def test_joint_torques_are_clipped_to_their_limits_and_their_integral_stops(robot):
    ctrl = VelocityController(robot)
    q = robot.configuration(position=[0.0, 0.0, 2.0], joints=np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0]))
    ref = np.zeros(robot.nv)
    ref[6], ref[7] = 200.0, -200.0                      # far beyond the shoulder's effort, either way
    out = ctrl.step(q, np.zeros(robot.nv), ref, 1e-3)
    lo, hi = robot.bounds.effort_lower[6:], robot.bounds.effort_upper[6:]
    assert out.tau_requested[6] > hi[0] and out.tau_requested[7] < lo[1]
    assert out.tau[6] == hi[0] and out.tau[7] == lo[1]
    within = (out.tau_requested[6:] >= lo) & (out.tau_requested[6:] <= hi)
    np.testing.assert_array_equal(out.saturated[6:], ~within)
    np.testing.assert_array_equal(out.tau[6:][within], out.tau_requested[6:][within])
    assert np.all(ctrl.integral[6:][~within] == 0.0) and np.all(ctrl.integral[6:][within] != 0.0)
