"""Exceptions of :mod:`uvms_wbc.solvers`.

Bad shapes and NaN/Inf raise the package-wide :class:`~uvms_wbc.exceptions.ShapeError` and
:class:`~uvms_wbc.exceptions.NonFiniteError`; the errors below are specific to levels, stacks
and QP solves. All derive from :class:`~uvms_wbc.exceptions.UvmsWbcError`.
"""

from __future__ import annotations

from uvms_wbc.exceptions import UvmsWbcError


class BoundsOrderError(UvmsWbcError, ValueError):
    """A level or variable bound has ``lower > upper`` (or a row that no value can satisfy)."""


class StackError(UvmsWbcError, ValueError):
    """A stack of levels is malformed: empty, bad index, duplicate or inconsistent names."""


class UnknownLevelError(UvmsWbcError, KeyError):
    """A level name is not in the stack, or a required level is missing from the input mapping."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class ActivationError(UvmsWbcError, ValueError):
    """An activation profile is unknown or does not map 0 to 0 and 1 to 1."""


class SolverOptionError(UvmsWbcError, ValueError):
    """A solver option or a transition argument is out of its range (a tolerance, ``max_iter``, a weight,
    ``alpha``, a duration, ``on_failure``)."""


class InfeasibleStackWarning(UserWarning):
    """The top level of a strict stack cannot be met within the hard bounds: it was relaxed in the
    least-squares sense (see :attr:`~uvms_wbc.solvers.diagnostics.Diagnostics.infeasible`)."""


class SolverError(UvmsWbcError):
    """A QP of the cascade could not be solved; nothing usable was returned.

    Attributes name the level (``level_name``, ``level_index``, ``branch``) and the
    back-end's ``status`` and ``iterations``.
    """

    def __init__(
        self,
        message: str,
        *,
        level_name: str = "",
        level_index: int = -1,
        branch: str = "",
        status: str = "",
        iterations: int = 0,
    ) -> None:
        super().__init__(message)
        self.level_name = level_name
        self.level_index = level_index
        self.branch = branch
        self.status = status
        self.iterations = iterations


class IterationLimitError(SolverError):
    """ProxSuite stopped at its iteration limit (``max_iter``) before reaching the tolerance."""
