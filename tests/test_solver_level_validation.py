"""Level construction takes any array-like the same way: float64 arrays (the fast path), lists, integer arrays
and mixtures give the same level or the same error; errors name the row at fault."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvms_wbc.exceptions import NonFiniteError, ShapeError, UvmsWbcError
from uvms_wbc.solvers import Level
from uvms_wbc.solvers.exceptions import BoundsOrderError

J23 = [[1.0, 0.0, 2.0], [0.0, 1.0, -1.0]]

BAD = [
    # (J, lower, upper, error)
    (np.ones((2, 3, 1)).tolist(), [0.0, 0.0], [1.0, 1.0], ShapeError),          # J not 2-D
    (J23, [0.0, 0.0, 0.0], [1.0, 1.0, 1.0], ShapeError),                          # bounds sized by columns
    (J23, [0.0, 0.0], [1.0, 1.0, 1.0], ShapeError),                               # upper too long
    (J23, [0.0, 0.0, 0.0], [1.0, 1.0], ShapeError),                               # lower too long
    (J23, [0.0, 0.0], [1.0, math.nan], NonFiniteError),
    (J23, [math.nan, 0.0], [1.0, 1.0], NonFiniteError),
    ([[1.0, math.inf, 0.0], [0.0, 1.0, 0.0]], [0.0, 0.0], [1.0, 1.0], NonFiniteError),
    (J23, [0.0, 2.0], [1.0, 1.0], BoundsOrderError),
    (J23, [0.0, math.inf], [1.0, math.inf], BoundsOrderError),
    (J23, [-math.inf, 0.0], [-math.inf, 1.0], BoundsOrderError),
]


def _kinds(J, lower, upper):
    """The same data as lists, as float64 arrays, and with one of the three given as a list."""
    a = [np.array(J, dtype=float), np.array(lower, dtype=float), np.array(upper, dtype=float)]
    yield "lists", (J, lower, upper)
    yield "arrays", tuple(a)
    for k in range(3):
        mixed = list(a)
        mixed[k] = [J, lower, upper][k]
        yield f"list at {k}", tuple(mixed)


@pytest.mark.parametrize("J, lower, upper, error", BAD)
def test_bad_rows_raise_the_same_error_whatever_the_input_type(J, lower, upper, error):
    for kind, args in _kinds(J, lower, upper):
        with pytest.raises(error) as info:
            Level(*args, name="L")
        assert isinstance(info.value, UvmsWbcError), kind


def test_good_rows_give_the_same_float_level_whatever_the_input_type():
    J, lower, upper = [[1, 0, 2], [0, 1, -1]], [0, -1], [1, 2]
    ref = Level(np.array(J, float), np.array(lower, float), np.array(upper, float))
    variants = [*list(_kinds(J, lower, upper)), ("int arrays", (np.array(J), np.array(lower), np.array(upper)))]
    for k in range(3):
        mixed = [np.array(J, float), np.array(lower, float), np.array(upper, float)]
        mixed[k] = np.array([J, lower, upper][k])                  # one integer array among float64 ones
        variants.append((f"int at {k}", tuple(mixed)))
    for kind, args in variants:
        lev = Level(*args)
        for a, b in ((lev.J, ref.J), (lev.lower, ref.lower), (lev.upper, ref.upper)):
            assert a.dtype == np.float64, kind
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("lower, upper, row", [
    ([1.0, 0.0, 3.0], [1.0, 1.0, 2.0], 2),          # an equality and an inequality row before the bad one
    ([1.0, 0.0, math.inf], [1.0, 1.0, math.inf], 2),
    ([1.0, 0.0, -math.inf], [1.0, 1.0, -math.inf], 2),
    ([1.0, 5.0, 0.0], [1.0, 1.0, 1.0], 1),
])
def test_the_error_names_the_first_bad_row(lower, upper, row):
    J = np.eye(3)
    for args in ((J, np.array(lower), np.array(upper)), (J.tolist(), lower, upper)):
        with pytest.raises(BoundsOrderError, match=f"row {row}:"):
            Level(*args, name="L")


def test_a_level_without_rows_is_accepted():
    lev = Level(np.zeros((0, 3)), np.zeros(0), np.zeros(0), "empty")
    assert lev.rows == 0 and lev.n == 3
    assert lev.residual_norm(np.ones(3)) == 0.0


def test_the_level_arrays_are_read_only_copies():
    J, lo, hi = np.eye(2), np.zeros(2), np.ones(2)
    lev = Level(J, lo, hi)
    J[0, 0] = lo[0] = hi[0] = 7.0
    assert lev.J[0, 0] == 1.0 and lev.lower[0] == 0.0 and lev.upper[0] == 1.0
    for arr in (lev.J, lev.lower, lev.upper):
        with pytest.raises(ValueError):
            arr[0] = 3.0


def test_a_name_that_is_not_a_string_becomes_its_text():
    assert Level(np.eye(2), np.zeros(2), np.ones(2), name=7).name == "7"
    assert "equality" in repr(Level.equality(np.eye(2), [1.0, 2.0], "E"))
    assert "inequality" not in repr(Level.equality(np.eye(2), [1.0, 2.0], "E"))
    assert "inequality" in repr(Level(np.eye(2), np.zeros(2), np.ones(2), "I"))


def test_an_equality_target_of_the_wrong_length_is_named():
    with pytest.raises(ShapeError, match="target"):
        Level.equality(np.eye(2), [1.0, 2.0, 3.0], "E")
    with pytest.raises(ShapeError, match="J"):
        Level.equality(np.ones((2, 2, 2)), [1.0, 2.0], "E")


def test_the_compiled_check_accepts_exactly_what_the_rules_accept():
    """_core.level_arrays_ok (the checked constructor's one pass) against the rules written out with numpy, on
    float64 arrays with a NaN or an infinity planted in J or a bound, or a bound order broken; and a level built
    through it equals one built by the Python path, copied and read-only."""
    from uvms_wbc._core import level_arrays_ok

    rng = np.random.default_rng(11)
    bad_seen = good_seen = 0
    for _ in range(400):
        m, n = int(rng.integers(0, 5)), int(rng.integers(1, 6))
        J = rng.standard_normal((m, n))
        lo, hi = -rng.random(m), rng.random(m)
        if m and rng.random() < 0.7:
            what = int(rng.integers(6))
            i = int(rng.integers(m))
            if what == 0:
                J[i, int(rng.integers(n))] = rng.choice([np.nan, np.inf, -np.inf])
            elif what == 1:
                lo[i] = np.nan
            elif what == 2:
                hi[i] = np.nan
            elif what == 3:
                lo[i], hi[i] = 1.0, -1.0
            elif what == 4:
                lo[i] = hi[i] = np.inf
            else:
                lo[i] = -np.inf  # allowed: one-sided
        rules = bool(np.isfinite(J).all() and not np.isnan(lo).any() and not np.isnan(hi).any()
                     and (lo <= hi).all() and not (lo == np.inf).any() and not (hi == -np.inf).any())
        assert level_arrays_ok(J, lo, hi) is rules
        bad_seen += not rules
        good_seen += rules
        if rules and m:
            lev = Level(J, lo, hi, "L")
            ref = Level(J.tolist(), lo.tolist(), hi.tolist(), "L")  # the Python path (lists)
            for a, b, src in ((lev.J, ref.J, J), (lev.lower, ref.lower, lo), (lev.upper, ref.upper, hi)):
                np.testing.assert_array_equal(a, b)
                assert not a.flags.writeable and not np.shares_memory(a, src)
    assert bad_seen > 100 and good_seen > 100
    # shapes and types the pass refuses (the Python path then names what is wrong or converts)
    assert not level_arrays_ok(np.ones((2, 3)), np.zeros(3), np.ones(3))
    assert not level_arrays_ok(np.ones((2, 3)).T, np.zeros(3), np.ones(3))  # not C-contiguous
    assert not level_arrays_ok(np.ones((2, 3), dtype=np.float32), np.zeros(2), np.ones(2))
    assert not level_arrays_ok([[1.0]], [0.0], [1.0])


@pytest.mark.parametrize("J", [np.full((2, 3), 1e155), [[1.0, -2e154, 0.0], [0.0, 1.0, 2.0]]])
def test_a_jacobian_whose_squares_overflow_is_refused_by_name(J):
    """Entries beyond about 1.3e154 are finite, but the solvers square J: refused, not a silent zeta = 0."""
    with pytest.raises(NonFiniteError, match=r"level 'big' J: entries up to .* overflow when squared"):
        Level(J, np.zeros(2), np.ones(2), name="big")
    ok = Level(np.full((2, 3), 1e150), np.zeros(2), np.ones(2))       # large but squarable: kept
    assert ok.J[0, 0] == 1e150
