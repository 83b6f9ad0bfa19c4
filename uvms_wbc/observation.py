"""What tasks read at one control step.

:class:`KinematicObservation` is what any robot gives: ``q``, ``v`` (= zeta), the pose ``eta`` and, by frame
name, frame placements in I and their Jacobians, world-aligned (LOCAL_WORLD_ALIGNED: the frame origin's linear
velocity and the frame's angular velocity, both in I) or local. The joint kinematics are computed once, when the
observation is made, in one compiled call (:func:`uvms_wbc._sim.kinematic_view`: ``computeJointJacobians`` as
Pinocchio does for a control step, the pose and the end-effector's and the tool's placements and Jacobians, the
arrays Pinocchio's Python functions give, bit for bit); any other frame is read lazily, on first use, from
Pinocchio's Python functions, and cached.

:class:`VisionForceObservation` extends it with the paper's camera, image and contact-force quantities; the
scene (:meth:`uvms_wbc.scene.Scene.observe`) builds it, and only when a task of the stack needs it. A task says
which one it needs with its class attribute ``observation`` (:class:`~uvms_wbc.tasks.Task`).

This module knows nothing of vision, contact or sensors: it holds arrays and placements.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from uvms_wbc import _sim

if TYPE_CHECKING:
    from uvms_wbc.model import UVMS


class KinematicObserver:
    """Makes :class:`KinematicObservation` objects for one robot, on a Pinocchio ``Data`` of its own (the
    plant's ``robot.data`` is left alone). The pose and the end-effector's and tool's frames come from the robot's
    compiled model (:meth:`UVMS._core_dynamics`: the model as it was when that was built, as the robot's
    dynamics are)."""

    def __init__(self, robot: UVMS):
        self.robot = robot
        self.data = robot.model.createData()
        self._stamp = 0          # which observation's kinematics self.data holds
        self._core = robot._core_dynamics()
        #: the frames every observation reads from the compiled call, the end-effector first (LOCAL too)
        self.frames = tuple(dict.fromkeys(f for f in (robot.ee_frame_id, robot.tool_frame_id) if f is not None))

    def observe(self, q, v) -> KinematicObservation:
        """The observation at ``(q, v)``: joint kinematics and Jacobians computed now."""
        return KinematicObservation(self, q, v)

    def _compute(self, q: np.ndarray) -> int:
        pin.computeJointJacobians(self.robot.model, self.data, q)
        self._stamp += 1
        return self._stamp


class KinematicObservation:
    """``q`` (nq,), ``v`` (nv,), ``eta`` (pose ``[x, y, z, roll, pitch, yaw, q_1..q_n]``), ``joint_angles``
    (n,) [rad], and per frame (name or id): :meth:`placement` in I, :meth:`jacobian` (6, nv) world-aligned,
    :meth:`local_jacobian` (6, nv) in the frame, :meth:`position` (3,) in I [m]. ``robot`` is the model."""

    def __init__(self, observer: KinematicObserver, q, v):
        robot = observer.robot
        self.robot = robot
        self.q = robot.check_configuration(q)
        self.v = robot.check_velocity(v)
        self._observer = observer
        self._stamp = -1         # the observer's data do not hold these kinematics: computed there on first use
        frames, nv = observer.frames, robot.nv
        # read-only views of one buffer: eta, then per frame R, p, its world-aligned Jacobian (and E's local one)
        values = np.frombuffer(_sim.kinematic_view(observer._core, self.q, frames, frames[0]))
        self._eta: np.ndarray | None = values[:nv]
        self._placements: dict[int, pin.SE3] = {}
        # (R, p, quaternion (w, x, y, z)) of the compiled call's frames
        self._views: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._jacobians: dict[tuple[int, bool], np.ndarray] = {}
        pos, block = nv, 6 * nv
        for fid in frames:
            self._views[fid] = (values[pos:pos + 9].reshape(3, 3), values[pos + 9:pos + 12], values[pos + 12:pos + 16])
            pos += 16
            self._jacobians[(fid, True)] = values[pos:pos + block].reshape(6, nv)
            pos += block
            if fid == frames[0]:
                self._jacobians[(fid, False)] = values[pos:pos + block].reshape(6, nv)
                pos += block

    # ------------------------------------------------------------------ frames
    def frame_id(self, frame: str | int) -> int:
        """The Pinocchio frame index of ``frame`` (a name or an index, checked: :meth:`UVMS.frame_id`)."""
        return self.robot.frame_id(frame)

    def _data(self) -> pin.Data:
        obs = self._observer
        if obs._stamp != self._stamp:            # a newer observation has used the data since: recompute
            self._stamp = obs._compute(self.q)
        return obs.data

    def placement(self, frame: str | int) -> pin.SE3:
        """Placement of ``frame`` in I."""
        if type(frame) is int:                   # an index read before (so checked then): the kept placement
            kept = self._placements.get(frame)
            if kept is not None:
                return kept
        fid = self.frame_id(frame)
        if fid not in self._placements:
            view = self._views.get(fid)
            if view is not None:
                self._placements[fid] = pin.SE3(view[0], view[1])
            else:
                data = self._data()
                pin.updateFramePlacement(self.robot.model, data, fid)
                self._placements[fid] = data.oMf[fid].copy()
        return self._placements[fid]

    def position(self, frame: str | int) -> np.ndarray:
        """(3,) origin of ``frame`` in I [m]."""
        view = self._views.get(frame) if type(frame) is int else None
        return view[1] if view is not None else self.placement(frame).translation

    def rotation(self, frame: str | int) -> np.ndarray:
        """(3, 3) rotation of ``frame`` in I (its axes' directions as columns)."""
        view = self._views.get(frame) if type(frame) is int else None
        return view[0] if view is not None else self.placement(frame).rotation

    def quaternion(self, frame: str | int) -> np.ndarray:
        """(4,) the unit quaternion (w, x, y, z) of ``frame``'s rotation in I (as ``pinocchio.Quaternion`` makes it
        from the rotation matrix)."""
        view = self._views.get(frame) if type(frame) is int else None
        if view is not None:
            return view[2]
        quat = pin.Quaternion(self.rotation(frame))
        return np.array([quat.w, quat.x, quat.y, quat.z])

    def jacobian(self, frame: str | int) -> np.ndarray:
        """(6, nv) ``[p_dot; omega] = J zeta`` of ``frame``'s origin, both in I (LOCAL_WORLD_ALIGNED)."""
        return self._jacobian(frame, True)

    def local_jacobian(self, frame: str | int) -> np.ndarray:
        """(6, nv) the same twist expressed in the frame itself (LOCAL)."""
        return self._jacobian(frame, False)

    def _jacobian(self, frame: str | int, world: bool) -> np.ndarray:
        if type(frame) is int:                   # an index read before (so checked then): the kept Jacobian
            kept = self._jacobians.get((frame, world))
            if kept is not None:
                return kept
        fid = self.frame_id(frame)
        key = (fid, world)
        if key not in self._jacobians:
            data = self._data()
            self.placement(fid)
            ref = pin.LOCAL_WORLD_ALIGNED if world else pin.LOCAL
            self._jacobians[key] = pin.getFrameJacobian(self.robot.model, data, fid, ref)
        return self._jacobians[key]

    # ------------------------------------------------------------------ joints and geometry
    def joint_jacobian(self, joint: int) -> np.ndarray:
        """(6, nv) ``[p_dot; omega] = J zeta`` of Pinocchio joint ``joint``'s origin (0 = the world: zeros), both in
        I (LOCAL_WORLD_ALIGNED); computed on first use and kept."""
        cache = self.__dict__.setdefault("_joint_jacobians", {})
        if joint not in cache:
            cache[joint] = pin.getJointJacobian(self.robot.model, self._data(), joint, pin.LOCAL_WORLD_ALIGNED)
        return cache[joint]

    def point_jacobian(self, joint: int, point: np.ndarray) -> np.ndarray:
        """(3, nv) ``p_dot = J zeta`` of the point ``point`` (3,) [m] in I, fixed to the body of Pinocchio joint
        ``joint`` (0 = the world: zeros): ``J_lin - [p - o]_x J_ang`` with ``o`` the joint's origin in I."""
        J = self.joint_jacobian(joint)
        rx, ry, rz = (np.asarray(point, dtype=float) - self._data().oMi[joint].translation).tolist()
        skew = np.array([[0.0, -rz, ry], [rz, 0.0, -rx], [-ry, rx, 0.0]])
        return J[:3] - skew @ J[3:]

    def point_rate_row(self, joint: int, point, direction) -> np.ndarray:
        """(nv,) ``direction . p_dot = row zeta`` for the point ``point`` (3,) [m] in I fixed to the body of
        joint ``joint``: ``direction^T J_lin + ((p - o) x direction)^T J_ang`` (one product, no (3, nv) matrix)."""
        J = self.joint_jacobian(joint)
        nx, ny, nz = (float(x) for x in direction)
        ox, oy, oz = self._data().oMi[joint].translation.tolist()
        px, py, pz = (float(x) for x in point)
        rx, ry, rz = px - ox, py - oy, pz - oz
        w = np.array([nx, ny, nz, ry * nz - rz * ny, rz * nx - rx * nz, rx * ny - ry * nx])
        return w @ J

    def update_geometry(self, geometry_model: pin.GeometryModel, geometry_data: pin.GeometryData) -> None:
        """Place every object of ``geometry_model`` (built on this robot's model) at this observation's
        configuration, in ``geometry_data.oMg`` (I)."""
        pin.updateGeometryPlacements(self.robot.model, self._data(), geometry_model, geometry_data)

    # ------------------------------------------------------------------ pose
    @property
    def eta(self) -> np.ndarray:
        """The paper's pose ``[x, y, z, roll, pitch, yaw, q_1..q_n]`` (Euler ZYX) [m, rad]."""
        if self._eta is None:
            self._eta = self.robot._pose_vector(self.q)      # q was checked at construction
        return self._eta

    @property
    def joint_angles(self) -> np.ndarray:
        """(n,) joint angles [rad]."""
        return self.eta[6:]

    # the end-effector, under the paper's names
    @property
    def T_I_E(self) -> pin.SE3:
        """E in I."""
        return self.placement(self.robot.ee_frame_id)

    @property
    def J_m_I(self) -> np.ndarray:
        """(6, nv) E's velocity in I (paper's ``J_m^I``)."""
        return self.jacobian(self.robot.ee_frame_id)

    @property
    def J_m_E(self) -> np.ndarray:
        """(6, nv) E's velocity in E (paper (4), ``J_m^E``)."""
        return self.local_jacobian(self.robot.ee_frame_id)


class VisionForceObservation(KinematicObservation):
    """The kinematic observation plus the paper's vision and force quantities (built by the scene):

    ``T_I_C``: the camera in I; ``s``: features ``(x_n, y_n, a_n)`` [m]; ``J_sa``: (3, nv) paper (14);
    ``image_xy``: (N, 2) normalized image points in C; ``J_image``: (2N, nv); ``force``: the normal contact
    force [N] the controller sees (measured); ``J_tool_n``: (1, nv), ``n_I . p_dot_tip = J_tool_n zeta``
    [m/s], the rate at which the tool tip moves into the wall.
    """

    def __init__(self, base: KinematicObservation, *, T_I_C: pin.SE3, s: np.ndarray, J_sa: np.ndarray,
                 image_xy: np.ndarray, J_image: np.ndarray, force: float, J_tool_n: np.ndarray):
        self.__dict__.update(base.__dict__)
        self._T_I_C = T_I_C
        self._J_tool_n = J_tool_n
        self.s = s
        self.J_sa = J_sa
        self.image_xy = image_xy
        self.J_image = J_image
        self.force = float(force)

    @classmethod
    def _of_camera(cls, base: KinematicObservation, *, R_I_C: np.ndarray, p_I_C: np.ndarray, s: np.ndarray,
                   J_sa: np.ndarray, image_xy: np.ndarray, J_image: np.ndarray, force: float,
                   wall_normal_I: np.ndarray) -> VisionForceObservation:
        """The observation with ``T_I_C`` (from ``R_I_C``, ``p_I_C``) and ``J_tool_n`` (from the wall's normal
        in I, a copy) made on first use: the paper's stack reads neither."""
        obs = cls(base, T_I_C=None, s=s, J_sa=J_sa, image_xy=image_xy, J_image=J_image, force=force,
                  J_tool_n=None)
        obs._camera = (R_I_C, p_I_C)
        obs._wall_normal_I = wall_normal_I
        return obs

    @property
    def T_I_C(self) -> pin.SE3:
        """The camera C in I."""
        if self._T_I_C is None:
            self._T_I_C = pin.SE3(*self._camera)
        return self._T_I_C

    @property
    def J_tool_n(self) -> np.ndarray:
        """(1, nv) ``n_I . p_dot_tip = J_tool_n zeta`` [m/s]."""
        if self._J_tool_n is None:
            self._J_tool_n = (self._wall_normal_I @ self.jacobian(self.robot.tool_frame_id)[:3])[None, :]
        return self._J_tool_n
