"""Thrust allocation for any thrust map: exact bounded least squares, checked by its optimality conditions."""

import numpy as np
import proxsuite
import pytest
from scipy.optimize import lsq_linear

from uvms_wbc.model import ThrusterSet, load_uvms, model_dir
from uvms_wbc.model.loader import example_robot_data_dir
from uvms_wbc.model.parameters import ThrusterLayout
from uvms_wbc.model.thrusters import _EPS

FALCON_URDF = example_robot_data_dir() / "example-robot-data/robots/falcon_description/urdf/falcon_bravo7_no_ee.urdf"
# A saturated request on the Falcon (heave beyond its one vertical thruster, roll and pitch moments it cannot
# produce) on which the former allocation, ProxSuite on the regularised QP, stopped at its iteration limit.
FALCON_SATURATED = np.array([75.0, 94.0, -260.0, 45.0, -82.0, -44.0])


@pytest.fixture(scope="module")
def falcon_thrusters():
    return load_uvms(FALCON_URDF, model_dir() / "falcon_bravo7.toml").thrusters


def assert_bounded_least_squares_optimum(t: ThrusterSet, tau: np.ndarray, u: np.ndarray, tol: float = 1e-7):
    """KKT conditions of min ||B u - tau||^2 + eps ||u||^2 on the box: the gradient vanishes on free thrusters,
    points outward at active bounds (an independent check: no solver involved)."""
    B = t.matrix
    assert np.all(u <= t.max_thrust + 1e-12) and np.all(u >= t.min_thrust - 1e-12)
    grad = B.T @ (B @ u - tau) + _EPS * u
    scale = tol * max(1.0, float(np.linalg.norm(B.T @ tau)))
    at_hi = u >= t.max_thrust - 1e-9
    at_lo = u <= t.min_thrust + 1e-9
    free = ~(at_hi | at_lo)
    assert np.all(np.abs(grad[free]) <= scale), grad
    assert np.all(grad[at_hi] <= scale) and np.all(grad[at_lo] >= -scale), grad


def test_falcon_saturated_request_that_stopped_proxsuite_is_solved(falcon_thrusters):
    t, tau = falcon_thrusters, FALCON_SATURATED
    B = t.matrix
    # the former allocation: ProxSuite on the regularised QP, 1000 iterations at most
    qp = proxsuite.proxqp.dense.QP(t.count, 0, 0, True)
    qp.settings.eps_abs, qp.settings.max_iter = 1e-9, 1000
    qp.init(B.T @ B + 1e-9 * np.eye(t.count), -B.T @ tau, None, None, None, None, None, t.min_thrust, t.max_thrust)
    qp.solve()
    assert qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED
    # now: an exact answer, saturation reported, the delivered wrench is B u
    alloc = t.allocate(tau)
    assert alloc.any_saturated
    assert_bounded_least_squares_optimum(t, tau, alloc.thrust)
    np.testing.assert_allclose(alloc.wrench, B @ alloc.thrust, atol=1e-12)
    assert alloc.error == pytest.approx(np.linalg.norm(B @ alloc.thrust - tau))
    # a second, independent solver (interior trust region) reaches the same residual
    ref = lsq_linear(B, tau, bounds=(t.min_thrust, t.max_thrust), method="trf", tol=1e-12, max_iter=10000)
    assert alloc.error <= np.linalg.norm(B @ ref.x - tau) + 1e-6


def test_unactuated_part_of_a_request_is_dropped_not_delivered(falcon_thrusters):
    """Within the limits: the minimum-norm least-squares thrust; the delivered wrench is the request's
    projection on the range of B and the error its unactuated part."""
    t = falcon_thrusters
    U = t.unactuated_basis
    tau = np.array([10.0, -20.0, 15.0, 3.0, -2.0, 4.0])
    alloc = t.allocate(tau)
    assert not alloc.any_saturated
    ref, *_ = np.linalg.lstsq(t.matrix, tau, rcond=None)      # minimum-norm least squares
    np.testing.assert_allclose(alloc.thrust, ref, atol=1e-9)
    np.testing.assert_allclose(alloc.wrench, tau - U @ (U.T @ tau), atol=1e-9)
    assert alloc.error == pytest.approx(np.linalg.norm(U.T @ tau), rel=1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_random_layouts_of_any_count_and_rank_allocate_optimally(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(3, 10))
    dirs = rng.normal(size=(k, 3))
    if seed % 2:                                  # horizontal thrusters only: no heave, rank <= 5
        dirs[:, 2] = 0.0
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    layout = ThrusterLayout(tuple(f"t{i}" for i in range(k)), rng.uniform(-0.5, 0.5, (k, 3)), dirs,
                            -rng.uniform(20, 80, k), rng.uniform(20, 80, k))
    t = ThrusterSet(layout)
    assert t.rank == np.linalg.matrix_rank(t.matrix)
    for _ in range(20):
        tau = rng.normal(size=6) * 100.0
        alloc = t.allocate(tau)
        assert_bounded_least_squares_optimum(t, tau, alloc.thrust)
        np.testing.assert_allclose(alloc.wrench, t.matrix @ alloc.thrust, atol=1e-9)


def test_axis_capability_lp_agrees_with_the_closed_form_on_a_square_map(robot):
    t = robot.thrusters
    for i in range(6):
        e = np.eye(6)[i]
        lp = min(t._lp_capability(e, s) for s in (1.0, -1.0))
        assert lp == pytest.approx(t._closed_form_capability(t._inverse[:, i]), rel=1e-7)


def test_axis_capability_of_a_redundant_map_is_the_single_axis_limit():
    """Eight thrusters, rank 6: just below the capability the axis alone is delivered exactly, just above not."""
    rng = np.random.default_rng(11)
    dirs = rng.normal(size=(8, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    t = ThrusterSet(ThrusterLayout(tuple(f"t{i}" for i in range(8)), rng.uniform(-0.5, 0.5, (8, 3)), dirs,
                                   -np.full(8, 50.0), np.full(8, 50.0)))
    caps = t.axis_capability()
    assert t.rank == 6 and np.all(caps > 0)
    for i in range(6):
        e = np.eye(6)[i]
        assert t.allocate(0.999 * caps[i] * e).error < 1e-6 * caps[i]
        assert t.allocate(1.01 * caps[i] * e).error > 1e-4 * caps[i]


def test_falcon_capability_heave_is_its_one_vertical_thruster(falcon_thrusters):
    caps = falcon_thrusters.axis_capability()
    assert caps[2] == pytest.approx(127.0, rel=1e-3)          # one 127 N thruster along (almost) z
    P = falcon_thrusters.actuated_projector()
    assert P[3, 3] < 0.05 and P[4, 4] < 0.05                  # roll and pitch: almost nothing reaches them
