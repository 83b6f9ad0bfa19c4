"""Bounds on pose, velocity and effort: the paper's (6)-(8), in the coordinates the tasks use.

- pose ``eta = [x, y, z, roll, pitch, yaw, q_1..q_n]`` (position in I [m], ZYX Euler angles [rad], joint
  angles [rad]);
- velocity ``zeta = [v_1 (B) [m/s], v_2 (B) [rad/s], qdot [rad/s]]``;
- effort ``tau = [tau_v (B) [N, N m], tau_q [N m]]``; the vehicle part is what the thrusters can deliver
  along each B axis alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_wbc.exceptions import ShapeError


@dataclass(frozen=True)
class Bounds:
    """Lower and upper bounds, each of size ``6 + n``."""

    pose_lower: np.ndarray
    pose_upper: np.ndarray
    velocity_lower: np.ndarray
    velocity_upper: np.ndarray
    effort_lower: np.ndarray
    effort_upper: np.ndarray

    def __post_init__(self):
        for name in ("pose", "velocity", "effort"):
            lo, hi = getattr(self, f"{name}_lower"), getattr(self, f"{name}_upper")
            if lo.shape != hi.shape or lo.ndim != 1:
                raise ShapeError(f"{name} bounds: lower {lo.shape} and upper {hi.shape} differ")
            if np.any(lo > hi):
                raise ShapeError(f"{name} bounds: lower exceeds upper at {np.flatnonzero(lo > hi).tolist()}")

    def violations(self, eta: np.ndarray, zeta: np.ndarray, tau: np.ndarray | None = None) -> list[str]:
        """Names of the bounds that ``eta``, ``zeta`` (and ``tau``) violate, e.g. ``['velocity[7]']``."""
        out = []
        checks = [("pose", eta), ("velocity", zeta)] + ([("effort", tau)] if tau is not None else [])
        for name, x in checks:
            lo, hi = getattr(self, f"{name}_lower"), getattr(self, f"{name}_upper")
            out += [f"{name}[{i}]" for i in np.flatnonzero((x < lo) | (x > hi))]
        return out

    def clip_effort(self, tau: np.ndarray) -> np.ndarray:
        """``tau`` saturated to the effort bounds."""
        return np.clip(tau, self.effort_lower, self.effort_upper)
