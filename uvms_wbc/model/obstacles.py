"""Obstacles in the world and the robot's own collision geometry, for distance queries (coal, through Pinocchio).

An :class:`Obstacle` is a fixed solid in I: a sphere (centre, radius), a box (centre, attitude, edge lengths) or
a plane (the half-space behind it: ``normal . p <= offset``, the water on the side the normal points to, e.g. the
sea floor). :func:`collision_model` reads the robot's ``<collision>`` elements from its URDF into a Pinocchio
``GeometryModel``; a triangle mesh is taken as its convex hull, so that every distance, a penetration included,
is a signed one (GJK/EPA). A link with no ``<collision>`` element has no geometry and is in no pair.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model.loader import mesh_package_dirs
from uvms_wbc.validation import as_vector

#: the shapes an obstacle may take
SHAPES = ("sphere", "box", "plane")


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A fixed solid in I named ``name``. ``shape`` is one of :data:`SHAPES`; a sphere has ``radius`` [m] and a
    box ``size`` (3,) [m] (edge lengths along its own axes, as a URDF box), both placed at ``position`` (3,) [m]
    in I with attitude ``rotation`` (3, 3) (the obstacle's axes in I); a plane has a unit ``normal`` (3,) in I
    and ``offset`` [m]: the solid is ``normal . p <= offset``. Build one with :meth:`sphere`, :meth:`box` or
    :meth:`plane`."""

    name: str
    shape: str
    position: np.ndarray
    rotation: np.ndarray
    radius: float | None = None
    size: np.ndarray | None = None
    normal: np.ndarray | None = None
    offset: float | None = None

    @classmethod
    def sphere(cls, name: str, position, radius: float) -> Obstacle:
        """A sphere of ``radius`` [m] > 0 centred at ``position`` (3,) [m] in I."""
        radius = _positive(radius, f"obstacle {name!r} radius")
        return cls(
            name,
            "sphere",
            _frozen(as_vector(position, 3, f"obstacle {name!r} position")),
            _frozen(np.eye(3)),
            radius=radius,
        )

    @classmethod
    def box(cls, name: str, position, size, rotation=None) -> Obstacle:
        """A box of edge lengths ``size`` (3,) [m] > 0, centred at ``position`` (3,) [m] in I, its axes the
        columns of ``rotation`` (3, 3) in I (default: I's own)."""
        size = as_vector(size, 3, f"obstacle {name!r} size")
        if not np.all(size > 0.0):
            raise ParameterError(f"obstacle {name!r}: the box's edge lengths must be > 0, got {size.tolist()}")
        R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
        if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) <= 0.0:
            raise ParameterError(f"obstacle {name!r}: the rotation must be a 3 x 3 rotation matrix")
        return cls(
            name, "box", _frozen(as_vector(position, 3, f"obstacle {name!r} position")), _frozen(R), size=_frozen(size)
        )

    @classmethod
    def plane(cls, name: str, normal, offset: float) -> Obstacle:
        """The half-space ``n . p <= offset`` [m] in I, ``n`` the unit vector along ``normal`` (3,), which points
        out of the solid."""
        n = as_vector(normal, 3, f"obstacle {name!r} normal")
        length = float(np.linalg.norm(n))
        if not length > 1e-9:
            raise ParameterError(f"obstacle {name!r}: the plane's normal must not be zero, got {n.tolist()}")
        offset = float(offset)
        if not np.isfinite(offset):
            raise ParameterError(f"obstacle {name!r}: the plane's offset must be finite, got {offset}")
        return cls(name, "plane", _frozen(np.zeros(3)), _frozen(np.eye(3)), normal=_frozen(n / length), offset=offset)

    def geometry(self) -> coal.CollisionGeometry:
        """The coal shape in the obstacle's own frame (:meth:`placement`)."""
        if self.shape == "sphere":
            return coal.Sphere(self.radius)
        if self.shape == "box":
            return coal.Box(*self.size)
        return coal.Halfspace(self.normal.copy(), self.offset)

    def placement(self) -> pin.SE3:
        """The obstacle's frame in I (identity for a plane, whose normal and offset are in I)."""
        return pin.SE3(self.rotation.copy(), self.position.copy())

    def geometry_object(self) -> pin.GeometryObject:
        """The obstacle as a Pinocchio geometry object fixed to the world (joint 0, frame 0)."""
        go = pin.GeometryObject(f"obstacle:{self.name}", 0, self.placement(), self.geometry())
        go.parentFrame = 0
        return go


def collision_model(robot) -> pin.GeometryModel:
    """The robot's collision geometry (its URDF's ``<collision>`` elements) as a new Pinocchio ``GeometryModel``
    on ``robot.model``, with no collision pairs; meshes replaced by their convex hulls."""
    gm = pin.buildGeomFromUrdfString(
        robot.model, robot.urdf_text, pin.GeometryType.COLLISION, package_dirs=mesh_package_dirs()
    )
    for go in gm.geometryObjects:
        geom = go.geometry
        if isinstance(geom, coal.BVHModelBase):
            geom.buildConvexRepresentation(False)
            go.geometry = geom.convex
    return gm


def _positive(x: float, what: str) -> float:
    value = float(x)
    if not (np.isfinite(value) and value > 0.0):
        raise ParameterError(f"{what}: must be a finite number > 0, got {x}")
    return value


def _frozen(x: np.ndarray) -> np.ndarray:
    out = np.array(x, dtype=float)
    out.setflags(write=False)
    return out
