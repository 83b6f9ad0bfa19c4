"""Load a UVMS from a URDF and a parameter file: :func:`load_uvms`.

The URDF gives the rigid bodies, joints, limits and geometry; the root becomes a Pinocchio free-flyer.
Hydrodynamics come from the collision geometry of each body, reduced to cylinders (URDF cylinders exactly,
boxes, spheres and meshes through the cylinder that fills their bounding box) and the coefficients of the
parameter file; a ``[vehicle]`` section replaces the estimate for the root body with published numbers
(and, with ``mass`` and ``inertia``, the rigid-body data of the vehicle body: the root link and every
link fixed to it, which Pinocchio merges into one body). Thrusters are listed in the parameter
file or read from URDF frames. Any URDF of a vehicle with a serial arm loads this way; without a parameter
file the defaults of :class:`~uvms_wbc.model.parameters.UVMSParameters` apply.

The parsed URDF (its Pinocchio model and geometry models) is cached per process, keyed by the text's SHA-256
(so by the file's content, whatever its path or modification time) and the mesh folders:
:func:`parsed_model` and :func:`parsed_geometry` return copies, so a caller that changes its model (the
vehicle's inertia, gravity) never changes the cached one.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from uvms_wbc.config_reader import is_file
from uvms_wbc.exceptions import MasslessBodyError, ModelFileError, ParameterError
from uvms_wbc.model import hydrodynamics as hydro
from uvms_wbc.model.parameters import ThrusterFrames, UVMSParameters, load_parameters
from uvms_wbc.model.robot import UVMS
from uvms_wbc.model.thruster_frames import layout_from_frames
from uvms_wbc.model.urdf_builder import build_uvms_urdf
from uvms_wbc.model.urdf_text import check_joint_limits, check_root

DEFAULT_URDF = "uvms.urdf"
DEFAULT_PARAMETERS = "uvms.toml"


def model_dir() -> Path:
    """The folder of the shipped model files: inside the installed package, or the repository's ``models/``."""
    here = Path(__file__).resolve().parent.parent
    for candidate in (here / "_models", here.parent / "models"):
        if (candidate / DEFAULT_URDF).is_file():
            return candidate
    raise ModelFileError(f"the shipped model files were not found next to {here}")


