"""Loader of the vision and contact set-up file ``models/vision.toml`` (the numbers; the scene builds the
wall from them, and the force sensor is the scenario's ``[plant]``).

Every section and key of the shipped file is required (but ``[world]``: its ``frame``, the convention the
file's vectors in I are written in, defaults to ``"NED"``, the paper's) and no other is accepted; a missing, unknown
or ill-typed key raises :class:`VisionConfigError` naming the file and the key (read with
:class:`uvms_wbc.config_reader.Section`, like every data file of the package). The numbers and their
sources are in the TOML file itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.config_reader import Section, read_toml
from uvms_wbc.exceptions import ModelFileError, ParameterError, UvmsWbcError
from uvms_wbc.package_data import model_file
from uvms_wbc.validation import as_vector
from uvms_wbc.vision.camera import PinholeCamera
from uvms_wbc.vision.camera_mount import CameraMount
from uvms_wbc.vision.exceptions import VisionConfigError
from uvms_wbc.vision.moments import desired_area
from uvms_wbc.vision.target import Target

WORLD_FRAMES = ("NED", "ENU")
"""The conventions of I a vision file may be written in (``[world] frame``; default ``"NED"``)."""

#: NED <-> ENU: x and y exchanged, z negated (its own inverse).
NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass(frozen=True)
class VisionSetup:
    """The default set-up read from ``vision.toml`` (frames and units: see the file).

    Attributes:
        camera: the pinhole camera.
        mount: the fixed transform E -> C (``l_c`` in E, ``R_E_C``).
        wall_x_e: wall offset along its normal [m]; wall_normal_I: unit normal into the wall, in I.
        target_side [m], target_extra_point, target_x_axis_hint_I: the target pattern.
        z_star: ``Z*`` [m]; tangential_offset: ``(o_x, o_y)`` [m] added to ``(x_n, y_n)``.
        contact_stiffness [N/m], contact_damping [N s/m]: the contact law (a change during a run is the
        scenario's: ``[contact_change]`` in its file).
        world_frame: the convention the file's vectors in I are written in, ``"NED"`` (z down, the paper's
        and the default) or ``"ENU"`` (z up); :meth:`in_world` turns them into a robot's convention.
        source: the file read.
    """

    camera: PinholeCamera
    mount: CameraMount
    wall_x_e: float
    wall_normal_I: np.ndarray
    target_side: float
    target_extra_point: bool
    target_x_axis_hint_I: np.ndarray
    z_star: float
    tangential_offset: np.ndarray
    contact_stiffness: float
    contact_damping: float
    source: Path
    world_frame: str = "NED"

    def make_target(self, center_I: ArrayLike) -> Target:
        """The target pattern centred at ``center_I`` [m], which must lie on the wall (1e-6 m)."""
        c = as_vector(center_I, 3, "center_I")
        off = float(self.wall_normal_I @ c) - self.wall_x_e
        if abs(off) > 1e-6:
            raise VisionConfigError(f"target centre {c.tolist()} is {off:.4g} m off the wall plane")
        return Target.square(
            c, self.wall_normal_I, self.target_side, self.target_x_axis_hint_I, self.target_extra_point
        )

    def in_world(self, world_frame: str) -> VisionSetup:
        """This set-up with its vectors in I (the wall's normal and the target's axis hint) written in
        ``world_frame`` (``"NED"`` or ``"ENU"``), by the usual change of convention: x and y exchanged, z
        negated (north-east-down to east-north-up and back, a proper rotation). The mount is in E and moves
        with the robot: it is unchanged; so is the wall's offset along its (converted) normal."""
        if world_frame not in WORLD_FRAMES:
            raise ParameterError(f"world_frame must be one of {', '.join(WORLD_FRAMES)}, got {world_frame!r}")
        if world_frame == self.world_frame:
            return self
        return replace(self, wall_normal_I=NED_ENU @ self.wall_normal_I,
                       target_x_axis_hint_I=NED_ENU @ self.target_x_axis_hint_I, world_frame=world_frame)

    def with_wall_through(self, point_I: ArrayLike, distance: float) -> VisionSetup:
        """This set-up with its wall moved along its normal to lie ``distance`` [m] beyond ``point_I`` [m]
        (in I): how a robot that keeps its own start sees the wall at the scenario's initial ``a_n``."""
        p = as_vector(point_I, 3, "point_I")
        d = float(distance)
        if not np.isfinite(d) or d <= 0.0:
            raise ParameterError(f"distance must be a finite number of metres > 0, got {distance!r}")
        return replace(self, wall_x_e=float(self.wall_normal_I @ p) + d)

    def a_star(self, target: Target) -> float:
        """``a*`` of ``target`` at ``z_star`` (:func:`~uvms_wbc.vision.moments.desired_area`)."""
        return desired_area(target, self.z_star)


