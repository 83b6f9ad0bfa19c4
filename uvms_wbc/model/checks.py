"""What ``uvms-wbc info`` shows and checks of a model: the joint limits, the resolved end-effector and tool
frames, the thrusters, a per-body table of mass, volume and buoyancy with where each number came from, and the
warnings of a model that will not behave: a trim posture outside the joint limits, an attitude that is unstable
at level, an equilibrium tilt beyond :data:`TILT_WARNING`, and the trim report's own
(:func:`~uvms_wbc.model.trim.trim_report`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from uvms_wbc.model.robot import UVMS
from uvms_wbc.model.trim import TrimReport

#: [rad] an equilibrium roll or pitch beyond which the model is warned about, whatever its actuation (our
#: choice: 10 deg, where a camera or an arm's reach is visibly off; the trim report warns from 5 deg on an axis the
#: thrusters cannot hold)
TILT_WARNING = np.deg2rad(10.0)


@dataclass(frozen=True)
class BodyRow:
    """One rigid body of the model (a joint and the links fixed to it): mass [kg], displaced volume [m^3],
    buoyancy [N], and where the mass and the volume came from."""

    joint: str
    links: tuple[str, ...]
    mass: float
    mass_source: str
    volume: float
    buoyancy: float
    volume_source: str
    hydro_source: str = ""  # where its added mass and damping come from


def one_dof_joints(robot: UVMS) -> list[str]:
    """The names of the arm's one-DOF joints, in the order of the joint angles."""
    m = robot.model
    return [m.names[j] for j in range(2, m.njoints) if m.joints[j].nv == 1]


def joint_limit_rows(robot: UVMS) -> list[tuple[str, float, float, float, float]]:
    """(name, lower [rad], upper [rad], velocity limit [rad/s], effort limit [N m]) of each joint."""
    b = robot.bounds
    return [
        (
            name,
            float(b.pose_lower[6 + i]),
            float(b.pose_upper[6 + i]),
            float(b.velocity_upper[6 + i]),
            float(b.effort_upper[6 + i]),
        )
        for i, name in enumerate(one_dof_joints(robot))
    ]


def mid_range(robot: UVMS) -> np.ndarray:
    """(n,) [rad] the middle of each joint's range (0 for a joint without finite limits)."""
    b = robot.bounds
    lo, hi = b.pose_lower[6:], b.pose_upper[6:]
    mid = 0.5 * (lo + hi)
    return np.where(np.isfinite(mid), mid, 0.0)


def frame_description(robot: UVMS, frame_id: int | None, q: np.ndarray) -> str:
    """A frame's name, the body it is on and its position in B [m] at ``q`` (``"none"`` without a frame)."""
    if frame_id is None:
        return "none"
    m = robot.model
    f = m.frames[frame_id]
    parent = m.frames[f.parentFrame].name if f.parentFrame < len(m.frames) else "?"
    data = m.createData()
    pin.framesForwardKinematics(m, data, q)
    p = data.oMi[1].actInv(data.oMf[frame_id]).translation
    return (
        f"'{f.name}' (on joint '{m.names[f.parentJoint]}', after '{parent}'), at "
        f"[{', '.join(f'{x:+.3f}' for x in p)}] m in B"
    )


def body_rows(robot: UVMS) -> list[BodyRow]:
    """Every body's mass, volume and buoyancy, with their sources."""
    m, hydro, params = robot.model, robot.hydro, robot.params
    g = float(np.linalg.norm(robot.gravity_I))
    rho = params.water_density
    vehicle = params.vehicle
    rows = []
    for j in range(1, m.njoints):
        links = tuple(f.name for f in m.frames if f.type == pin.FrameType.BODY and f.parentJoint == j)
        mine = [k for k in range(len(hydro.names)) if int(hydro.joint[k]) == j]
        volume = float(sum(hydro.volume[k] for k in mine))
        tables = [(link, params.links.override(link)) for link in links if params.links.override(link)]
        if j == 1 and vehicle is not None:
            volume_source, hydro_source = "[vehicle] buoyancy", "[vehicle]"
            mass_source = "[vehicle] mass" if vehicle.mass is not None else "URDF <inertial>"
        else:
            mass_source = "URDF <inertial>"
            cylinders = [k for k in mine if "[links." not in hydro.names[k]]
            estimate = (
                f"collision geometry ({len(cylinders)} cylinder estimate{'s' if len(cylinders) > 1 else ''})"
                if cylinders
                else "none (no collision geometry)"
            )
            given = {
                key: [f"[links.{link}]" for link, o in tables if getattr(o, key) is not None]
                for key in ("volume", "center_of_buoyancy", "added_mass", "damping", "quadratic_damping")
            }
            volume_source = (f"{', '.join(given['volume'])} volume" if given["volume"] else estimate) + (
                f", centre from {', '.join(given['center_of_buoyancy'])}" if given["center_of_buoyancy"] else ""
            )
            parts = [
                f"{key.replace('_', ' ')} {', '.join(v)}"
                for key, v in given.items()
                if v and key in ("added_mass", "damping", "quadratic_damping")
            ]
            hydro_source = (
                "; ".join(parts) + ("; the rest " if parts else "") + ("cylinder estimate" if cylinders else "none")
            )
        rows.append(
            BodyRow(
                m.names[j],
                links,
                float(m.inertias[j].mass),
                mass_source,
                volume,
                rho * volume * g,
                volume_source,
                hydro_source,
            )
        )
    return rows


def model_warnings(robot: UVMS, joints: np.ndarray, trim: TrimReport) -> list[str]:
    """Every warning of the model at the arm posture ``joints`` [rad]: outside a joint's limits, unstable in roll
    or pitch (a negative restoring stiffness), an equilibrium tilt beyond :data:`TILT_WARNING`, and the trim
    report's warnings (net buoyancy beyond 2 % of the weight, a tilt the thrusters cannot hold, ...)."""
    out = []
    for (name, lo, hi, _, _), x in zip(joint_limit_rows(robot), joints, strict=True):
        if not lo <= x <= hi:
            out.append(f"trim posture: joint '{name}' at {x:+.3f} rad is outside its limits [{lo:+.3f}, {hi:+.3f}] rad")
    covered = set()  # the axes warned here: the trim report's tilt or stiffness line for them would repeat it
    for name, k, tilt in zip(("roll", "pitch"), trim.stiffness, trim.equilibrium_tilt, strict=True):
        if k < 0.0:
            out.append(
                f"{name}: UNSTABLE at level: restoring stiffness {k:.3g} N m/rad < 0 (the centre of "
                "buoyancy is below the centre of gravity): the vehicle turns over unless the thrusters "
                "hold it"
            )
            covered.add(name)
        elif np.isfinite(tilt) and abs(tilt) > TILT_WARNING:
            at = (
                f"{np.rad2deg(tilt):+.1f} deg"
                if abs(tilt) <= np.pi / 2
                else "beyond 90 deg (the moment at level outweighs the restoring stiffness)"
            )
            out.append(
                f"{name}: equilibrium tilt {at} (> {np.rad2deg(TILT_WARNING):.0f} deg): where the restoring "
                "moment balances the moment at level"
            )
            covered.add(name)
    for w in trim.warnings:
        axis = w.split(":", 1)[0]
        if not (axis in covered and ("no restoring stiffness" in w or "tilts the vehicle" in w)):
            out.append(w)
    return out
