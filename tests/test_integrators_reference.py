"""The fixed-step integrators against closed forms: the Python ones the oracle plant uses
(tests/_python_integrators.py) on a harmonic oscillator in the joints (a vector space, so classical orders
apply), the compiled plant's RK4 on the UVMS against its own converged solution, and the plant's thruster lag
against its first-order step response."""

from __future__ import annotations

import numpy as np
import pytest
from _python_integrators import rk4_step, semi_implicit_euler_step

from uvms_wbc.sim.plant import Plant

OMEGA = 3.0


def _oscillator(robot):
    """zeta_dot = -omega^2 (joint angles) on the joints, the vehicle at rest: q_j(t) = a cos(w t) + b sin(w t)."""
    def accel(q, v):
        a = np.zeros(robot.nv)
        a[6:] = -OMEGA**2 * robot.joint_angles(q)
        return a
    return accel


def _start(robot):
    q0 = robot.configuration(joints=[0.3, -0.2, 0.1, 0.4, -0.3, 0.2])
    v0 = np.concatenate([np.zeros(6), [0.5, 0.1, -0.4, 0.2, 0.3, -0.1]])
    return q0, v0


def _exact(robot, q0, v0, t):
    a, b = robot.joint_angles(q0), v0[6:] / OMEGA
    return a * np.cos(OMEGA * t) + b * np.sin(OMEGA * t), OMEGA * (-a * np.sin(OMEGA * t) + b * np.cos(OMEGA * t))


def test_rk4_one_step_error_is_fifth_order(robot):
    q0, v0 = _start(robot)
    accel = _oscillator(robot)
    errs = []
    for dt in (0.08, 0.04, 0.02):
        q, v = rk4_step(robot.model, q0, v0, accel, dt)
        qe, ve = _exact(robot, q0, v0, dt)
        errs.append(np.linalg.norm(robot.joint_angles(q) - qe) + np.linalg.norm(v[6:] - ve) / OMEGA)
        np.testing.assert_allclose(q[:7], q0[:7], atol=1e-15)       # the vehicle stays
    assert errs[0] / errs[1] == pytest.approx(32.0, rel=0.2)
    assert errs[1] / errs[2] == pytest.approx(32.0, rel=0.2)


def test_rk4_over_a_period_returns_to_the_start(robot):
    q0, v0 = _start(robot)
    accel = _oscillator(robot)
    q, v = q0, v0
    steps = 200
    for _ in range(steps):
        q, v = rk4_step(robot.model, q, v, accel, 2.0 * np.pi / OMEGA / steps)
    np.testing.assert_allclose(robot.joint_angles(q), robot.joint_angles(q0), atol=1e-8)
    np.testing.assert_allclose(v, v0, atol=1e-7)


def test_semi_implicit_euler_keeps_the_oscillators_energy_bounded(robot):
    """Velocity first, then the position with the new velocity: symplectic, so the energy of the oscillator
    oscillates by O(w dt) but does not drift (explicit Euler gains a factor (1 + (w dt)^2) per step)."""
    q0, v0 = _start(robot)
    accel = _oscillator(robot)
    dt = 0.01

    def energy(q, v):
        return float(np.sum(v[6:] ** 2) + OMEGA**2 * np.sum(robot.joint_angles(q) ** 2))

    e0 = energy(q0, v0)
    q, v = q0, v0
    worst = 0.0
    for _ in range(3000):                               # ~14 periods
        q, v = semi_implicit_euler_step(robot.model, q, v, accel, dt)
        worst = max(worst, abs(energy(q, v) / e0 - 1.0))
    assert worst < 2.0 * OMEGA * dt
    # and one step is exactly v' = v + dt a(q, v), q' = q (+) v' dt (the new velocity moves the position)
    q1, v1 = semi_implicit_euler_step(robot.model, q0, v0, accel, dt)
    np.testing.assert_allclose(robot.joint_angles(q1), robot.joint_angles(q0) + dt * v1[6:], atol=1e-14)
    np.testing.assert_allclose(v1[6:], v0[6:] - dt * OMEGA**2 * robot.joint_angles(q0), atol=1e-14)


def test_the_thruster_lag_is_a_first_order_step_response(robot):
    """tau_v obeys T tau_v' = tau - tau_v, taken implicitly: after k steps of dt from zero, the delivered
    wrench is (1 - (T / (T + dt))^k) tau, which tends to 1 - exp(-t / T) as dt shrinks."""
    lag, dt = 0.15, 1e-3
    q = robot.configuration(position=[0.0, 0.0, 2.0])
    plant = Plant(robot, q, np.zeros(robot.nv), thruster_lag=lag)
    tau = np.concatenate([[40.0, -20.0, 10.0, 3.0, -2.0, 1.0], np.zeros(robot.n_joints)])
    k = 150
    for _ in range(k):
        plant.step(tau, lambda r, v: np.zeros(6), dt)
    np.testing.assert_allclose(plant.tau_v, (1.0 - (lag / (lag + dt)) ** k) * tau[:6], rtol=1e-12)
    np.testing.assert_allclose(plant.tau_v, (1.0 - np.exp(-k * dt / lag)) * tau[:6], rtol=5e-3)
    no_lag = Plant(robot, q, np.zeros(robot.nv))
    no_lag.step(tau, lambda r, v: np.zeros(6), dt)
    np.testing.assert_array_equal(no_lag.tau_v, tau[:6])


