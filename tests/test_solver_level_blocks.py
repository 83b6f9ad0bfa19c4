"""A level's equality and inequality blocks as its properties document them: ``None`` for a block the level
does not have (also for a level without rows), the rows split by ``lower == upper``, and every block read-only."""

import numpy as np
import pytest

from uvms_wbc.solvers.level import Level


def _blocks(lev: Level) -> list:
    return [lev.J_eq, lev.b_eq, lev.J_ineq, lev.lower_ineq, lev.upper_ineq]


@pytest.mark.parametrize("n", [1, 3])
def test_a_level_without_rows_has_no_blocks(n):
    lev = Level(np.zeros((0, n)), np.zeros(0), np.zeros(0), "empty")
    assert lev.rows == 0 and lev.n == n
    assert _blocks(lev) == [None] * 5
    assert lev.equality_rows.shape == (0,)


def test_an_inequality_only_level_has_no_equality_block():
    lev = Level([[1.0, 0.0], [0.0, 1.0]], [-1.0, 0.0], [1.0, np.inf])
    assert lev.J_eq is None and lev.b_eq is None
    np.testing.assert_array_equal(lev.J_ineq, np.eye(2))
    np.testing.assert_array_equal(lev.lower_ineq, [-1.0, 0.0])
    np.testing.assert_array_equal(lev.upper_ineq, [1.0, np.inf])


def test_an_equality_only_level_has_no_inequality_block():
    lev = Level.equality([[1.0, 2.0]], [3.0])
    assert lev.is_equality
    assert lev.J_ineq is None and lev.lower_ineq is None and lev.upper_ineq is None
    np.testing.assert_array_equal(lev.J_eq, [[1.0, 2.0]])
    np.testing.assert_array_equal(lev.b_eq, [3.0])


def test_a_mixed_level_splits_its_rows_and_every_block_is_read_only():
    J = np.arange(8.0).reshape(4, 2)
    lower = np.array([1.0, -np.inf, 2.0, 0.0])
    upper = np.array([1.0, 5.0, 2.0, 4.0])
    lev = Level(J, lower, upper)
    np.testing.assert_array_equal(lev.equality_rows, [True, False, True, False])
    np.testing.assert_array_equal(lev.J_eq, J[[0, 2]])
    np.testing.assert_array_equal(lev.b_eq, [1.0, 2.0])
    np.testing.assert_array_equal(lev.J_ineq, J[[1, 3]])
    np.testing.assert_array_equal(lev.lower_ineq, [-np.inf, 0.0])
    np.testing.assert_array_equal(lev.upper_ineq, [5.0, 4.0])
    for block in [lev.equality_rows, *_blocks(lev)]:
        assert not block.flags.writeable
        with pytest.raises(ValueError):
            block[0] = 0
    # and the split is made once: the same blocks on every read
    assert lev.J_ineq is lev.J_ineq and lev.equality_rows is lev.equality_rows


def test_an_all_equality_mask_is_read_only_too():
    lev = Level.equality(np.eye(2), [1.0, 2.0])
    assert not lev.equality_rows.flags.writeable
