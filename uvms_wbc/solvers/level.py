"""One priority level of a stack: the rows ``lower <= J zeta <= upper``.

A row with ``lower == upper`` is an equality (a velocity reference ``J zeta = xdot``); a row with
``lower < upper`` is an inequality, one-sided when a bound is ``-inf`` or ``+inf``. This is the
paper's task ``L_i(J_i, xdot_l, xdot_u)`` (Sec. 3.1).

The slack of a row at ``zeta`` is the paper's ``w``: ``w = J zeta - clip(J zeta, lower, upper)``,
zero inside the bounds, signed outside them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc._core import level_arrays_ok, level_residual_norm
from uvms_wbc.exceptions import NonFiniteError, ShapeError
from uvms_wbc.solvers.exceptions import BoundsOrderError
from uvms_wbc.validation import as_matrix, as_scalar, as_vector


def _bound_vector(x: ArrayLike, m: int, what: str) -> np.ndarray:
    """A bound as a fresh float vector of length ``m``; a scalar is broadcast to every row."""
    if x is None or isinstance(x, str | bytes) or np.ndim(x) == 0:    # None and strings named, not float()'d
        x = np.full(m, as_scalar(x, what, allow_inf=True))
    return np.array(as_vector(x, m, what, allow_inf=True), dtype=float)


def _checked_arrays(J: ArrayLike, lower: ArrayLike, upper: ArrayLike, name: object
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The slow path of Level's constructor: any array-like converted to fresh float arrays and checked, raising
    the error that names the argument (ShapeError, NonFiniteError, BoundsOrderError)."""
    label = f"level {name!r}" if name else "level"
    Jm = np.array(as_matrix(J, (None, None), f"{label} J"), dtype=float)
    with np.errstate(over="ignore"):
        squares_finite = bool(np.isfinite(np.dot(Jm.ravel(), Jm.ravel())))
    if not squares_finite:
        big = float(np.abs(Jm).max())
        raise NonFiniteError(f"{label} J: entries up to {big:.3g} overflow when squared (the solvers square J; "
                             "scale the task's rows)")
    m = Jm.shape[0]
    lo = _bound_vector(lower, m, f"{label} lower")
    hi = _bound_vector(upper, m, f"{label} upper")
    if m and not ((lo <= hi).all() and float(lo.max()) < np.inf and float(hi.min()) > -np.inf):
        bad = (lo > hi) | (lo == np.inf) | (hi == -np.inf)
        i = int(np.argmax(bad))
        raise BoundsOrderError(f"{label} row {i}: lower={lo[i]} > upper={hi[i]} (or an unsatisfiable infinite bound)")
    return Jm, lo, hi


