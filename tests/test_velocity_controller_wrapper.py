"""What the velocity controller's wrapper reports besides tau: the allocation it builds from the compiled step
(delivered wrench = B u, saturated or not; the request; the error between them), and gains of any numeric type."""

import numpy as np
import pytest

from uvms_wbc.control import VelocityController


# hold still (restoring forces only: inside the limits), and far beyond the limits
@pytest.mark.parametrize("scale", [0.0, 50.0])
def test_allocation_reports_b_u_the_request_and_their_distance(robot, scale):
    ctrl = VelocityController(robot)
    q = robot.configuration(position=[0, 0, 2.0])
    ref = scale * np.array([1.0, -0.5, 0.8, 0.3, -0.2, 0.6, *np.zeros(robot.nv - 6)])
    out = ctrl.step(q, np.zeros(robot.nv), ref, 1e-3)
    a = out.allocation
    B = robot.thrusters.matrix
    np.testing.assert_allclose(a.thrust, out.thrust)
    np.testing.assert_allclose(a.wrench, B @ out.thrust, atol=1e-9)       # delivered, never the request
    np.testing.assert_allclose(out.tau[:6], B @ out.thrust, atol=1e-9)
    assert a.requested.shape == (6,)
    np.testing.assert_allclose(a.requested, out.tau_requested[:6])
    assert a.error == pytest.approx(float(np.linalg.norm(B @ out.thrust - out.tau_requested[:6])), abs=1e-9)
    assert np.all(out.thrust <= robot.thrusters.max_thrust + 1e-9)
    assert np.all(out.thrust >= robot.thrusters.min_thrust - 1e-9)
    if scale > 1.0:
        assert a.any_saturated and a.error > 1.0       # the far request is not delivered
    else:
        assert not a.any_saturated and a.error < 1e-6


def test_integer_gains_are_the_same_gains_as_floats(robot):
    """kp = 13, ki = 42 given as Python or NumPy integers act exactly as the same values in floating point."""
    q = robot.configuration(position=[0, 0, 2.0])
    ref = 0.1 * np.ones(robot.nv)
    outs = []
    for kp, ki in [(13.0, 42.0), (13, 42), (np.full(robot.nv, 13), np.full(robot.nv, 42))]:
        ctrl = VelocityController(robot, kp=kp, ki=ki)
        assert ctrl.kp.dtype == np.float64 and ctrl.ki.dtype == np.float64
        ctrl.step(q, np.zeros(robot.nv), ref, 1e-3)
        outs.append(ctrl.step(q, np.zeros(robot.nv), ref, 1e-3).tau_requested)
    np.testing.assert_array_equal(outs[1], outs[0])
    np.testing.assert_array_equal(outs[2], outs[0])
