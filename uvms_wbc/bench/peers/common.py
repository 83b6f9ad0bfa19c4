"""What the peers share: the back-ends tried and the contract every cascade peer keeps."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from uvms_wbc.solvers import Level

QPSOLVERS_BACKENDS = ("daqp", "quadprog", "proxqp", "clarabel")
"""qpsolvers back-ends tried, in order (others are slower or inexact at default tolerances on these sizes)."""
CASADI_PLUGINS = ("qpoases", "proxqp", "daqp")
"""CasADi ``conic`` plugins tried: qpOASES (CasADi's classic active-set QP) first."""


class CascadePeer(Protocol):
    """A peer solving the strict cascade: ``solve(levels) -> zeta`` (n,).

    On a failed solve it returns its previous answer (zeros before the first) and counts the failure in
    ``failures``, so that the step is still timed and the failure reported.
    """

    failures: int

    def solve(self, levels: Sequence[Level]) -> np.ndarray:
        """The cascade's zeta (n,), in the units of the levels' variables."""
        ...
