"""Thrusters read from URDF frames: each thruster pushes along one axis of a frame fixed to the vehicle.

A parameter file's ``[thrusters]`` with ``frames = [...]`` and ``axis = "x"`` names the frames (a link's or
a fixed joint's); the position of each frame's origin in B and its ``axis`` expressed in B make the
:class:`~uvms_wbc.model.parameters.ThrusterLayout` the thrust map is built from.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from uvms_wbc.exceptions import FrameNotFoundError, ParameterError
from uvms_wbc.model.parameters import ThrusterFrames, ThrusterLayout

_ROOT_JOINT = 1      # the free-flyer: frames on it are fixed to the vehicle


def axis_vector(axis: str) -> np.ndarray:
    """Unit vector of ``"x"``, ``"-y"``, ...: the thrust direction in the thruster's frame."""
    sign = -1.0 if axis.startswith("-") else 1.0
    return sign * np.eye(3)["xyz".index(axis[-1])]


def layout_from_frames(model: pin.Model, spec: ThrusterFrames) -> ThrusterLayout:
    """Positions and unit directions in B of the thrusters named by ``spec``'s frames."""
    positions, directions = [], []
    local = axis_vector(spec.axis)
    for name in spec.frames:
        if not model.existFrame(name):
            raise FrameNotFoundError(f"[thrusters] frames: '{name}' is not a frame of the URDF")
        frame = model.frames[model.getFrameId(name)]
        if frame.parentJoint != _ROOT_JOINT:
            raise ParameterError(f"[thrusters] frames: '{name}' moves with joint "
                                 f"'{model.names[frame.parentJoint]}', a thruster must be fixed to the vehicle")
        positions.append(frame.placement.translation.copy())
        directions.append(frame.placement.rotation @ local)
    return ThrusterLayout(tuple(spec.frames), np.array(positions), np.array(directions),
                          spec.min_thrust.copy(), spec.max_thrust.copy(), spec.time_constant)