def default_config_path() -> Path:
    """``vision.toml`` shipped with the package (:func:`uvms_wbc.package_data.model_file`)."""
    try:
        return model_file("vision.toml")
    except ModelFileError as exc:
        raise VisionConfigError(str(exc)) from exc


def load_vision_config(path: str | Path | None = None) -> VisionSetup:
    """Read and check a vision set-up file (default: :func:`default_config_path`); every key of the shipped
    file is required (but ``[world]``, default ``frame = "NED"``) and no other is accepted. Errors name the file
    and the key."""
    file = default_config_path() if path is None else Path(path)
    try:
        root = Section(read_toml(file), str(file))
        setup = _parse(root, file)
    except VisionConfigError:
        raise
    except (ModelFileError, ParameterError) as exc:
        raise VisionConfigError(str(exc)) from exc
    return setup


def _parse(root: Section, file: Path) -> VisionSetup:
    cam = root.section("camera")
    try:
        camera = PinholeCamera.from_fov(math.radians(cam.number("h_fov_deg")), math.radians(cam.number("v_fov_deg")),
                                        cam.number("width"), cam.number("height"), cam.number("z_min"))
    except UvmsWbcError as exc:
        if isinstance(exc, ParameterError) and str(exc).startswith(str(file)):
            raise
        raise VisionConfigError(f"{file}: [camera]: {exc}") from exc
    cam.finish()
    mnt = root.section("mount")
    l_c, quat = mnt.vector("l_c", 3), mnt.vector("quaternion_E_C", 4)
    mnt.finish()
    try:
        mount = CameraMount.from_quaternion(l_c, quat)
    except UvmsWbcError as exc:
        raise VisionConfigError(f"{file}: [mount]: {exc}") from exc
    wall = root.section("wall")
    x_e, normal = wall.number("x_e"), wall.vector("normal", 3)
    wall.finish()
    n_norm = float(np.linalg.norm(normal))
    if n_norm < 1e-12:
        raise VisionConfigError(f"{file}: [wall] normal must be non-zero")
    tgt = root.section("target")
    side, extra, hint = tgt.number("side", positive=True), tgt.flag("extra_point"), tgt.vector("x_axis_hint", 3)
    tgt.finish()
    feat = root.section("features")
    z_star, offset = feat.number("z_star", positive=True), feat.vector("tangential_offset", 2)
    feat.finish()
    con = root.section("contact")
    stiffness, damping = con.number("stiffness", nonnegative=True), con.number("damping", nonnegative=True)
    con.finish()
    world = root.section("world", required=False)
    world_frame = "NED"
    if world is not None:
        world_frame = world.string("frame", default="NED", choices=WORLD_FRAMES)
        world.finish()
    root.finish()
    setup = VisionSetup(
        camera=camera, mount=mount, wall_x_e=x_e, wall_normal_I=normal / n_norm,
        target_side=side, target_extra_point=extra, target_x_axis_hint_I=hint, z_star=z_star,
        tangential_offset=offset, contact_stiffness=stiffness, contact_damping=damping, source=file,
        world_frame=world_frame,
    )
    try:
        setup.make_target(setup.wall_x_e * setup.wall_normal_I)  # the pattern and hint are valid
    except UvmsWbcError as exc:
        raise VisionConfigError(f"{file}: [target]: {exc}") from exc
    return setup
