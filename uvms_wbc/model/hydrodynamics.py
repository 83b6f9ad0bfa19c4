"""Hydrodynamics of the vehicle and of every link, layered on a Pinocchio rigid-body model.

Each body carries one or more *hydrodynamic elements*: a frame rigidly attached to a joint (origin at the
element's centre, for a cylinder its x axis along the cylinder's axis) with, in that frame,

- a 6x6 added-mass matrix ``M_A`` (about the element's origin),
- linear damping ``D_l`` and quadratic damping ``D_q`` (diagonal: wrench ``-(D_l + D_q |nu|) nu``),
- a displaced volume ``V`` whose buoyancy ``-rho V g`` (in I) acts at the centre of buoyancy ``r_b``.

With ``J_e`` the element's body Jacobian (LOCAL), ``nu_e = J_e zeta`` its twist and ``a0_e`` its spatial
acceleration at ``zeta_dot = 0``, the generalized terms added to Pinocchio's rigid-body ones are::

    M   += sum_e J_e^T M_A,e J_e
    n   += sum_e J_e^T ( M_A,e a0_e + nu_e x* (M_A,e nu_e)      # added-mass Coriolis (Kirchhoff)
                         + D_l,e nu_e + D_q,e |nu_e| nu_e        # damping
                         - w_b,e )                               # buoyancy wrench

where ``x*`` is the spatial cross product for forces. Those sums are the compiled dynamics'
(:class:`uvms_wbc._sim.Dynamics`, which :meth:`uvms_wbc.model.robot.UVMS.dynamics` calls); this module holds
what they are built from: the element data, the published and cylinder coefficients, and the displaced-water
model whose gravity, negated, is the buoyancy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from uvms_wbc.model.parameters import LinkCoefficients, VehicleParameters


@dataclass
class HydroElements:
    """Stacked element data; ``ne`` elements, all arrays indexed by element first."""

    names: list[str]
    joint: np.ndarray            # (ne,) Pinocchio joint index each element is attached to
    placement: list[pin.SE3]     # joint frame -> element frame
    added_mass: np.ndarray       # (ne, 6, 6)
    linear_damping: np.ndarray   # (ne, 6)
    quadratic_damping: np.ndarray  # (ne, 6)
    volume: np.ndarray           # (ne,) [m^3]
    center_of_buoyancy: np.ndarray  # (ne, 3) [m] in the element frame

    @property
    def count(self) -> int:
        """The number of hydrodynamic elements."""
        return len(self.names)

    def action_stack(self) -> np.ndarray:
        """(ne, 6, 6) action matrices mapping a joint-frame twist to the element frame."""
        return np.array([p.inverse().action for p in self.placement]).reshape(-1, 6, 6)


@dataclass(frozen=True)
class Cylinder:
    """A solid cylinder: centre and axis in its joint frame, radius and length [m], mass [kg]."""

    placement: pin.SE3   # joint frame -> cylinder frame (x axis along the cylinder)
    radius: float
    length: float
    mass: float


def cylinder_coefficients(cyl: Cylinder, rho: float, coeffs: LinkCoefficients):
    """SIMURV's cylinder model, in the cylinder frame (x along the axis).

    Returns ``(M_A (6,6), D_l (6,), D_q (6,), V)``:
    transverse added mass ``rho pi r^2 L``, axial ``ratio * m``; transverse added inertia
    ``rho pi r^2 L^3 / 12``, none about the axis; skin friction ``c_s 2 pi r L`` on the translations;
    quadratic drag ``rho C_d / 2`` times the end area ``pi r^2`` along the axis, the side area ``2 r L``
    across it, and ``2 r L^4 / 32`` (cross-flow drag integrated along the length) about a transverse axis.
    """
    r, length = cyl.radius, cyl.length
    volume = np.pi * r**2 * length
    m_disp = rho * volume
    added = np.diag([coeffs.axial_added_mass_ratio * cyl.mass, m_disp, m_disp,
                     0.0, m_disp * length**2 / 12.0, m_disp * length**2 / 12.0])
    skin = coeffs.skin_friction * 2.0 * np.pi * r * length
    lin = np.array([skin, skin, skin, 0.0, 0.0, 0.0])
    half = 0.5 * rho * coeffs.drag_coefficient
    side = 2.0 * r * length
    rot = 2.0 * r * length**4 / 32.0
    quad = half * np.array([np.pi * r**2, side, side, 0.0, rot, rot])
    return added, lin, quad, volume


def vehicle_coefficients(vehicle: VehicleParameters, rho: float, g: float):
    """The published vehicle data as an element at B's origin: ``(M_A, D_l, D_q, V, r_b)``."""
    return (np.diag(vehicle.added_mass), vehicle.linear_damping.copy(), vehicle.quadratic_damping.copy(),
            vehicle.buoyancy / (rho * g), vehicle.center_of_buoyancy.copy())


def axis_to_x(axis: np.ndarray) -> np.ndarray:
    """A rotation whose x column is the unit vector ``axis`` (deterministic completion)."""
    x = axis / np.linalg.norm(axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def box_to_cylinder(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The cylinder that fills a box: centre, axis (the longest side), radius (half the mean of the two
    other sides) and length (the longest side). Used for boxes and for a mesh's bounding box."""
    size = np.asarray(upper, float) - np.asarray(lower, float)
    centre = 0.5 * (np.asarray(upper, float) + np.asarray(lower, float))
    k = int(np.argmax(size))
    axis = np.eye(3)[k]
    others = np.delete(size, k)
    return centre, axis, 0.25 * float(others.sum()), float(size[k])


def displaced_water_model(model: pin.Model, elements: HydroElements, rho: float) -> pin.Model:
    """A copy of ``model`` whose bodies are the displaced water: mass ``rho V`` at the centre of buoyancy.

    Buoyancy is minus gravity acting on the displaced water, so Pinocchio's generalized gravity and
    potential energy of this model, negated, are the buoyancy's generalized force and potential.
    """
    water = model.copy()
    for j in range(model.njoints):
        water.inertias[j] = pin.Inertia.Zero()
    for j in sorted(set(int(x) for x in elements.joint)):
        idx = np.flatnonzero(elements.joint == j)
        vol = elements.volume[idx]
        if vol.sum() <= 0.0:
            continue
        centres = np.array([elements.placement[e].act(elements.center_of_buoyancy[e]) for e in idx])
        lever = (vol[:, None] * centres).sum(axis=0) / vol.sum()
        water.inertias[j] = pin.Inertia(rho * float(vol.sum()), lever, np.zeros((3, 3)))
    return water