@dataclass(frozen=True, slots=True, eq=False, repr=False, init=False)
class Level:
    """Rows ``lower <= J zeta <= upper`` of one priority level (``J``: m x n, bounds: m).

    Validated at construction: ``J`` must be a finite 2-D array, ``lower``/``upper`` vectors of
    length m (or scalars) with no NaN, ``lower <= upper`` row by row, no ``lower = +inf`` and no
    ``upper = -inf``. Raises :class:`~uvms_wbc.exceptions.ShapeError`,
    :class:`~uvms_wbc.exceptions.NonFiniteError` or :class:`BoundsOrderError`, naming the argument.
    Float64 numpy arrays of the right shapes are checked in one pass of the compiled core
    (:func:`uvms_wbc._core.level_arrays_ok`, about 1 us per level with the copies); anything else (lists,
    other dtypes, scalar bounds) is converted and checked in Python. :meth:`unchecked` skips both, for
    trusted callers.

    The arrays are copied and made read-only, so a level cannot change under a solver.
    """

    J: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    name: str = ""
    _blocks: tuple | None = field(default=None)
    """(equality mask, J_E, b_E, J_I, l_I, u_I), split on first use: the compiled cascade reads J and the
    bounds alone, so a level built per step and handed to it is never split."""

    def __init__(self, J: ArrayLike, lower: ArrayLike, upper: ArrayLike, name: str = "") -> None:
        if level_arrays_ok(J, lower, upper):
            # float64 arrays of the right shapes, J finite, bounds ordered (checked in one compiled pass)
            J, lower, upper = J.copy(), lower.copy(), upper.copy()  # type: ignore[union-attr]
        else:
            J, lower, upper = _checked_arrays(J, lower, upper, name)
        J.setflags(write=False)
        lower.setflags(write=False)
        upper.setflags(write=False)
        put = object.__setattr__
        put(self, "J", J)
        put(self, "lower", lower)
        put(self, "upper", upper)
        put(self, "name", name if type(name) is str else str(name))
        put(self, "_blocks", None)

    def _split(self) -> tuple:
        """The rows split into the equality block (J_E, b_E) and the inequality block, made once."""
        if self._blocks is not None:
            return self._blocks
        eq = self.lower == self.upper
        eq.setflags(write=False)
        if eq.all():
            rows = self.J.shape[0] > 0
            blocks = (eq, self.J if rows else None, self.lower if rows else None, None, None, None)
        else:
            ineq = ~eq
            some = bool(eq.any())
            parts = [self.J[eq] if some else None, self.lower[eq] if some else None,
                     self.J[ineq], self.lower[ineq], self.upper[ineq]]
            for block in parts:
                if block is not None:
                    block.setflags(write=False)
            blocks = (eq, *parts)
        object.__setattr__(self, "_blocks", blocks)
        return blocks

    @classmethod
    def unchecked(cls, J: np.ndarray, lower: np.ndarray, upper: np.ndarray, name: str = "") -> Level:
        """A level built without validation, for trusted callers (the solvers' derived bounds, the tasks'
        levels): ``J`` (m, n), ``lower`` and ``upper`` (m,) must already be read-only C-contiguous float64
        arrays, finite where the constructor requires it, with ``lower <= upper``. Nothing is checked or copied;
        any other input gives wrong answers, not errors: use ``Level(...)`` for anything else."""
        self = object.__new__(cls)
        put = object.__setattr__
        put(self, "J", J)
        put(self, "lower", lower)
        put(self, "upper", upper)
        put(self, "name", name)
        put(self, "_blocks", None)
        return self

    @classmethod
    def equality(cls, J: ArrayLike, target: ArrayLike, name: str = "") -> Level:
        """The equality level ``J zeta = target``."""
        J = as_matrix(J, (None, None), f"level {name!r} J")
        t = _bound_vector(target, J.shape[0], f"level {name!r} target")
        return cls(J, t, t.copy(), name)

    def with_bounds(self, lower: ArrayLike, upper: ArrayLike) -> Level:
        """The same Jacobian with new (validated) bounds."""
        return Level(self.J, lower, upper, self.name)

    def renamed(self, name: str) -> Level:
        """The same rows under another name."""
        return Level.unchecked(self.J, self.lower, self.upper, name)

    @property
    def equality_rows(self) -> np.ndarray:
        """Boolean mask of the equality rows (``lower == upper``), read-only."""
        return self._split()[0]

    @property
    def is_equality(self) -> bool:
        """True when every row is an equality (``lower == upper``)."""
        return bool(self._split()[0].all())

    @property
    def J_eq(self) -> np.ndarray | None:
        """The equality rows' Jacobian ``J_E`` (read-only view), ``None`` if the level has none."""
        return self._split()[1]

    @property
    def b_eq(self) -> np.ndarray | None:
        """The equality rows' targets ``b_E`` (``J_E zeta = b_E``), ``None`` if the level has none."""
        return self._split()[2]

    @property
    def J_ineq(self) -> np.ndarray | None:
        """The inequality rows' Jacobian ``J_I`` (read-only view), ``None`` if the level has none."""
        return self._split()[3]

    @property
    def lower_ineq(self) -> np.ndarray | None:
        """The inequality rows' lower bounds ``l_I``, ``None`` if the level has none."""
        return self._split()[4]

    @property
    def upper_ineq(self) -> np.ndarray | None:
        """The inequality rows' upper bounds ``u_I``, ``None`` if the level has none."""
        return self._split()[5]

    @property
    def rows(self) -> int:
        """Number of rows m."""
        return self.J.shape[0]

    @property
    def n(self) -> int:
        """Number of variables (columns of J)."""
        return self.J.shape[1]

    def slack(self, zeta: ArrayLike) -> np.ndarray:
        """The paper's slack ``w = J zeta - clip(J zeta, lower, upper)`` (m,), in the row's units."""
        v = self.J @ np.asarray(zeta, dtype=float)
        return v - np.clip(v, self.lower, self.upper)

    def residual_norm(self, zeta: ArrayLike) -> float:
        """``||w||_2``: how far ``zeta`` (n,) is from satisfying every row of this level, in the rows' units.
        Computed by the compiled kernel the cascade and the run record use (:func:`uvms_wbc._core.level_residual_norm`).
        Raises :class:`~uvms_wbc.exceptions.ShapeError` unless ``zeta`` has n entries."""
        z = np.ascontiguousarray(zeta, dtype=float)
        if z.shape != (self.J.shape[1],):
            raise ShapeError(f"zeta must have shape ({self.J.shape[1]},), got {z.shape}")
        return level_residual_norm(self, z)

    def __repr__(self) -> str:
        kind = "equality" if self.is_equality else "inequality"
        return f"Level(name={self.name!r}, rows={self.rows}, n={self.n}, {kind})"
