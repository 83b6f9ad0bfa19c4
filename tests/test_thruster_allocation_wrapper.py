"""The thrusters' axis capability on maps the closed form does not cover (redundant, rank 6): its scaling with
the thrust limits and its unlimited case, checked against properties of the linear programme, not its output."""

import numpy as np
import pytest

from uvms_wbc.model import ThrusterSet
from uvms_wbc.model.parameters import ThrusterLayout
from uvms_wbc.model.thrusters import unactuated_directions


def _redundant(limit: float, count: int = 8, seed: int = 11) -> ThrusterSet:
    rng = np.random.default_rng(seed)
    dirs = rng.normal(size=(count, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    return ThrusterSet(ThrusterLayout(tuple(f"t{i}" for i in range(count)), rng.uniform(-0.5, 0.5, (count, 3)), dirs,
                                      -np.full(count, limit), np.full(count, limit)))


def test_capability_scales_with_the_limits_also_below_one_newton():
    """The feasible thrusts scale with symmetric limits, so the capability does: limits of 0.02 N give 1/2500 of
    the capability of 50 N limits (every axis well below 1 N, so no lower bound of 1 on the LP's t may hold)."""
    big, small = _redundant(50.0), _redundant(0.02)
    assert big.rank == 6 and big.count == 8
    caps_big, caps_small = big.axis_capability(), small.axis_capability()
    assert np.all(caps_small < 1.0) and np.all(caps_small > 0.0)
    np.testing.assert_allclose(caps_small, caps_big * (0.02 / 50.0), rtol=1e-7)
    # and the small set delivers just under its capability along each axis alone, not just over it
    for i in range(6):
        e = np.eye(6)[i]
        assert small.allocate(0.999 * caps_small[i] * e).error < 1e-6 * caps_small[i]
        assert small.allocate(1.01 * caps_small[i] * e).error > 1e-4 * caps_small[i]


def test_unlimited_redundant_thrusters_have_unlimited_capability():
    """With infinite limits on a rank-6 map every body wrench is B u for some u: no axis has a finite limit."""
    t = _redundant(np.inf)
    assert t.rank == 6
    caps = t.axis_capability()
    assert np.all(np.isinf(caps)) and np.all(caps > 0)


def test_pushing_only_thrusters_paired_with_their_opposites_match_a_symmetric_set():
    """Each thruster of a set with limits [-L, L] replaced by two opposite ones that only push (limits [0, L]):
    B u+ - B u- covers exactly B [-L, L]^k, so the capability is the same, and unlimited (L = inf) when the
    pushing-only thrusters have no upper limit (one-sided limits, a map the closed form does not cover)."""
    sym = _redundant(3.0)
    layout = sym.layout
    k = sym.count

    def paired(upper: float) -> ThrusterSet:
        return ThrusterSet(ThrusterLayout(tuple(f"p{i}" for i in range(2 * k)),
                                          np.vstack([layout.positions, layout.positions]),
                                          np.vstack([layout.directions, -layout.directions]),
                                          np.zeros(2 * k), np.full(2 * k, upper)))

    np.testing.assert_allclose(paired(3.0).axis_capability(), sym.axis_capability(), rtol=1e-7)
    caps = paired(np.inf).axis_capability()
    assert np.all(np.isinf(caps)) and np.all(caps > 0)


def _lp_axis_limit(B: np.ndarray, lo: np.ndarray, hi: np.ndarray, i: int) -> float:
    """max t such that B u = +t e_i and B u = -t e_i are both reachable within [lo, hi] (scipy's HiGHS)."""
    from scipy.optimize import linprog

    k = B.shape[1]
    best = np.inf
    for sign in (1.0, -1.0):
        a_eq = np.hstack([B, -sign * np.eye(6)[:, [i]]])
        res = linprog(np.r_[np.zeros(k), -1.0], A_eq=a_eq, b_eq=np.zeros(6),
                      bounds=[*zip(lo, hi, strict=True), (0.0, None)], method="highs")
        assert res.status == 0
        best = min(best, res.x[-1])
    return best


@pytest.mark.parametrize("reverse", [(0.2, 0.9), (0.3, 1.7), (1.5, 3.0)])   # reverse / forward thrust
def test_closed_form_capability_of_a_square_map_with_asymmetric_limits_is_the_lp_limit(reverse):
    """Six thrusters (B invertible, the closed form) whose reverse thrust is weaker or stronger than the forward
    one, by a different factor each: the capability is the linear programme's, axis by axis."""
    rng = np.random.default_rng(8)
    dirs = rng.normal(size=(6, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    hi = rng.uniform(20.0, 60.0, 6)
    lo = -hi * rng.uniform(*reverse, 6)
    t = ThrusterSet(ThrusterLayout(tuple(f"t{i}" for i in range(6)), rng.uniform(-0.5, 0.5, (6, 3)), dirs, lo, hi))
    assert t.rank == 6 and t.count == 6
    caps = t.axis_capability()
    for i in range(6):
        assert caps[i] == pytest.approx(_lp_axis_limit(t.matrix, lo, hi, i), rel=1e-7)


def test_planar_thrusters_reach_surge_sway_and_yaw_only():
    """Four thrusters in the plane z = 0 pushing horizontally: B's heave, roll and pitch rows are zero, so those
    axes get capability 0; surge, sway and yaw the linear programme's limit, with reverse thrust weaker."""
    s = 1.0 / np.sqrt(2.0)
    dirs = np.array([[s, s, 0.0], [s, -s, 0.0], [s, -s, 0.0], [s, s, 0.0]])
    pos = np.array([[0.5, 0.3, 0.0], [0.5, -0.3, 0.0], [-0.5, 0.3, 0.0], [-0.5, -0.3, 0.0]])
    hi = np.array([40.0, 30.0, 50.0, 35.0])
    lo = -0.4 * hi
    t = ThrusterSet(ThrusterLayout(("a", "b", "c", "d"), pos, dirs, lo, hi))
    assert t.rank == 3 and not t.fully_actuated
    caps = t.axis_capability()
    np.testing.assert_array_equal(caps[[2, 3, 4]], 0.0)
    for i in (0, 1, 5):
        assert caps[i] == pytest.approx(_lp_axis_limit(t.matrix, lo, hi, i), rel=1e-7)


def _map_with_singular_values(s: np.ndarray, seed: int = 2) -> np.ndarray:
    rng = np.random.default_rng(seed)
    U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    V, _ = np.linalg.qr(rng.normal(size=(len(s), len(s))))
    return U[:, : len(s)] @ np.diag(s) @ V.T


@pytest.mark.parametrize("s, unactuated", [
    ([0.5, 0.4, 0.3, 0.2, 0.1, 1.5e-9], 0),    # s_max < 1: the threshold is rank_tol itself, 1e-9
    ([0.5, 0.4, 0.3, 0.2, 0.1, 0.5e-9], 1),
    ([100.0, 0.5, 0.4, 0.3, 0.2, 1e-8], 1),    # s_max = 100: the threshold is 1e-7
    ([100.0, 0.5, 0.4, 0.3, 0.2, 2e-7], 0),
])
def test_a_singular_value_counts_above_rank_tol_times_the_larger_of_one_and_the_largest(s, unactuated):
    B = _map_with_singular_values(np.array(s))
    U = unactuated_directions(B, 1e-9)
    assert U.shape == (6, unactuated)
    np.testing.assert_allclose(U.T @ U, np.eye(unactuated), atol=1e-12)


def test_no_thrusters_leave_every_wrench_unactuated():
    U = unactuated_directions(np.zeros((6, 0)))
    np.testing.assert_allclose(U.T @ U, np.eye(6), atol=1e-12)