def example_robot_data_dir() -> Path:
    """The ``share`` folder of the installed example-robot-data package (its URDFs and meshes)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise ModelFileError("example-robot-data is not installed") from exc
    return Path(str(dist.locate_file("cmeel.prefix/share")))


def mesh_package_dirs(extra: list[str | Path] | None = None) -> list[str]:
    """Where ``package://`` mesh paths of a URDF are looked up: ``extra`` first, then example-robot-data's share
    folder (its URDFs name their meshes ``package://example-robot-data/...``)."""
    dirs = [str(d) for d in (extra or [])]
    try:
        dirs.append(str(example_robot_data_dir()))
    except ModelFileError:
        pass
    return dirs


PACKAGE_PREFIX = "package://"


def resolve_package_path(text: str) -> Path | None:
    """The file a ``package://`` path names, or ``None`` for any other path: ``package://uvms_wbc/models/<file>``
    is a shipped model file (:func:`model_dir`), ``package://example-robot-data/<path>`` one of
    example-robot-data's (as its URDFs name their meshes)."""
    if not text.startswith(PACKAGE_PREFIX):
        return None
    package, _, rest = text[len(PACKAGE_PREFIX):].partition("/")
    if package == "uvms_wbc" and rest.startswith("models/"):
        return model_dir() / rest[len("models/"):]
    if package == "example-robot-data":
        return example_robot_data_dir() / package / rest
    raise ModelFileError(f"{text}: unknown package '{package}' (known: package://uvms_wbc/models/..., "
                         "package://example-robot-data/...)")


_MODELS: dict[str, pin.Model] = {}
_GEOMETRIES: dict[tuple[str, tuple[str, ...], str], pin.GeometryModel] = {}
CACHE_SIZE = 16
"""Parsed URDFs kept per process (the oldest is dropped beyond this)."""


def _key(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _keep(cache: dict, key: object, value: object) -> None:
    if len(cache) >= CACHE_SIZE:
        cache.pop(next(iter(cache)))
    cache[key] = value


def parsed_model(text: str) -> pin.Model:
    """A copy of the free-flyer Pinocchio model of the URDF ``text`` (parsed once per process). Raises
    Pinocchio's RuntimeError / ValueError for a text it cannot parse (nothing is cached then)."""
    key = _key(text)
    model = _MODELS.get(key)
    if model is None:
        model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
        _keep(_MODELS, key, model)
    return pin.Model(model)


def parsed_geometry(text: str, kind: pin.GeometryType, package_dirs: list[str]) -> pin.GeometryModel:
    """A copy of the ``kind`` (COLLISION or VISUAL) geometry of the URDF ``text`` on its model, meshes found
    in ``package_dirs`` (built once per process and mesh folders)."""
    key = (_key(text), tuple(str(d) for d in package_dirs), str(kind))
    geometry = _GEOMETRIES.get(key)
    if geometry is None:
        model = parsed_model(text)
        geometry = pin.buildGeomFromUrdfString(model, text, kind, package_dirs=list(package_dirs))
        _keep(_GEOMETRIES, key, geometry)
    return geometry.copy()


def load_uvms(urdf: str | Path | None = None, params: str | Path | UVMSParameters | None = None, *,
              package_dirs: list[str | Path] | None = None) -> UVMS:
    """Load a UVMS. With no arguments: the paper's vehicle and arm (``models/uvms.urdf`` and ``uvms.toml``).

    ``urdf``: path of a URDF whose root link is the vehicle. ``params``: a parameter file path or a
    :class:`UVMSParameters`; when ``urdf`` is given without ``params``, the defaults apply.
    ``package_dirs``: where ``package://`` mesh paths resolve (example-robot-data's share folder is added).
    """
    if urdf is None:
        urdf = model_dir() / DEFAULT_URDF
        if params is None:
            params = model_dir() / DEFAULT_PARAMETERS
    urdf = Path(urdf)
    if not is_file(urdf, "URDF"):
        raise ModelFileError(f"URDF not found: {urdf}")
    if params is None:
        params = UVMSParameters()
    elif not isinstance(params, UVMSParameters):
        params = load_parameters(params)
    text = urdf.read_text()
    check_joint_limits(text, urdf)
    check_root(text, urdf)
    try:
        model = parsed_model(text)
    except (RuntimeError, ValueError) as exc:
        raise ModelFileError(f"{urdf}: not a valid URDF: {exc}") from exc
    if model.nv <= 6:
        raise ModelFileError(f"{urdf}: the model has no arm joints (nv = {model.nv})")
    vehicle = params.vehicle
    if vehicle is not None and vehicle.mass is not None:   # the vehicle body: every link fixed to the root
        model.inertias[1] = pin.Inertia(vehicle.mass, vehicle.center_of_mass, np.diag(vehicle.inertia))
    g = params.gravity if params.world_frame == "NED" else -params.gravity
    model.gravity = pin.Motion(np.array([0.0, 0.0, g]), np.zeros(3))

    dirs = mesh_package_dirs(package_dirs)
    try:
        collision = parsed_geometry(text, pin.GeometryType.COLLISION, dirs)
        visual = parsed_geometry(text, pin.GeometryType.VISUAL, dirs)
    except (RuntimeError, ValueError, OSError) as exc:
        raise ModelFileError(f"{urdf}: geometry could not be loaded: {exc}") from exc
    elements = build_elements(model, collision, params)
    if isinstance(params.thrusters, ThrusterFrames):
        params = replace(params, thrusters=layout_from_frames(model, params.thrusters))
    robot = UVMS(model, visual, elements, params, text)
    check_moving_inertia(robot, urdf)
    return robot


def check_moving_inertia(robot: UVMS, urdf: Path) -> None:
    """Raise :class:`MasslessBodyError` naming a joint whose motion moves no inertia (rigid or added) at the
    neutral configuration: its row of the mass matrix is zero, so no dynamics can be solved."""
    M = robot.mass_matrix(robot.neutral())
    scale = float(np.abs(np.diag(M)).max())
    m = robot.model
    for j in range(2, m.njoints):
        for iv in range(m.joints[j].idx_v, m.joints[j].idx_v + m.joints[j].nv):
            if M[iv, iv] <= 1e-12 * scale:
                subtree = subtree_of(m, j)
                links = [f.name for f in m.frames if f.type == pin.FrameType.BODY and f.parentJoint in subtree]
                raise MasslessBodyError(
                    f"{urdf}: joint '{m.names[j]}' moves no mass or inertia (links moving with it: "
                    f"{', '.join(links)}): give its child link an <inertial> with mass and inertia")


def build_elements(model: pin.Model, collision: pin.GeometryModel, params: UVMSParameters) -> hydro.HydroElements:
    """One hydrodynamic element per collision geometry (the root body's replaced by ``[vehicle]``)."""
    rho, coeffs = params.water_density, params.links
    cylinders: list[tuple[str, int, hydro.Cylinder | None]] = []
    links: list[str] = []                  # the link of each cylinder (for the [links.<link>] overrides)
    for go in collision.geometryObjects:
        j = int(go.parentJoint)
        if j == 1 and params.vehicle is not None:
            continue
        cylinders.append((go.name, j, _equivalent_cylinder(go)))
        links.append(model.frames[int(go.parentFrame)].name)
    # split each body's mass over its elements by volume (for the axial added mass)
    volumes: dict[int, float] = {}
    for _, j, cyl in cylinders:
        volumes[j] = volumes.get(j, 0.0) + np.pi * cyl.radius**2 * cyl.length
    names, joints, placements, added, lin, quad, vol, cob = [], [], [], [], [], [], [], []
    if params.vehicle is not None:
        a, dl, dq, v, rb = hydro.vehicle_coefficients(params.vehicle, rho, params.gravity)
        names.append("vehicle")
        joints.append(1)
        placements.append(pin.SE3.Identity())
        added.append(a), lin.append(dl), quad.append(dq), vol.append(v), cob.append(rb)
    for name, j, cyl in cylinders:
        v = np.pi * cyl.radius**2 * cyl.length
        share = v / volumes[j] if volumes[j] > 0 else 0.0
        body = hydro.Cylinder(cyl.placement, cyl.radius, cyl.length, model.inertias[j].mass * share)
        a, dl, dq, v = hydro.cylinder_coefficients(body, rho, coeffs)
        names.append(name)
        joints.append(j)
        placements.append(cyl.placement)
        added.append(a), lin.append(dl), quad.append(dq), vol.append(v), cob.append(np.zeros(3))
    first = len(names) - len(cylinders)         # the index of the first cylinder's element
    for link, o in coeffs.overrides:
        mine = [first + i for i, name in enumerate(links) if name == link]
        j, frame = _override_frame(model, params, link)
        element = apply_link_override(o, frame, [placements[e] for e in mine], [vol[e] for e in mine],
                                      [cob[e] for e in mine], link)
        for e in mine:                      # what the table gives replaces the cylinders' estimate of it
            if o.volume is not None or o.center_of_buoyancy is not None:
                vol[e] = 0.0
            for key, arrays, zero in (("added_mass", added, np.zeros((6, 6))), ("damping", lin, np.zeros(6)),
                                      ("quadratic_damping", quad, np.zeros(6))):
                if getattr(o, key) is not None:
                    arrays[e] = zero
        names.append(f"{link} [links.{link}]")
        joints.append(j)
        placements.append(frame)
        added.append(element[0]), lin.append(element[1]), quad.append(element[2]), vol.append(element[3])
        cob.append(element[4])
    if not names:
        raise ParameterError("the model has no collision geometry and no [vehicle] data: no hydrodynamics")
    return hydro.HydroElements(
        names=names, joint=np.array(joints, dtype=int), placement=placements,
        added_mass=np.array(added), linear_damping=np.array(lin), quadratic_damping=np.array(quad),
        volume=np.array(vol, dtype=float), center_of_buoyancy=np.array(cob, dtype=float),
    )


def _override_frame(model: pin.Model, params: UVMSParameters, link: str) -> tuple[int, pin.SE3]:
    """The joint a ``[links.<link>]`` table's link moves with and the link frame in that joint's frame."""
    bodies = [f for f in model.frames if f.type == pin.FrameType.BODY]
    frame = next((f for f in bodies if f.name == link), None)
    if frame is None:
        raise ParameterError(f"[links.{link}]: no link '{link}' in the URDF (links: "
                             f"{', '.join(f.name for f in bodies)})")
    j = int(frame.parentJoint)
    if j == 1 and params.vehicle is not None:
        raise ParameterError(f"[links.{link}]: '{link}' is part of the vehicle body, whose hydrodynamics [vehicle] "
                             "gives: set them there")
    return j, frame.placement


def apply_link_override(o, frame: pin.SE3, placements: list[pin.SE3], volumes: list[float],
                        centres: list[np.ndarray], link: str):
    """The element of a ``[links.<link>]`` table at the link frame: ``(M_A, D_l, D_q, V, r_b)``. A quantity the
    table does not give is zero here (the link's cylinders keep their estimate of it); with a volume or a centre
    of buoyancy given, the element carries the link's buoyancy: the table's volume (else the cylinders' total) at
    its centre (else the cylinders' volume-weighted centre, in the link frame)."""
    added = np.diag(o.added_mass) if o.added_mass is not None else np.zeros((6, 6))
    lin = o.damping.copy() if o.damping is not None else np.zeros(6)
    quad = o.quadratic_damping.copy() if o.quadratic_damping is not None else np.zeros(6)
    volume, centre = 0.0, np.zeros(3)
    if o.volume is not None or o.center_of_buoyancy is not None:
        estimate = float(sum(volumes))
        volume = float(o.volume) if o.volume is not None else estimate
        if o.center_of_buoyancy is not None:
            centre = np.asarray(o.center_of_buoyancy, float).copy()
        elif estimate > 0.0:
            in_joint = sum(v * p.act(c) for v, p, c in zip(volumes, placements, centres, strict=True)) / estimate
            centre = frame.actInv(in_joint)
        if o.volume is None and estimate <= 0.0:
            raise ParameterError(f"[links.{link}].center_of_buoyancy: the link has no collision geometry to "
                                 "estimate its volume from: give `volume` too")
    return added, lin, quad, volume, centre


def subtree_of(model: pin.Model, joint: int) -> set[int]:
    """The joint indices of ``joint`` and every joint after it in the kinematic tree."""
    out = {joint}
    for c in range(joint + 1, model.njoints):
        if model.parents[c] in out:
            out.add(c)
    return out


def _equivalent_cylinder(go: pin.GeometryObject) -> hydro.Cylinder:
    """The cylinder standing for one collision geometry, its frame's x axis along the cylinder axis."""
    geom = go.geometry
    kind = type(geom).__name__
    if kind == "Cylinder":
        R = hydro.axis_to_x(np.array([0.0, 0.0, 1.0]))
        local = pin.SE3(R, np.zeros(3))
        return hydro.Cylinder(go.placement * local, float(geom.radius), 2.0 * float(geom.halfLength), 0.0)
    if kind == "Box":
        half = np.asarray(geom.halfSide, float)
        centre, axis, r, length = hydro.box_to_cylinder(-half, half)
    elif kind == "Sphere":
        rad = float(geom.radius)
        centre, axis, r, length = hydro.box_to_cylinder(np.full(3, -rad), np.full(3, rad))
    else:
        try:
            geom.computeLocalAABB()
            box = geom.aabb_local
            centre, axis, r, length = hydro.box_to_cylinder(np.asarray(box.min_), np.asarray(box.max_))
        except (AttributeError, RuntimeError) as exc:
            raise ModelFileError(f"geometry '{go.name}' ({kind}) has no usable bounding box") from exc
    local = pin.SE3(hydro.axis_to_x(axis), centre)
    return hydro.Cylinder(go.placement * local, r, length, 0.0)


def urdf_from_parameters(params: UVMSParameters, name: str = "uvms") -> str:
    """The URDF text of a parameter file's vehicle and arm (how ``models/uvms.urdf`` is made)."""
    if params.vehicle is None or params.arm is None:
        raise ParameterError("building a URDF needs both [vehicle] and [arm] sections")
    v = params.vehicle
    if v.mass is None or v.size is None:
        raise ParameterError("building a URDF needs [vehicle] mass, inertia and size")
    return build_uvms_urdf(name, v.mass, tuple(v.inertia), tuple(v.size), params.arm)
