"""Level construction and validation; activation profiles."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uvms_wbc.exceptions import NonFiniteError, ShapeError, UvmsWbcError
from uvms_wbc.solvers import (
    ACTIVATIONS,
    ActivationError,
    BoundsOrderError,
    Level,
    get_activation,
    transition_alpha,
)

J = np.array([[1.0, 0.0, 2.0], [0.0, 1.0, -1.0]])


def test_equality_and_inequality_rows_are_told_apart():
    lev = Level(J, [1.0, -np.inf], [1.0, 2.0], "mixed")
    assert lev.rows == 2 and lev.n == 3
    assert lev.equality_rows.tolist() == [True, False]
    assert not lev.is_equality
    assert Level.equality(J, [1.0, 2.0], "eq").is_equality


def test_scalar_bounds_are_broadcast_and_inputs_are_copied():
    src = J.copy()
    lev = Level(src, -1.0, 1.0)
    assert lev.lower.tolist() == [-1.0, -1.0] and lev.upper.tolist() == [1.0, 1.0]
    src[0, 0] = 99.0
    assert lev.J[0, 0] == 1.0
    with pytest.raises(ValueError):
        lev.J[0, 0] = 5.0  # read-only


def test_fast_and_general_construction_agree():
    fast = Level(J, np.array([0.0, -np.inf]), np.array([1.0, 2.0]), "x")  # float64 arrays
    general = Level(J.astype(np.float32).tolist(), [0, -np.inf], [1, 2], "x")  # lists: the helpers' path
    for a, b in ((fast.J, general.J), (fast.lower, general.lower), (fast.upper, general.upper)):
        np.testing.assert_array_equal(a, b)
    assert fast.equality_rows.tolist() == general.equality_rows.tolist() == [False, False]
    with pytest.raises(NonFiniteError):
        Level(J, np.array([0.0, np.nan]), np.array([1.0, 1.0]))  # float64 arrays, but a NaN


def test_slack_is_signed_distance_to_the_bounds():
    lev = Level(np.eye(2), [0.0, -np.inf], [1.0, 0.5])
    w = lev.slack([2.0, -3.0])
    assert w.tolist() == [1.0, 0.0]
    assert lev.residual_norm([0.5, 1.5]) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("args", "error"),
    [
        ((np.ones(3), [0.0], [0.0]), ShapeError),  # J not 2-D
        ((J, [0.0], [0.0, 1.0]), ShapeError),  # lower of the wrong length
        ((J, [0.0, 0.0], [[0.0, 1.0]]), ShapeError),  # upper not 1-D
        ((np.array([[np.nan, 0, 0], [0, 1, 0]]), [0, 0], [1, 1]), NonFiniteError),
        ((np.array([[np.inf, 0, 0], [0, 1, 0]]), [0, 0], [1, 1]), NonFiniteError),
        ((J, [0.0, np.nan], [1.0, 1.0]), NonFiniteError),
        ((J, [0.0, 2.0], [1.0, 1.0]), BoundsOrderError),
        ((J, [np.inf, 0.0], [np.inf, 1.0]), BoundsOrderError),
        ((J, [-np.inf, 0.0], [-np.inf, 1.0]), BoundsOrderError),
    ],
)
def test_bad_levels_raise_named_errors(args, error):
    with pytest.raises(error) as info:
        Level(*args, name="bad")
    assert isinstance(info.value, UvmsWbcError)
    assert "bad" in str(info.value)


def test_helpers_keep_the_rows():
    lev = Level(J, [0.0, 0.0], [1.0, 1.0], "a")
    assert lev.renamed("b").name == "b" and np.array_equal(lev.renamed("b").J, J)
    moved = lev.with_bounds([1.0, 1.0], [1.0, 1.0])
    assert moved.is_equality and moved.name == "a"
    with pytest.raises(BoundsOrderError):
        lev.with_bounds([2.0, 0.0], [1.0, 1.0])
    assert "a" in repr(lev)


# ---------------------------------------------------------------------- activation profiles
@pytest.mark.parametrize("name", sorted(ACTIVATIONS))
def test_profiles_hit_their_endpoints_and_are_monotone(name):
    f = get_activation(name)
    assert f(0.0) == 0.0
    assert f(1.0) == 1.0
    grid = [f(k / 200.0) for k in range(201)]
    assert all(0.0 <= v <= 1.0 for v in grid)
    assert all(b >= a for a, b in itertools.pairwise(grid))
    assert grid[100] == pytest.approx(0.5, abs=1e-12)  # every profile is symmetric about s = 1/2


@pytest.mark.parametrize("name", ["cosine", "smoothstep", "smootherstep"])
def test_smooth_profiles_start_and_end_flat(name):
    f = get_activation(name)
    h = 1e-4
    assert f(h) / h < 1e-2
    assert (1.0 - f(1.0 - h)) / h < 1e-2


@settings(max_examples=50, deadline=None, derandomize=True)
@given(
    t=st.floats(-10, 10),
    t0=st.floats(-5, 5),
    duration=st.floats(0.01, 5),
    name=st.sampled_from(sorted(ACTIVATIONS)),
)
def test_transition_alpha_is_clamped(t, t0, duration, name):
    a = transition_alpha(t, t0, duration, get_activation(name))
    assert 0.0 <= a <= 1.0
    if t <= t0:
        assert a == 0.0
    if t >= t0 + duration:
        assert a == 1.0


def test_zero_duration_jumps_at_t0():
    f = get_activation("cosine")
    assert transition_alpha(0.99, 1.0, 0.0, f) == 0.0
    assert transition_alpha(1.0, 1.0, 0.0, f) == 1.0


def test_bad_profiles_are_refused():
    with pytest.raises(ActivationError):
        get_activation("bogus")
    with pytest.raises(ActivationError):
        get_activation(lambda s: s + 0.1)  # f(0) != 0
    with pytest.raises(ActivationError):
        get_activation(lambda s: math.sin(3.0 * math.pi * s) ** 2 if s < 1 else 1.0)  # not monotone
    custom = get_activation(lambda s: s**2)
    assert custom(0.5) == 0.25


INTERIOR = [0.05, 0.2, 0.35, 0.5, 0.63, 0.8, 0.97]


def _logistic(x: float) -> float:
    return 1.0 / (1.0 + np.exp(-x))


@pytest.mark.parametrize(("name", "formula"), [
    ("linear", lambda s: s),
    ("cosine", lambda s: 0.5 - 0.5 * np.cos(np.pi * s)),
    ("smoothstep", lambda s: s * s * (3.0 - 2.0 * s)),
    ("smootherstep", lambda s: 10.0 * s**3 - 15.0 * s**4 + 6.0 * s**5),
    ("sigmoid", lambda s: (_logistic(12.0 * (s - 0.5)) - _logistic(-6.0)) / (_logistic(6.0) - _logistic(-6.0))),
])
def test_each_activation_is_its_formula_inside_the_interval(name, formula):
    f = ACTIVATIONS[name]
    for s in INTERIOR:
        assert f(s) == pytest.approx(formula(s), rel=1e-12, abs=1e-15), (name, s)
    assert f(0.0) == pytest.approx(0.0, abs=1e-15) and f(1.0) == pytest.approx(1.0, abs=1e-15)
    # and through the clock: alpha(t) = f((t - t0) / T)
    for s in INTERIOR:
        assert transition_alpha(2.0 + 4.0 * s, 2.0, 4.0, f) == pytest.approx(formula(s), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize(("name", "slope0", "curv0"), [
    ("linear", 1.0, 0.0), ("cosine", 0.0, np.pi**2 / 2.0), ("smoothstep", 0.0, 6.0), ("smootherstep", 0.0, 0.0),
])
def test_activation_slopes_and_curvatures_at_the_start(name, slope0, curv0):
    """One-sided finite differences at s = 0: f'(0) and f''(0) of each formula (the ends a profile is chosen
    for: cosine and smoothstep start with zero slope, smootherstep also with zero curvature)."""
    f = ACTIVATIONS[name]
    h = 1e-4
    assert (f(h) - f(0.0)) / h == pytest.approx(slope0, abs=1e-3)
    assert (f(2 * h) - 2 * f(h) + f(0.0)) / h**2 == pytest.approx(curv0, abs=1e-2 * max(1.0, curv0))
    # the profiles are symmetric: f(1 - s) = 1 - f(s)
    for s in INTERIOR:
        assert f(1.0 - s) == pytest.approx(1.0 - f(s), abs=1e-12)


def test_a_profile_with_one_wrong_end_is_refused_and_named():
    with pytest.raises(ActivationError, match=r"f\(0\)=0.0, f\(1\)=0.5"):
        get_activation(lambda s: 0.5 * s)                       # f(1) != 1 only
    with pytest.raises(ActivationError, match=r"f\(0\)=0.5"):
        get_activation(lambda s: 0.5 + 0.5 * s)                 # f(0) != 0 only
    with pytest.raises(ActivationError, match=r"bogus.*cosine"):
        get_activation("bogus")
    with pytest.raises(ActivationError, match="int"):
        get_activation(3)
    with pytest.raises(ActivationError, match="monotone"):
        get_activation(lambda s: min(1.0, 2.0 * s) if s < 0.9 else 1.0 - 0.2 * (1.0 - s) * 10.0 * (s < 1.0))


def test_transition_alpha_saturates_past_the_end_and_clamps_any_profile():
    for name, f in ACTIVATIONS.items():
        for s in (1.0, 1.3, 1.7, 5.0):
            assert transition_alpha(2.0 + 4.0 * s, 2.0, 4.0, f) == 1.0, (name, s)
        assert transition_alpha(1.0, 2.0, 4.0, f) == 0.0
    assert transition_alpha(3.0, 2.0, 4.0, lambda s: 1.5) == 1.0        # a raw callable is clamped too
    assert transition_alpha(3.0, 2.0, 4.0, lambda s: -0.5) == 0.0
    assert get_activation(lambda s: max(0.0, 2.0 * s - 1.0))(0.25) == 0.0   # a flat start is a valid profile
