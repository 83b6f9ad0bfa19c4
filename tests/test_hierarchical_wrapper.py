"""The wrapper of the compiled cascade: what ``advance`` does with entries that are not levels of n columns
(a named error, not a crash of the interpreter), and what ``solve`` reports, on stacks solved by hand."""

import numpy as np
import pytest

from uvms_wbc.exceptions import ShapeError
from uvms_wbc.solvers import HierarchicalSolver, Level
from uvms_wbc.solvers.exceptions import StackError

GOOD = Level.equality([[1.0, 0.0]], [1.0], "x")


@pytest.mark.parametrize("levels, error, named", [
    ("main", StackError, "entry 0 is a str"),
    ([GOOD, 3], StackError, "entry 1 is a int"),
    ([Level.equality([[1.0, 0.0, 0.0]], [1.0], "wide")], ShapeError, "'wide'"),
])
def test_advance_names_an_entry_that_is_not_a_level_of_n_columns(levels, error, named):
    s = HierarchicalSolver(2)
    with pytest.raises(error, match=named):
        s.advance(s.begin(), levels, "main", minimum_norm=True)
    # and the solver still works afterwards
    np.testing.assert_allclose(s.advance(s.begin(), [GOOD], "main", minimum_norm=True).z, [1.0, 0.0], atol=1e-9)