def test_the_plant_moves_under_the_lagged_wrench(robot):
    """One step of the lagged plant from rest equals one step of an unlagged plant given the delivered
    wrench dt / (T + dt) tau."""
    lag, dt = 0.15, 1e-3
    q = robot.configuration(position=[0.0, 0.0, 2.0])
    tau = robot.restoring_forces(q) + np.concatenate([[40.0, -20.0, 10.0, 3.0, -2.0, 1.0], np.zeros(6)])
    lagged = Plant(robot, q, np.zeros(robot.nv), thruster_lag=lag)
    lagged.step(tau, lambda r, v: np.zeros(6), dt)
    direct = Plant(robot, q, np.zeros(robot.nv))
    direct.step(np.concatenate([dt / (lag + dt) * tau[:6], tau[6:]]), lambda r, v: np.zeros(6), dt)
    np.testing.assert_allclose(lagged.v, direct.v, rtol=1e-12, atol=1e-15)
    assert np.linalg.norm(lagged.v[:6]) > 0.0


def test_the_rk4_plant_agrees_with_the_default_one_to_first_order(robot):
    """Both plant methods integrate the same dynamics, external wrench on E included: over 0.1 s their
    velocities differ by O(dt) (the semi-implicit step is first order), halving with dt, while the wrench
    moves the state by much more than that."""
    rng = np.random.default_rng(5)
    q0 = robot.configuration(position=[0.0, 0.0, 2.0], rpy=[0.1, -0.1, 0.3], joints=rng.uniform(-1, 1, 6))
    v0 = 0.1 * rng.normal(size=robot.nv)
    tau = robot.restoring_forces(q0)
    push = np.array([15.0, -10.0, 5.0, 1.0, 0.0, -1.0])

    def run(method, dt, wrench):
        plant = Plant(robot, q0, v0, method=method)
        for _ in range(round(0.1 / dt)):
            plant.step(tau, lambda r, v: wrench, dt)
        return plant.v

    gaps = [np.linalg.norm(run("rk4", dt, push) - run("semi-implicit-euler", dt, push)) for dt in (1e-3, 5e-4)]
    assert gaps[0] / gaps[1] == pytest.approx(2.0, rel=0.25)
    effect = np.linalg.norm(run("rk4", 1e-3, push) - run("rk4", 1e-3, np.zeros(6)))
    assert effect > 20.0 * gaps[0]


def test_both_steps_pass_the_velocity_to_the_acceleration(robot):
    """A velocity-dependent acceleration (viscous decay a = -c v): the semi-implicit step gives
    v (1 - c dt) exactly, RK4 the first five terms of v exp(-c dt)."""
    q0, v0 = _start(robot)
    c, dt = 4.0, 0.05

    def decay(q, v):
        return -c * v

    _, v = semi_implicit_euler_step(robot.model, q0, v0, decay, dt)
    np.testing.assert_allclose(v, v0 * (1.0 - c * dt), rtol=1e-14)
    _, v = rk4_step(robot.model, q0, v0, decay, dt)
    x = -c * dt
    np.testing.assert_allclose(v, v0 * (1 + x + x**2 / 2 + x**3 / 6 + x**4 / 24), rtol=1e-14)


@pytest.mark.parametrize("method", ["semi-implicit-euler", "rk4"])
def test_the_external_wrench_sees_the_robot_at_the_current_state(robot, method):
    """The plant calls external(robot, v) once per step, at the state the step starts from (the wrench is held
    over the step by both methods): E's frame read from that robot is E at q, and v is the state's velocity."""
    q0, v0 = _start(robot)
    seen = []

    def external(r, v):
        seen.append((r.frame_state(r.ee_frame_id)[0].translation.copy(), v.copy()))
        return np.zeros(6)

    plant = Plant(robot, q0, v0, method=method)
    plant.step(robot.restoring_forces(q0), external, 1e-3)
    p_E, v = seen[0]
    np.testing.assert_allclose(p_E, robot.ee_placement(q0).translation, atol=1e-12)
    np.testing.assert_array_equal(v, v0)
    assert len(seen) == 1
    q1 = plant.q
    plant.step(robot.restoring_forces(q0), external, 1e-3)
    assert len(seen) == 2
    np.testing.assert_allclose(seen[1][0], robot.ee_placement(q1).translation, atol=1e-12)


def test_the_compiled_rk4_step_is_fourth_order(robot):
    """One compiled RK4 step of the UVMS against the same start integrated with 64 steps of dt / 64: the
    velocity's one-step error falls by 2^5 = 32 per halving of dt, the configuration's by at least 2^3 (the
    stages move along q (+) zeta dt, first order in the Lie bracket: local error O(dt^3) in q). Without joint
    friction (its 1e4 1/s rate would need a far smaller step) and damping (``|nu| nu`` has a discontinuous
    second derivative where a twist component crosses zero, which caps the order of any step)."""
    r = robot.with_options(friction=False, damping=False)
    rng = np.random.default_rng(2)
    q0 = r.configuration(position=[0.0, 0.0, 2.0], rpy=[0.2, -0.1, 0.3], joints=rng.uniform(-1, 1, r.n_joints))
    v0 = 0.3 * rng.normal(size=r.nv)
    tau = r.restoring_forces(q0) + rng.normal(size=r.nv)

    def run(dt, steps):
        plant = Plant(r, q0, v0, method="rk4")
        for _ in range(steps):
            plant.step(tau, None, dt)
        return plant.q, plant.v

    q_err, v_err = [], []
    for dt in (0.02, 0.01, 0.005):
        q, v = run(dt, 1)
        qf, vf = run(dt / 64, 64)
        q_err.append(np.linalg.norm(r.difference(qf, q)))
        v_err.append(np.linalg.norm(v - vf))
    for k in range(2):
        assert v_err[k] / v_err[k + 1] == pytest.approx(32.0, rel=0.2)
        assert q_err[k] / q_err[k + 1] > 0.8 * 2**3
