"""The paper's set-up in one object: the UVMS, the camera on its end-effector, the target on the wall and
the contact; and the :class:`~uvms_wbc.observation.VisionForceObservation` that its tasks read once per
control step (the force sensor is the simulator's: :mod:`uvms_wbc.force_sensor`).

    scene = uvms_wbc.Scene.default()
    q = scene.initial_configuration()
    scene.features(q)            # (3,) [x_n, y_n, a_n]
    scene.feature_jacobian(q)    # (3, nv) J_sa, paper (14)
    scene.contact_force(q, v)    # normal force on the wall [N], >= 0
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from uvms_wbc import _sim
from uvms_wbc.contact import ContactPlane
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model import UVMS, load_uvms
from uvms_wbc.observation import KinematicObserver, VisionForceObservation
from uvms_wbc.validation import as_vector
from uvms_wbc.vision import (
    DegenerateTargetError,
    Target,
    TargetNotVisibleError,
    VisionSetup,
    feature_jacobian_camera,
    features,
    load_vision_config,
    plane_axes,
)
from uvms_wbc.vision.moments import MIN_AREA, check_positive
from uvms_wbc.vision.reprojection import MIN_RAY_Z

#: The paper's initial joint angles, q0 = (0, -60, -60, 0, 0, 0) deg (Sec. 5.1, minus signs restored).
PAPER_Q0 = np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0])
#: The paper's initial features s = (x_n, y_n, a_n) (Sec. 5.1).
PAPER_S0 = np.array([0.263, 0.530, 0.502])
#: Where the vehicle starts: 2 m deep (NED), on the wall's normal through I's origin; its x is set so the
#: camera starts at a_n = 0.502 m from the wall (our choice: the paper gives no vehicle position).
DEFAULT_DEPTH = 2.0


_NO_OFFSET = np.zeros(2)


class Scene:
    """Robot, camera, target and wall of one experiment. The wall is stateful (a run may change the
    contact), so each run builds its own scene. ``start`` (nq,): the configuration
    :meth:`initial_configuration` returns (default: the paper's start). The tool tip is the robot's tool
    frame (its one source: the URDF)."""

    def __init__(self, robot: UVMS, setup: VisionSetup, target: Target, *, start: np.ndarray | None = None):
        if robot.tool_frame_id is None:
            raise ParameterError("the scene needs a robot with a tool frame (the contact point)")
        tip = robot.model.frames[robot.tool_frame_id].placement
        ee = robot.model.frames[robot.ee_frame_id].placement
        self.robot = robot
        self.tool_tip_E = (ee.inverse() * tip).translation       # [m] tool tip in E
        self.setup = setup
        self.camera = setup.camera
        self.mount = setup.mount
        self.target = target
        self.contact = ContactPlane(setup.wall_x_e * setup.wall_normal_I, setup.wall_normal_I,
                                    setup.contact_stiffness, setup.contact_damping)
        self._observer = KinematicObserver(robot)
        self.z_star = setup.z_star
        self.a_star = setup.a_star(target)
        self.offset = setup.tangential_offset
        self._Jc = self.mount.twist_matrix
        self._R_E_C, self._l_c_E = self.mount.R_E_C, self.mount.l_c_E      # constant: read once
        self._offset_of: object = None                                     # what _offset_array was made from
        self._scales: tuple[object, object, float, float] | None = None    # (a_star, z_star, both checked)
        self._offset_array: np.ndarray | None = None
        self._camera_core_of: tuple | None = None      # (target, camera, their compiled observation)
        self._q0 = None if start is None else robot.check_configuration(start).copy()   # see initial_configuration

    @classmethod
    def default(cls, robot: UVMS | None = None, vision: str | Path | None = None,
                initial_features=PAPER_S0, initial_joints=PAPER_Q0, *, initial_position=None,
                initial_rpy=None, **kwargs) -> Scene:
        """The set-up of ``vision`` (default: the paper's) for ``robot``, its vectors turned into the robot's
        world convention (:meth:`VisionSetup.in_world`); the target is placed on the wall so that the UVMS at
        :meth:`initial_configuration` sees ``initial_features`` ``s0 = (x_n, y_n, a_n)`` (default the paper's
        ``(0.263, 0.530, 0.502)``).

        Where the robot starts: at ``initial_position`` [m] in I and ``initial_rpy`` [rad] when a position is
        given, the wall then moved along its normal to lie ``a_n`` in front of the camera; else the paper's
        placement, the vehicle 2 m below the surface and moved along the wall's normal until the camera is
        ``a_n`` from the wall the file places."""
        robot = robot if robot is not None else load_uvms()
        setup = load_vision_config(vision).in_world(robot.params.world_frame)
        s0 = as_vector(initial_features, 3, "initial_features")
        if initial_position is None:
            q0 = _start_configuration(robot, setup, float(s0[2]), initial_joints, initial_rpy)
        else:
            q0 = robot.configuration(position=initial_position, rpy=initial_rpy,
                                     joints=np.asarray(initial_joints, float)[: robot.n_joints])
        T_I_C = setup.mount.camera_pose(robot.ee_placement(q0))
        if initial_position is not None:                 # the robot keeps its start: the wall comes to it
            setup = setup.with_wall_through(T_I_C.translation, float(s0[2]))
        R_I_A = plane_axes(setup.wall_normal_I, setup.target_x_axis_hint_I)
        centre = T_I_C.translation + R_I_A @ np.array([s0[0] - setup.tangential_offset[0],
                                                       s0[1] - setup.tangential_offset[1], s0[2]])
        return cls(robot, setup, setup.make_target(centre), start=q0, **kwargs)

    def initial_configuration(self) -> np.ndarray:
        """The start configuration given at construction (``start``), else the paper's: vehicle level, joints
        at q0, camera at a_n = 0.502 m from the wall."""
        q0 = self._q0 if self._q0 is not None else _start_configuration(self.robot, self.setup, float(PAPER_S0[2]))
        return q0.copy()

    # ---------------------------------------------------------------- vision
    def camera_pose(self, q) -> pin.SE3:
        """Placement of the camera frame C in I."""
        return self.mount.camera_pose(self.robot.ee_placement(q))

    def features(self, q) -> np.ndarray:
        """(3,) ``[x_n, y_n, a_n]`` [m]; raises ``TargetNotVisibleError`` if any target point is not seen."""
        return features(self.camera_pose(q), self.target, self.camera, self.a_star, self.z_star, self.offset)

    def feature_jacobian(self, q) -> np.ndarray:
        """(3, nv) ``J_sa = L_a J_c^a J_e^c J_m^E`` (paper (14)): ``s_dot = J_sa zeta``."""
        T_I_C = self.camera_pose(q)
        return feature_jacobian_camera(T_I_C, self.target) @ self._Jc @ self.robot.ee_jacobian_local(q)

    # ---------------------------------------------------------------- contact
    def tool_state(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """Tool-tip position [m] and linear velocity [m/s], both in I."""
        r = self.robot
        q = r.check_configuration(q)
        v = r.check_velocity(v)
        J = pin.computeFrameJacobian(r.model, r.data, q, r.tool_frame_id, pin.LOCAL_WORLD_ALIGNED)
        pin.updateFramePlacement(r.model, r.data, r.tool_frame_id)
        return r.data.oMf[r.tool_frame_id].translation.copy(), J[:3] @ v

    def contact_wrench_from_data(self, robot: UVMS, v: np.ndarray) -> np.ndarray:
        """The contact wrench on E's origin in I (6,), from the joint kinematics ``robot.data`` holds (as
        :meth:`UVMS.frame_state` reads them): the plant's fast path, no kinematics recomputed."""
        tip, J_tip = robot.frame_state(robot.tool_frame_id)
        p_tip = tip.translation
        p_ee = robot.frame_state(robot.ee_frame_id)[0].translation
        return self.contact.wrench_on_robot_about(p_tip, J_tip[:3] @ v, p_ee)

    def contact_force(self, q, v) -> float:
        """True normal contact force [N] (>= 0) of the wall on the tool tip."""
        return self.contact.normal_force(*self.tool_state(q, v))

    def contact_wrench(self, q, v) -> np.ndarray:
        """(6,) contact wrench on the robot referred to E's origin, in I: what ``forward_dynamics`` takes."""
        p, pd = self.tool_state(q, v)        # the joint placements at q; E's frame must follow them
        p_ee = pin.updateFramePlacement(self.robot.model, self.robot.data, self.robot.ee_frame_id).translation
        return self.contact.wrench_on_robot_about(p, pd, p_ee)

    # ---------------------------------------------------------------- everything at once
    def observe(self, q, v, force: float | None = None) -> VisionForceObservation:
        """One pass of kinematics and vision for the tasks. ``force``: the measured normal force [N]
        (default: the true one)."""
        return self.extend(self._observer.observe(q, v), force)

    def extend(self, base, force: float | None = None) -> VisionForceObservation:
        """The vision/force observation on top of a kinematic one (its frames are reused).

        One compiled pass (:class:`uvms_wbc._sim.CameraObserver`): the camera pose, the target points in C and
        their image, computed once and shared by the features, their Jacobian (paper (14)) and the image-point
        Jacobian (the formulas of :func:`~uvms_wbc.vision.features`, :func:`~uvms_wbc.vision.feature_jacobian_camera`
        and :func:`~uvms_wbc.vision.image_point_jacobian`, none of which it runs). A state it does not see
        through is refused there too, in the words of :func:`~uvms_wbc.vision.features`: raises
        :class:`~uvms_wbc.vision.TargetNotVisibleError` (which points, or the camera's distance to the plane)
        or :class:`~uvms_wbc.vision.DegenerateTargetError` (the points coincide)."""
        ee = base.robot.ee_frame_id              # E's placement at the checked state: finite
        a_star, z_star = self._checked_scales()
        offset = self._offset()
        seen = self._camera_core().observe(base.rotation(ee), base.position(ee), base.J_m_E, a_star, z_star,
                                           offset is not None, _NO_OFFSET if offset is None else offset)
        if seen[0]:
            status, message, behind, outside = seen
            if status == _sim.CAMERA_POINTS_COINCIDE:
                raise DegenerateTargetError(message)
            raise TargetNotVisibleError(message, behind, outside)
        # read-only views of one buffer: R_I_C, p_I_C, s, the N image points, J_sa, J_image
        values, points, nv = np.frombuffer(seen[1]), seen[2], base.v.size
        end = 15 + 2 * points
        R_I_C, p_I_C, s = values[:9].reshape(3, 3), values[9:12], values[12:15]
        xy = values[15:end].reshape(points, 2)
        J_sa = values[end:end + 3 * nv].reshape(3, nv)
        J_image = values[end + 3 * nv:].reshape(2 * points, nv)
        if force is None:
            force = self.contact_force(base.q, base.v)
        return VisionForceObservation._of_camera(base, R_I_C=R_I_C, p_I_C=p_I_C, s=s, J_sa=J_sa, image_xy=xy,
                                                 J_image=J_image, force=force, wall_normal_I=self.contact.normal_I)

    def _camera_core(self) -> _sim.CameraObserver:
        """The compiled observation of this camera and target, made again when either attribute is replaced."""
        target, camera = self.target, self.camera
        kept = self._camera_core_of
        if kept is None or kept[0] is not target or kept[1] is not camera:
            core = _sim.CameraObserver(self._R_E_C, self._l_c_E, self._Jc, target.points_I, target.normal_I,
                                       target.centroid_I, target.R_I_A, np.array(camera.normalized_bounds),
                                       camera.z_min, MIN_RAY_Z, MIN_AREA)
            kept = self._camera_core_of = (target, camera, core)
        return kept[2]

    def _checked_scales(self) -> tuple[float, float]:
        """``a_star`` and ``z_star`` [m], checked positive, checked again only when either is replaced."""
        kept = self._scales
        if kept is None or kept[0] is not self.a_star or kept[1] is not self.z_star:
            kept = self._scales = (self.a_star, self.z_star, check_positive(self.a_star, "a_star"),
                                   check_positive(self.z_star, "z_star"))
        return kept[2], kept[3]

    def _offset(self) -> np.ndarray | None:
        """``offset`` as a checked (2,) array, made again only when the attribute is replaced."""
        if self.offset is not self._offset_of:
            self._offset_array = None if self.offset is None else as_vector(self.offset, 2, "offset").copy()
            self._offset_of = self.offset
        return self._offset_array


def _start_configuration(robot: UVMS, setup: VisionSetup, a_n0: float, joints=PAPER_Q0, rpy=None) -> np.ndarray:
    """The paper's placement: the vehicle DEFAULT_DEPTH [m] below the surface (in the robot's world convention),
    at attitude ``rpy`` [rad] (default level), joints at ``joints`` (the paper's q0), moved along the wall's
    normal so the camera is ``a_n0`` [m] from the wall."""
    depth = DEFAULT_DEPTH if robot.params.world_frame == "NED" else -DEFAULT_DEPTH
    q = robot.configuration(position=[0.0, 0.0, depth], rpy=rpy,
                            joints=np.asarray(joints, float)[: robot.n_joints])
    p_C = setup.mount.camera_pose(robot.ee_placement(q)).translation
    gap = setup.wall_x_e - float(setup.wall_normal_I @ p_C)
    q[:3] += (gap - a_n0) * setup.wall_normal_I
    return q
