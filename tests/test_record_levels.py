"""The record's per-level channels: residual ``||J zeta - clip(J zeta, lower, upper)||`` (compiled), status
and place in the stack of every active level."""

from types import SimpleNamespace

import numpy as np
import pytest

from uvms_wbc.sim.run_record import STATUS, level_rows
from uvms_wbc.solvers import Level


def _levels(rng, n):
    out = {}
    for name, m in (("a", 3), ("b", 1), ("c", 5), ("d", 2), ("e", 4)):
        J = rng.normal(size=(m, n))
        lower = rng.normal(size=m)
        upper = lower + np.where(rng.random(m) < 0.5, 0.0, rng.random(m))     # equalities and inequalities
        out[name] = Level(J, lower, upper, name)
    return out


def test_each_levels_residual_is_its_own_rows_slack_and_unlisted_levels_stay_empty():
    rng = np.random.default_rng(11)
    names = ("a", "b", "c", "d", "e", "f")
    index = {name: i for i, name in enumerate(names)}
    for trial in range(50):
        n = int(rng.integers(1, 40))
        levels = _levels(rng, n)
        active = tuple(rng.permutation(list(levels))[: int(rng.integers(1, 6))])
        zeta = np.round(rng.normal(size=n), 10)
        diagnostics = SimpleNamespace(names=active, statuses=("solved", "inaccurate") * 3, fallback=False)
        out = SimpleNamespace(active=active, levels=levels, diagnostics=diagnostics)
        residual, status, position = np.full(6, np.nan), np.full(6, -1, np.int8), np.full(6, -1, np.int8)
        level_rows(index, out, zeta, residual, status, position)
        for i, name in enumerate(names):
            if name not in active:
                assert np.isnan(residual[i]) and status[i] == -1 and position[i] == -1
                continue
            level, j = levels[name], active.index(name)
            w = (level.J * zeta).sum(axis=1)                   # one level on its own, in numpy
            want = np.linalg.norm(w - w.clip(level.lower, level.upper))
            scale = 1.0 + np.abs(level.J).sum() * np.abs(zeta).max() + np.abs(level.lower).max()
            assert abs(residual[i] - want) <= 1e-13 * scale, (trial, name)
            outside = (w < level.lower - 1e-9) | (w > level.upper + 1e-9)
            assert (residual[i] > 0.0) == bool(outside.any()) or abs(residual[i]) < 1e-9, (trial, name)
            assert position[i] == j
            assert status[i] == STATUS[("solved", "inaccurate")[j % 2]]


def test_a_fallback_marks_every_active_level():
    rng = np.random.default_rng(2)
    levels = _levels(rng, 7)
    out = SimpleNamespace(active=("b", "a"), levels=levels,
                          diagnostics=SimpleNamespace(names=("b", "a"), statuses=("solved", "solved"),
                                                      fallback=True))
    residual, status, position = np.full(2, np.nan), np.full(2, -1, np.int8), np.full(2, -1, np.int8)
    level_rows({"a": 0, "b": 1}, out, np.zeros(7), residual, status, position)
    assert status.tolist() == [STATUS["fallback"]] * 2 and position.tolist() == [1, 0]
    assert np.all(residual >= 0.0)


def test_residuals_refuse_a_level_whose_columns_do_not_match_zeta():
    from uvms_wbc import _sim

    level = Level(np.ones((2, 3)), np.zeros(2), np.ones(2), "a")
    with pytest.raises(ValueError, match="not \\(m, len\\(zeta\\)\\)"):
        _sim.level_residuals([level], np.zeros(4))
