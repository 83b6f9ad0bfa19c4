"""Exceptions raised by :mod:`uvms_wbc.vision`.

All derive from :class:`uvms_wbc.exceptions.UvmsWbcError`; each message says which
points, which parameter or which file key was at fault.
"""

from __future__ import annotations

from collections.abc import Sequence

from uvms_wbc.exceptions import ModelFileError, ParameterError, UvmsWbcError


class VisionError(UvmsWbcError):
    """Base class of the errors raised by the vision subpackage."""


class TargetNotVisibleError(VisionError):
    """Some target points cannot be seen: behind the camera, outside the field of view,
    or the camera is on the far side of the target plane.

    Attributes:
        behind: indices of the points with depth ``z_C <= z_min`` in the camera frame.
        outside: indices of the points in front of the camera but outside the image.
    """

    def __init__(self, message: str, behind: Sequence[int] = (), outside: Sequence[int] = ()) -> None:
        super().__init__(message)
        self.behind: tuple[int, ...] = tuple(int(i) for i in behind)
        self.outside: tuple[int, ...] = tuple(int(i) for i in outside)


class DegenerateTargetError(VisionError, ValueError):
    """A target (or a set of image points) cannot define the moments: fewer than the
    required points, fewer than 3 distinct points, all points collinear, points off
    the plane, or an in-plane axis hint parallel to the plane normal."""


class VisionConfigError(ModelFileError, ParameterError):
    """The vision TOML file is missing, unreadable, or has a missing, unknown or bad key."""
