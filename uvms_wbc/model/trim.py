"""How far a UVMS is from trim, and which wrenches its thrusters cannot produce.

At rest and level (roll = pitch = 0), with the arm in a given posture:

- net buoyancy: total buoyancy minus total weight [N] (positive floats up);
- restoring moment at level: the moment gravity and buoyancy apply about B's x and y axes [N m], i.e.
  minus the roll and pitch components of the generalized restoring forces ``g(q)`` (what the thrusters, or
  the tilt, must balance);
- restoring stiffness: ``d g_roll / d roll`` and ``d g_pitch / d pitch`` [N m/rad] at level, by central
  finite differences (``W BG`` for a vehicle alone; <= 0 means the centre of buoyancy is not above the centre
  of gravity: no restoring moment holds the attitude);
- equilibrium tilt: moment over stiffness [rad], where an unactuated vehicle settles (small-angle estimate).

Thresholds (our choice) of "far from trim": net buoyancy beyond 2 % of the weight (a ballasted ROV is
trimmed to about 1 %); on an axis the thrusters mostly cannot reach (actuated fraction < 0.5, see
:func:`unactuated_axes`) an equilibrium tilt beyond 5 deg; on an actuated axis a moment at level beyond half
the thrusters' capability about it (half their authority spent holding the attitude).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from uvms_wbc.model.robot import UVMS

NET_BUOYANCY_FRACTION = 0.02     # |net buoyancy| / weight beyond which a model is far from trim
TILT_LIMIT = np.deg2rad(5.0)     # [rad] equilibrium roll or pitch beyond which a model is far from trim
AXES = ("surge (x)", "sway (y)", "heave (z)", "roll (about x)", "pitch (about y)", "yaw (about z)")
_STEP = 1e-4                     # [rad] finite-difference step of the stiffness


@dataclass(frozen=True)
class TrimReport:
    """The trim of one model in one arm posture (level vehicle at rest)."""

    weight: float                    # [N]
    net_buoyancy: float              # [N]
    moment_at_level: np.ndarray      # (2,) [N m] about B's x and y: -g(q)[3:5]
    stiffness: np.ndarray            # (2,) [N m/rad]
    warnings: tuple[str, ...]

    @property
    def equilibrium_tilt(self) -> np.ndarray:
        """(2,) [rad] roll and pitch where the restoring moment cancels the moment at level (NaN if unstable)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.stiffness > 0.0, self.moment_at_level / self.stiffness, np.nan)


ACTUATED_FRACTION = 0.5          # an axis whose actuated fraction is below this counts as unactuated
CAPABILITY_FRACTION = 0.5        # moment at level / thrusters' capability beyond which it is far from trim


def trim_report(robot: UVMS, joints: np.ndarray | None = None) -> TrimReport:
    """The trim of ``robot`` level at rest with the arm at ``joints`` [rad] (default: all zero)."""
    q = robot.configuration(joints=joints)
    g = robot.restoring_forces(q)
    stiffness = np.empty(2)
    for k, axis in enumerate((3, 4)):
        step = np.zeros(robot.nv)
        step[axis] = _STEP
        up = robot.restoring_forces(robot.integrate(q, step, 1.0))[axis]
        down = robot.restoring_forces(robot.integrate(q, -step, 1.0))[axis]
        stiffness[k] = (up - down) / (2.0 * _STEP)
    weight = sum(inertia.mass for inertia in robot.model.inertias) * float(np.linalg.norm(robot.gravity_I))
    report = TrimReport(weight, robot.net_buoyancy(), -g[3:5], stiffness, ())
    actuated = np.array([frac for _, frac in unactuated_axes(robot)])[3:5] >= ACTUATED_FRACTION
    return replace(report, warnings=_warnings(report, actuated, robot.bounds.effort_upper[3:5]))


def _warnings(r: TrimReport, actuated: np.ndarray, capability: np.ndarray) -> tuple[str, ...]:
    out = []
    if abs(r.net_buoyancy) > NET_BUOYANCY_FRACTION * r.weight:
        out.append(f"net buoyancy {r.net_buoyancy:+.1f} N is {100 * abs(r.net_buoyancy) / r.weight:.1f} % of the "
                   f"weight (> {100 * NET_BUOYANCY_FRACTION:.0f} %): far from neutral, the thrusters must hold it")
    rows = zip(("roll", "pitch"), r.stiffness, r.moment_at_level, r.equilibrium_tilt, actuated, capability,
               strict=True)
    for name, k, m, tilt, held, cap in rows:
        if held:
            if abs(m) > CAPABILITY_FRACTION * cap:
                out.append(f"{name}: restoring moment {m:+.2f} N m at level takes {100 * abs(m) / cap:.0f} % of the "
                           f"thrusters' {cap:.0f} N m (> {100 * CAPABILITY_FRACTION:.0f} %): far from trim")
        elif k <= 0.0:
            out.append(f"{name}: no restoring stiffness ({k:.3g} N m/rad): the centre of buoyancy is not above "
                       "the centre of gravity")
        elif abs(tilt) > TILT_LIMIT:
            out.append(f"{name}: restoring moment {m:+.2f} N m at level tilts the vehicle to about "
                       f"{np.rad2deg(tilt):+.1f} deg (> {np.rad2deg(TILT_LIMIT):.0f} deg): far from trim")
    return tuple(out)


def unactuated_axes(robot: UVMS) -> list[tuple[str, float]]:
    """Each B axis with its actuated fraction ``P_ii`` (1: the thrusters reach it fully, 0: not at all)."""
    if robot.thrusters is None:
        return [(name, 0.0) for name in AXES]
    P = robot.thrusters.actuated_projector()
    return [(name, float(P[i, i])) for i, name in enumerate(AXES)]
