"""The strict cascade's settings as one checked value, :class:`SolverOptions`, mirrored field by field by the
compiled cascade's :class:`uvms_wbc._core.CascadeOptions` (:meth:`SolverOptions.core`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from uvms_wbc._core import CascadeOptions
from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.solvers.exceptions import SolverOptionError
from uvms_wbc.validation import as_scalar, short_repr

MAX_ITER_LIMIT = 1_000_000
"""Our bound on ``max_iter``: a QP that needs more than a million iterations per control step has failed."""

MAX_VARIABLES = 2000
"""The most variables ``n`` a stack solver takes: the cascade is dense (n x n matrices per level), and a
whole-body controller of more than two thousand variables is not one; a larger ``n`` is refused instead of
allocating gigabytes."""


@dataclass(frozen=True, slots=True)
class SolverOptions:
    """Settings of the strict cascade (and of the weighted QP's ProxSuite solve).

    Attributes:
        damping: ``lambda >= 0``; adds ``lambda ||zeta||^2`` to every level's objective (damped least squares)
            to bound zeta near singular Jacobians. 0 gives the exact cascade.
        closed_form: try the certified closed-form step before each QP.
        eps_abs: ProxSuite absolute tolerance.
        max_iter: ProxSuite iteration limit per QP (an integer in [1, MAX_ITER_LIMIT]).
        accept_tol: a QP stopped by ``max_iter`` is still accepted (status ``"inaccurate"``) when its primal and
            dual residuals are below this and its duality gap below ``sqrt(accept_tol) * (1 + |objective|)``;
            0 makes every stop an error.
        feasibility_tol: widening of the fixed inequality rows of the levels above, and the tolerance of the
            closed-form certificate and of the bounds.
        rank_tol: singular values below ``rank_tol * max(1, s_max)`` do not fix a direction.
        violation_tol: an inequality row with ``|w*| > violation_tol`` is frozen as an equality.
        active_set: with ``closed_form``, solve the rows that bind (a level's own inequality rows, the rows
            above that a level's step or the final minimum-norm point crosses) by a primal active set
            warm-started from the held set of the last call, accepted only on its KKT conditions; a QP only
            when they fail. False: those levels go to ProxSuite (the cascade before the active set).
    """

    damping: float = 0.0
    closed_form: bool = True
    eps_abs: float = 1e-9
    max_iter: int = 200
    accept_tol: float = 1e-6
    feasibility_tol: float = 1e-8
    rank_tol: float = 1e-9
    violation_tol: float = 1e-7
    active_set: bool = True

    def __post_init__(self) -> None:
        put = object.__setattr__
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in ("closed_form", "active_set"):
                if not isinstance(value, bool | np.bool_):
                    raise SolverOptionError(f"{f.name} must be True or False, got {value!r}")
                put(self, f.name, bool(value))
            elif f.name == "max_iter":
                if isinstance(value, bool) or not isinstance(value, int | np.integer) \
                        or not 1 <= value <= MAX_ITER_LIMIT:
                    raise SolverOptionError(
                        f"max_iter must be an integer in [1, {MAX_ITER_LIMIT}], got {short_repr(value)}")
                put(self, f.name, int(value))
            else:
                try:
                    put(self, f.name, as_scalar(value, f.name, low=0.0))
                except UvmsWbcError:
                    raise SolverOptionError(f"{f.name} must be a finite number >= 0, got {short_repr(value)}") from None

    @classmethod
    def from_keywords(cls, options: Mapping[str, Any]) -> SolverOptions:
        """The options named in ``options`` (the rest at their defaults); an unknown name is refused, listing
        the known ones."""
        known = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(options) - set(known))
        if unknown:
            raise SolverOptionError(f"unknown solver option(s) {unknown} (known: {', '.join(known)})")
        return cls(**options)

    def core(self) -> CascadeOptions:
        """The same settings as the compiled cascade's :class:`~uvms_wbc._core.CascadeOptions`."""
        out = CascadeOptions()
        for f in dataclasses.fields(self):
            setattr(out, f.name, getattr(self, f.name))
        return out
