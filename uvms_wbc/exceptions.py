"""Exceptions shared by the whole package.

Every error raised on bad input derives from :class:`UvmsWbcError`, so callers can catch
one type; the subclasses say what was wrong. Subpackages (``uvms_wbc.solvers``) define
their own exceptions on top of these.
"""

from __future__ import annotations


class UvmsWbcError(Exception):
    """Base class of every error raised by uvms_wbc."""


class ModelFileError(UvmsWbcError):
    """A URDF or parameter file is missing, unreadable or malformed."""


class ParameterError(UvmsWbcError, ValueError):
    """A model or scenario parameter is missing, unknown or out of its physical range."""


class ShapeError(UvmsWbcError, ValueError):
    """An array argument has the wrong shape."""


class DTypeError(ShapeError):
    """An array argument is not real numbers (complex, strings, ``None``, objects)."""


class NonFiniteError(UvmsWbcError, ValueError):
    """An array argument holds NaN or Inf, or a result overflowed (a state that became non-finite)."""


class QuaternionNormError(UvmsWbcError, ValueError):
    """A base quaternion in a configuration vector is not of unit norm."""


class ThrusterAllocationError(UvmsWbcError):
    """Thrust allocation failed (the QP could not be solved)."""


class FrameNotFoundError(ParameterError):
    """A frame the model needs (end-effector, tool, thruster) is not in the URDF."""


class MissingJointLimitError(ModelFileError):
    """A revolute or prismatic URDF joint has no ``<limit>`` element."""


class MasslessBodyError(ModelFileError):
    """A joint moves no inertia, so the mass matrix is singular."""


class RootJointError(ModelFileError):
    """A URDF gives the vehicle a root joint of its own (a ``floating`` joint, a ``world`` link fixed to the
    hull): the toolkit adds the vehicle's free-flyer joint itself."""
