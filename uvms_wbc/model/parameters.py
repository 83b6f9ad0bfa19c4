"""The UVMS parameter file (TOML) as typed, validated dataclasses.

Only ``[environment]`` is required. ``[vehicle]`` replaces the geometry-based hydrodynamic estimate of the
root body with published numbers (its ``mass`` and ``inertia`` are optional: given, they replace the URDF's
inertial data of the vehicle body; absent, the URDF's stand); ``[arm]`` holds the DH table our URDF is generated
from and the joint friction; ``[links]`` the cylinder-model coefficients; ``[thrusters]`` either lists
positions and directions in B or names URDF frames whose axis the thrust acts along; ``[bounds]`` what its
name says; ``[frames]`` the names of the end-effector and tool frames. See ``models/uvms.toml`` for every
key and ``models/falcon_bravo7.toml`` for thrusters read from URDF frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from uvms_wbc.config_reader import Section, read_toml
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model.urdf_builder import ArmGeometry


@dataclass(frozen=True)
class VehicleParameters:
    """Published rigid-body and hydrodynamic data of the vehicle, in B (the URDF root link's frame).

    The vehicle body is the root link with every link fixed to it (as Pinocchio merges them). When ``mass``
    is given, ``mass``, ``inertia`` (principal, along B's axes, about the centre of mass) and
    ``center_of_mass`` replace the URDF's inertial data of that body (``None``: the URDF's stand). The added
    mass and damping act at B's origin; buoyancy at ``center_of_buoyancy``; together they replace the
    geometry estimate of every collision body of the vehicle body. ``size`` is the hull box of a generated
    URDF (geometry only).
    """

    added_mass: np.ndarray            # (6,) diagonal [kg x3, kg m^2 x3]
    linear_damping: np.ndarray        # (6,) [N s/m x3, N m s x3]
    quadratic_damping: np.ndarray     # (6,) [N s^2/m^2 x3, N m s^2 x3]
    center_of_buoyancy: np.ndarray    # (3,) [m] in B
    buoyancy: float                   # [N]
    mass: float | None = None         # [kg]
    inertia: np.ndarray | None = None  # (3,) [kg m^2] principal, about the CoM
    center_of_mass: np.ndarray = field(default_factory=lambda: np.zeros(3))   # (3,) [m] in B
    size: np.ndarray | None = None    # (3,) [m] hull box, geometry only


@dataclass(frozen=True)
class LinkHydrostatics:
    """``[links.<link>]``: one URDF link's own numbers, each replacing the geometry estimate of that quantity for
    the link (``None``: the estimate stands). In the link's frame: ``volume`` [m^3] displaced,
    ``center_of_buoyancy`` (3,) [m]; diagonal ``added_mass`` (6,) [kg x3, kg m^2 x3], linear ``damping`` (6,)
    [N s/m x3, N m s x3] and ``quadratic_damping`` (6,) [N s^2/m^2 x3, N m s^2 x3] at the link frame's origin."""

    volume: float | None = None
    center_of_buoyancy: np.ndarray | None = None
    added_mass: np.ndarray | None = None
    damping: np.ndarray | None = None
    quadratic_damping: np.ndarray | None = None

    def given(self) -> tuple[str, ...]:
        """The keys this table gives."""
        return tuple(k for k in ("volume", "center_of_buoyancy", "added_mass", "damping", "quadratic_damping")
                     if getattr(self, k) is not None)


@dataclass(frozen=True)
class LinkCoefficients:
    """Coefficients of the cylinder hydrodynamic model applied to every link (SIMURV's), and the links whose own
    numbers replace it (``overrides``: (link name, :class:`LinkHydrostatics`) pairs, from ``[links.<link>]``)."""

    axial_added_mass_ratio: float = 0.1   # axial added mass / link mass
    skin_friction: float = 0.4            # [N s/m per m^2 of side area]
    drag_coefficient: float = 0.6         # quadratic drag coefficient
    overrides: tuple[tuple[str, LinkHydrostatics], ...] = ()

    def override(self, link: str) -> LinkHydrostatics | None:
        """The ``[links.<link>]`` numbers of ``link`` (``None`` if it has none)."""
        return next((o for name, o in self.overrides if name == link), None)


@dataclass(frozen=True)
class ThrusterLayout:
    """Thruster positions and unit directions in B, with command limits [N]."""

    names: tuple[str, ...]
    positions: np.ndarray     # (k, 3) [m]
    directions: np.ndarray    # (k, 3) unit vectors
    min_thrust: np.ndarray    # (k,) [N]
    max_thrust: np.ndarray    # (k,) [N]
    time_constant: float = 0.0  # [s] first-order lag of the delivered thrust (0: instantaneous)


@dataclass(frozen=True)
class ThrusterFrames:
    """Thrusters named by URDF frames fixed to the vehicle: each pushes along ``axis`` of its frame.

    The loader turns this into a :class:`ThrusterLayout` (positions and directions in B) with the model.
    """

    frames: tuple[str, ...]
    axis: str                 # "x", "y", "z", "-x", "-y" or "-z"
    min_thrust: np.ndarray    # (k,) [N]
    max_thrust: np.ndarray    # (k,) [N]
    time_constant: float = 0.0  # [s]

    @property
    def names(self) -> tuple[str, ...]:
        """The thrusters' names: their URDF frame names."""
        return self.frames


@dataclass(frozen=True)
class VehicleBounds:
    """Vehicle parts of the paper's bounds (6)-(7); the joint parts come from the URDF limits."""

    position_lower: np.ndarray = field(default_factory=lambda: np.full(3, -1e3))   # [m] in I
    position_upper: np.ndarray = field(default_factory=lambda: np.full(3, 1e3))
    attitude_lower: np.ndarray = field(default_factory=lambda: np.array([-np.pi, -np.pi / 2, -np.pi]))
    attitude_upper: np.ndarray = field(default_factory=lambda: np.array([np.pi, np.pi / 2, np.pi]))
    linear_velocity_limit: np.ndarray = field(default_factory=lambda: np.full(3, 2.0))    # [m/s]
    angular_velocity_limit: np.ndarray = field(default_factory=lambda: np.full(3, 1.0))   # [rad/s]


@dataclass(frozen=True)
class UVMSParameters:
    """Everything a parameter file holds. ``source`` is the file it was read from (or ``None``)."""

    water_density: float = 1025.0           # [kg/m^3]
    gravity: float = 9.81                   # [m/s^2]
    world_frame: str = "NED"                # "NED": gravity along +z of I; "ENU": along -z
    vehicle: VehicleParameters | None = None
    arm: ArmGeometry | None = None
    joint_friction: np.ndarray | None = None   # (n,) [N m s]
    links: LinkCoefficients = field(default_factory=LinkCoefficients)
    thrusters: ThrusterLayout | ThrusterFrames | None = None
    bounds: VehicleBounds = field(default_factory=VehicleBounds)
    ee_frame: str = "E"
    tool_frame: str | None = "tool_tip"
    source: Path | None = None


def load_parameters(path: str | Path) -> UVMSParameters:
    """Read and validate a parameter file; errors name the file and key."""
    path = Path(path)
    root = Section(read_toml(path), path.name)
    env = root.section("environment")
    rho = env.number("water_density", positive=True)
    g = env.number("gravity", positive=True)
    world = env.string("frame", default="NED", choices=("NED", "ENU"))
    env.finish()

    vehicle = _vehicle(root.section("vehicle", required=False))
    arm, friction = _arm(root.section("arm", required=False))
    links = _links(root.section("links", required=False))
    thrusters = _thrusters(root.section("thrusters", required=False))
    bounds = _bounds(root.section("bounds", required=False))
    frames = root.section("frames", required=False)
    ee_frame, tool_frame = "E", "tool_tip"
    if frames is not None:
        ee_frame = frames.string("ee", default="E")
        tool_frame = frames.string("tool", default="tool_tip")
        frames.finish()
    root.finish()
    return UVMSParameters(
        water_density=rho, gravity=g, world_frame=world, vehicle=vehicle, arm=arm, joint_friction=friction, links=links,
        thrusters=thrusters, bounds=bounds, ee_frame=ee_frame, tool_frame=tool_frame, source=path,
    )


def _vehicle(s: Section | None) -> VehicleParameters | None:
    if s is None:
        return None
    mass = s.number("mass", positive=True) if s.has("mass") else None
    inertia = s.vector("inertia", 3, nonnegative=True) if s.has("inertia") else None
    com_given = s.has("center_of_mass")
    v = VehicleParameters(
        added_mass=s.vector("added_mass", 6, nonnegative=True),
        linear_damping=s.vector("linear_damping", 6, nonnegative=True),
        quadratic_damping=s.vector("quadratic_damping", 6, nonnegative=True),
        center_of_buoyancy=s.vector("center_of_buoyancy", 3),
        buoyancy=s.number("buoyancy", nonnegative=True),
        mass=mass, inertia=inertia,
        center_of_mass=s.vector("center_of_mass", 3, default=[0.0, 0.0, 0.0]),
        size=s.vector("size", 3, nonnegative=True) if s.has("size") else None,
    )
    s.finish()
    if (mass is None) != (inertia is None):
        raise ParameterError(f"{s.where}: give mass and inertia together (or neither: the URDF's stand)")
    if mass is None and com_given:
        raise ParameterError(f"{s.where}.center_of_mass: only with mass and inertia")
    return v


def _arm(s: Section | None) -> tuple[ArmGeometry | None, np.ndarray | None]:
    if s is None:
        return None, None
    a = s.vector("dh_a")
    n = a.size

    def vec(key: str, **kw) -> tuple[float, ...]:
        return tuple(float(x) for x in s.vector(key, n, **kw))

    arm = ArmGeometry(
        dh_a=tuple(float(x) for x in a), dh_d=vec("dh_d"), dh_alpha=vec("dh_alpha"),
        link_mass=vec("link_mass", nonnegative=True), link_radius=vec("link_radius", nonnegative=True),
        link_length=vec("link_length", nonnegative=True),
        mount_xyz=tuple(float(x) for x in s.vector("mount_xyz", 3)),
        mount_rpy=tuple(float(x) for x in s.vector("mount_rpy", 3)),
        position_lower=vec("position_lower"), position_upper=vec("position_upper"),
        velocity_limit=vec("velocity_limit", nonnegative=True), effort_limit=vec("effort_limit", nonnegative=True),
        tool_length=s.number("tool_length", nonnegative=True),
    )
    if np.any(np.asarray(arm.position_lower) > np.asarray(arm.position_upper)):
        raise ParameterError(f"{s.where}: position_lower exceeds position_upper")
    friction = s.vector("joint_friction", n, nonnegative=True)
    s.finish()
    return arm, friction


def _links(s: Section | None) -> LinkCoefficients:
    if s is None:
        return LinkCoefficients()
    d = LinkCoefficients()
    overrides = tuple((key, _link_hydrostatics(s.section(key))) for key, value in s.data.items()
                      if isinstance(value, dict))
    c = LinkCoefficients(
        axial_added_mass_ratio=s.number("axial_added_mass_ratio", d.axial_added_mass_ratio, nonnegative=True),
        skin_friction=s.number("skin_friction", d.skin_friction, nonnegative=True),
        drag_coefficient=s.number("drag_coefficient", d.drag_coefficient, nonnegative=True),
        overrides=overrides,
    )
    s.finish()
    return c


def _link_hydrostatics(s: Section) -> LinkHydrostatics:
    """One ``[links.<link>]`` table (at least one key)."""
    def vec(key: str, size: int, **kw) -> np.ndarray | None:
        return s.vector(key, size, **kw) if s.has(key) else None

    o = LinkHydrostatics(
        volume=s.number("volume", nonnegative=True) if s.has("volume") else None,
        center_of_buoyancy=vec("center_of_buoyancy", 3),
        added_mass=vec("added_mass", 6, nonnegative=True),
        damping=vec("damping", 6, nonnegative=True),
        quadratic_damping=vec("quadratic_damping", 6, nonnegative=True),
    )
    s.finish()
    if not o.given():
        raise ParameterError(f"{s.where}: give at least one of volume, center_of_buoyancy, added_mass, damping, "
                             "quadratic_damping")
    return o


_AXES = ("x", "y", "z", "-x", "-y", "-z")


def _thrusters(s: Section | None) -> ThrusterLayout | ThrusterFrames | None:
    if s is None:
        return None
    if s.has("frames"):
        if s.has("names") or s.has("positions") or s.has("directions"):
            raise ParameterError(f"{s.where}: give either frames (and axis) or names, positions and directions")
        frames = s.strings("frames")
        k = len(frames)
        if k == 0 or len(set(frames)) != k:
            raise ParameterError(f"{s.where}.frames: needs one or more distinct frame names, got {frames}")
        axis = s.string("axis", default="x", choices=_AXES)
        lo, hi = s.numbers("min_thrust", k), s.numbers("max_thrust", k)
        if np.any(lo > hi):
            raise ParameterError(f"{s.where}: min_thrust exceeds max_thrust")
        lag = s.number("time_constant", default=0.0, nonnegative=True)
        s.finish()
        return ThrusterFrames(tuple(frames), axis, lo, hi, lag)
    names = s.strings("names")
    k = len(names)
    pos = s.matrix("positions", (k, 3))
    dirs = s.matrix("directions", (k, 3))
    norms = np.linalg.norm(dirs, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-6):
        bad = names[int(np.argmax(np.abs(norms - 1.0)))]
        raise ParameterError(f"{s.where}.directions: thruster '{bad}' direction is not a unit vector")
    lo, hi = s.numbers("min_thrust", k), s.numbers("max_thrust", k)
    if np.any(lo > hi):
        raise ParameterError(f"{s.where}: min_thrust exceeds max_thrust")
    lag = s.number("time_constant", default=0.0, nonnegative=True)
    s.finish()
    return ThrusterLayout(tuple(names), pos, dirs, lo, hi, lag)


def _bounds(s: Section | None) -> VehicleBounds:
    if s is None:
        return VehicleBounds()
    b = VehicleBounds(
        position_lower=s.vector("position_lower", 3), position_upper=s.vector("position_upper", 3),
        attitude_lower=s.vector("attitude_lower", 3), attitude_upper=s.vector("attitude_upper", 3),
        linear_velocity_limit=s.vector("linear_velocity_limit", 3, nonnegative=True),
        angular_velocity_limit=s.vector("angular_velocity_limit", 3, nonnegative=True),
    )
    for name in ("position", "attitude"):
        if np.any(getattr(b, f"{name}_lower") > getattr(b, f"{name}_upper")):
            raise ParameterError(f"{s.where}: {name}_lower exceeds {name}_upper")
    s.finish()
    return b
