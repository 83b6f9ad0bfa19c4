"""Weighted IK through Pink's ``solve_ik``, with Pink's own frame tasks standing for the paper's."""

from __future__ import annotations

from typing import Any

import numpy as np


class PinkIK:
    """Pink's ``solve_ik`` on the UVMS's Pinocchio model, with Pink's own tasks standing for the paper's.

    Equivalent tasks (OWBC's weights ``w`` become Pink costs ``sqrt(w)``, our gains ``lambda`` become
    Pink's ``gain = lambda dt`` so that ``J v = -lambda e`` as in our reference law):

    - ``L_q`` (E's orientation, 3 rows): ``FrameTask(ee_frame)`` with orientation cost only;
    - ``L_pn`` + ``L_ps`` (the three image moments, which fix the camera's position relative to the
      target): ``FrameTask(tool_frame)`` with position cost only (3 rows);
    - ``L_pr`` (vehicle roll and pitch, 2 rows): ``FrameTask(root body)`` with orientation cost on roll and
      pitch and none on yaw (its target keeps the current yaw);
    - hard velocity bounds: ``VelocityLimit`` with the same bounds (over the whole tangent space).

    Pink has no inequality task, so ``L_c`` (field of view, 8 two-sided rows) has no counterpart: Pink's QP
    is smaller than OWBC's. ``step(q, tool_target) -> v`` (nv,) body-frame velocity, as our zeta.
    """

    def __init__(self, robot: Any, *, weights: dict[str, float], gains: dict[str, float], ee_quaternion: Any,
                 dt: float = 0.01, solver: str = "daqp") -> None:
        import pink
        import pinocchio as pin
        from pink.limits import VelocityLimit
        from pink.tasks import FrameTask

        self._pin, self._pink = pin, pink
        self.model = robot.model.copy()
        self.data = self.model.createData()
        self.dt, self.solver = float(dt), solver
        names = [f.name for f in self.model.frames if f.parentJoint == 1]
        base = "base_link" if "base_link" in names else names[0]
        self.base_frame = base
        self.ee_task = FrameTask(robot.ee_frame, position_cost=0.0, orientation_cost=np.sqrt(weights["L_q"]),
                                 gain=gains["L_q"] * dt)
        w_pos = np.sqrt(max(weights["L_pn"], weights["L_ps"]))
        self.tool_task = FrameTask(robot.tool_frame, position_cost=w_pos, orientation_cost=0.0,
                                   gain=gains["L_ps"] * dt)
        w_att = np.sqrt(weights["L_pr"])
        self.base_task = FrameTask(base, position_cost=0.0, orientation_cost=[w_att, w_att, 0.0],
                                   gain=gains["L_pr"] * dt)
        w, x, y, z = (float(c) for c in ee_quaternion)
        self._R_ee = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
        self.tasks = [self.ee_task, self.tool_task, self.base_task]
        self.limits = [VelocityLimit(self.model, velocity_limit=np.asarray(robot.bounds.velocity_upper, float))]
        q0 = pin.neutral(self.model)
        self.configuration = pink.Configuration(self.model, self.data, q0, copy_data=False)
        self.failures = 0
        self._last = np.zeros(self.model.nv)

    def step(self, q: np.ndarray, tool_target_I: np.ndarray) -> np.ndarray:
        """Pink's velocity (nv,) at ``q`` toward the tool-tip target [m] in I, E's reference attitude and a
        level vehicle."""
        pin = self._pin
        conf = self.configuration
        conf.update(q)
        self.ee_task.set_target(pin.SE3(self._R_ee, np.zeros(3)))
        self.tool_task.set_target(pin.SE3(np.eye(3), np.asarray(tool_target_I, float)))
        yaw = float(np.arctan2(2.0 * (q[6] * q[5] + q[3] * q[4]), 1.0 - 2.0 * (q[4] ** 2 + q[5] ** 2)))
        c, s = np.cos(yaw), np.sin(yaw)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self.base_task.set_target(pin.SE3(Rz, np.asarray(q[:3], float)))
        try:
            v = self._pink.solve_ik(conf, self.tasks, self.dt, solver=self.solver, limits=self.limits,
                                    safety_break=False)
        except Exception:  # NoSolutionFound or a back-end error: count and hold
            self.failures += 1
            return self._last
        self._last = v
        return v
