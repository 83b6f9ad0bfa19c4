"""The compiled velocity controller and thrust allocation against the Python they replaced
(tests/_python_velocity_controller.py, tests/_python_allocation.py: scipy's BVLS): allocations of saturated
requests equal to ~1e-12 and meeting the optimality conditions, and closed-loop control sequences equal to
1e-12 step by step, for the paper's thrusters (rank 6) and the Falcon's (rank 4)."""

import numpy as np
import pytest
from _python_allocation import python_allocate
from _python_plant import PythonPlant
from _python_velocity_controller import PythonVelocityController
from scipy.optimize import lsq_linear
from test_allocation import _EPS, FALCON_URDF, assert_bounded_least_squares_optimum

from uvms_wbc import _sim
from uvms_wbc.control import VelocityController, perturbed_model
from uvms_wbc.model import load_uvms, model_dir


@pytest.fixture(scope="module")
def falcon():
    return load_uvms(FALCON_URDF, model_dir() / "falcon_bravo7.toml")


def test_bounded_least_squares_equals_scipy_on_random_boxes():
    rng = np.random.default_rng(5)
    active = 0
    for _ in range(200):
        m, n = int(rng.integers(3, 12)), int(rng.integers(2, 9))
        A = rng.normal(size=(m + n, n))
        A[m:] = 1e-3 * np.eye(n)              # full column rank, like the allocation's regularised map
        b = rng.normal(size=m + n) * 10.0
        lo, hi = -rng.uniform(0.1, 2.0, n), rng.uniform(0.1, 2.0, n)
        ref = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-12, max_iter=1000)
        x, status, _, optimality = _sim.bounded_least_squares(A, b, lo, hi, 1e-12, 1000)
        assert status >= 1 and status == ref.status
        assert status != 1 or optimality < 1e-12
        np.testing.assert_allclose(x, ref.x, rtol=0, atol=1e-11)
        active += int(np.sum((x <= lo) | (x >= hi)))
    assert active > 100            # the bounds did bind


@pytest.mark.parametrize("count", [30, pytest.param(100, marks=pytest.mark.slow)])
@pytest.mark.parametrize("which", ["paper", "falcon"])
def test_saturated_allocations_equal_scipy_s_and_are_optimal(robot, falcon, which, count):
    t = (robot if which == "paper" else falcon).thrusters
    rng = np.random.default_rng(11)
    B = t.matrix
    scale = float(np.abs(np.concatenate([t.min_thrust, t.max_thrust])).max())
    # What the problem determines, and to how many digits on any CPU (the core is built with -march=native, so
    # the last bits of a solve depend on the instruction set):
    # - rank 6: B has full row rank and eps = 1e-9 is the only regularisation, so the thrust itself is well
    #   determined; 1e-12 of its scale is ~1e3 times the rounding of a solve of this size (~cond(B) * 1e-16).
    # - rank < 6: along B's null space only eps fixes the thrust (a condition number ~1e9 there), so a thrust
    #   is determined to ~1e-8 of its scale at best and its last digits differ between solvers and CPUs.
    #   What is determined is what the allocation is for: the delivered wrench B u, the thrust's component in
    #   B's row space, and the objective ||B u - tau||^2 + eps ||u||^2 (flat to first order along the null
    #   space at the optimum). Compare those.
    full_rank = t.rank == 6
    rows = np.linalg.pinv(B) @ B                       # projector on B's row space
    saturated = 0
    for _ in range(count):
        tau = rng.normal(size=6) * rng.uniform(0.5, 4.0) * np.abs(t.axis_capability()).clip(1.0)
        got, ref = t.allocate(tau), python_allocate(t, tau)
        if full_rank:
            np.testing.assert_allclose(got.thrust, ref.thrust, rtol=0, atol=1e-12 * scale)
        else:
            np.testing.assert_allclose(rows @ got.thrust, rows @ ref.thrust, rtol=0, atol=1e-12 * scale)
            objective = [float(np.sum((B @ u - tau) ** 2) + _EPS * np.sum(u**2)) for u in (got.thrust, ref.thrust)]
            assert objective[0] == pytest.approx(objective[1], rel=1e-12, abs=1e-14 * float(tau @ tau))
        np.testing.assert_array_equal(got.saturated, ref.saturated)
        np.testing.assert_allclose(got.wrench, ref.wrench, rtol=0, atol=1e-11 * scale)
        assert_bounded_least_squares_optimum(t, tau, got.thrust)
        saturated += got.any_saturated
    assert saturated > count // 2


def _compare_closed_loop(model, plant_robot, steps, model_every, ref_scale):
    new = VelocityController(model, model_every=model_every)
    old = PythonVelocityController(model, model_every=model_every)
    plant = PythonPlant(plant_robot, plant_robot.configuration(position=[0, 0, 2.0]), np.zeros(plant_robot.nv))
    rng = np.random.default_rng(2)
    ref0 = rng.normal(size=model.nv) * ref_scale
    saturated = 0
    for k in range(steps):
        ref = ref0 * np.sin(2e-3 * k + 0.3)
        a = new.step(plant.q, plant.v, ref, 1e-3)
        b = old.step(plant.q, plant.v, ref, 1e-3)
        scale = max(1.0, float(np.abs(b.tau_requested).max()))
        np.testing.assert_allclose(a.tau_requested, b.tau_requested, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(a.thrust, b.thrust, rtol=0, atol=1e-12 * scale)
        np.testing.assert_array_equal(a.saturated, b.saturated)
        np.testing.assert_allclose(new.integral, old.integral, rtol=0, atol=1e-13)
        saturated += bool(a.saturated[:6].any())
        plant.step(b.tau, lambda r, vv: np.zeros(6), 1e-3)
    return saturated


# the fast subset compares a quarter of each sequence (saturated from its first steps), the full suite all 0.6 s
_STEPS = [150, pytest.param(600, marks=pytest.mark.slow)]


@pytest.mark.parametrize("steps", _STEPS)
@pytest.mark.parametrize("model_every", [1, 4])
def test_controller_equals_the_python_law_on_the_paper_robot(robot, model_every, steps):
    model = perturbed_model(robot, 0.1, seed=3)
    assert _compare_closed_loop(model, robot, steps, model_every, 0.6) > steps // 12   # saturation, anti-windup


@pytest.mark.parametrize("steps", _STEPS)
def test_controller_equals_the_python_law_on_a_rank_4_vehicle(falcon, steps):
    assert _compare_closed_loop(falcon, falcon, steps, 1, 0.4) > steps // 30
