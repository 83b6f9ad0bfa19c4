"""CWBC paths against their closed forms, with a Lipschitz bound on every step of an alpha grid.

Two-variable stacks whose transitions can be solved by hand (derivations in the docstrings), with levels
that have one infinite side, so the gradual opening of an infinite bound is on the path:

- ``P``: z1 >= 3, z2 <= 10 (each row one-sided); ``B``: z1 + z2 = 0; ``Q``: z1 >= 3, z2 >= 1.
"""

from __future__ import annotations

import numpy as np
import pytest

from uvms_wbc.solvers import ContinuousSolver, Level

INF = np.inf
P = Level(np.eye(2), [3.0, -INF], [INF, 10.0], "P")
B = Level(np.array([[1.0, 1.0]]), [0.0], [0.0], "B")
Q = Level(np.eye(2), [3.0, 1.0], [INF, INF], "Q")
TOL = 1e-5          # ProxSuite's accuracy on active rows: 1e-6 to 1e-5


def insert_path(beta: float) -> np.ndarray:
    """P inserted above B with weight beta. Old answer z = 0, so P's blended box is z1 in [3 beta, 3 beta + o],
    z2 in [-o, 10 beta] with the opening o = beta / (1 - beta) of z2's infinite lower side. B then wants
    z1 = -z2: reachable once o >= 3 beta (beta >= 2/3); before, the corner (3 beta, -o)."""
    if beta >= 1.0:
        return np.array([3.0, -3.0])
    o = beta / (1.0 - beta)
    return np.array([3.0 * beta, -min(o, 3.0 * beta)])


#: sup |d insert_path / d beta|: 3 on z1 and 1 / (1 - beta)^2 <= 9 on z2 (at beta = 2/3)
L_INSERT = float(np.hypot(3.0, 9.0))


def swap_path(alpha: float) -> np.ndarray:
    """Q above B trading places. zeta_ji solves {B, Q}: (1, -1); zeta_ij solves {Q((1 - a) x), B}:
    (3, 1)(1 - a), so L_cj asks z1 + z2 = 4 (1 - a)^2 while L_ci asks z >= (1 - a) (3, 1) + a (1, -1),
    whose smallest sum, 4 (1 - a), is never below it: the answer is that corner, (3 - 2 a, 1 - 2 a)."""
    return np.array([3.0 - 2.0 * alpha, 1.0 - 2.0 * alpha])


L_SWAP = 2.0 * np.sqrt(2.0)


def _grid() -> np.ndarray:
    """Step 0.01 over [0, 1], and step 0.001 over the first and last 0.01 (where infinite sides open)."""
    return np.unique(np.concatenate([np.linspace(0, 1, 101), np.linspace(0, 0.01, 11), np.linspace(0.99, 1, 11)]))


def _check(path, reference, lipschitz: float) -> None:
    alpha = _grid()
    zs = np.array([path(a) for a in alpha])
    ref = np.array([reference(a) for a in alpha])
    np.testing.assert_allclose(zs, ref, rtol=0, atol=TOL)
    steps = np.linalg.norm(np.diff(zs, axis=0), axis=1)
    assert np.all(steps <= lipschitz * np.diff(alpha) + 2 * TOL), alpha[1:][steps > lipschitz * np.diff(alpha)]


def test_an_insertion_with_one_sided_rows_follows_its_closed_form():
    s = ContinuousSolver(2)
    _check(lambda a: s.insert([B], 0, P, a).zeta, insert_path, L_INSERT)


def test_a_removal_with_one_sided_rows_is_the_insertion_backwards():
    s = ContinuousSolver(2)
    _check(lambda a: s.remove([P, B], 0, a).zeta, lambda a: insert_path(1.0 - a), L_INSERT)


def test_a_swap_with_one_sided_rows_follows_its_closed_form():
    s = ContinuousSolver(2)
    _check(lambda a: s.swap([Q, B], 0, a).zeta, swap_path, L_SWAP)


@pytest.mark.parametrize("profile", ["cosine", "smoothstep", "sigmoid"])
def test_a_scheduled_insertion_moves_at_most_l_times_the_alpha_step(profile):
    """Through the TransitionStack clock: each control step moves zeta by at most L |alpha_k+1 - alpha_k|."""
    from uvms_wbc.solvers import TransitionStack

    stack = TransitionStack(["B"], n=2, activation=profile)
    stack.add("P", index=0, duration=1.0, t=0.0)
    levels = {"B": B, "P": P}
    zs, alphas = [], []
    for k in range(252):                               # 4 ms control steps over the 1 s transition
        zs.append(stack.step(k * 4e-3, levels).zeta)
        alphas.append(stack.alpha if stack.alpha is not None else 1.0)
    zs, alphas = np.array(zs), np.array(alphas)
    np.testing.assert_allclose(zs[-1], [3.0, -3.0], atol=TOL)
    steps = np.linalg.norm(np.diff(zs, axis=0), axis=1)
    assert np.all(steps <= L_INSERT * np.abs(np.diff(alphas)) + 2 * TOL)
