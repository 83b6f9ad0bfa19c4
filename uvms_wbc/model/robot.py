"""The UVMS: a Pinocchio free-flyer model with hydrodynamics, thrusters, friction and bounds.

State: ``q`` (nq = 7 + n) is Pinocchio's configuration, ``[x, y, z, qx, qy, qz, qw, q_1..q_n]`` (position of
B in I, base quaternion in Pinocchio's (x, y, z, w) order, joint angles); ``v`` = the paper's ``zeta`` (nv =
6 + n): B's linear and angular velocity in B, then the joint rates. Generalized forces ``tau`` use the same
layout (vehicle wrench in B at B's origin, joint torques).

Dynamics (paper (5)): ``M(q) zeta_dot + n(q, zeta) = tau + J_m^I(q)^T f_ee`` with
``n = C zeta + D zeta + g + friction`` including every hydrodynamic term (:mod:`.hydrodynamics`). ``M`` and
``n`` are computed by the compiled dynamics (:class:`uvms_wbc._sim.Dynamics`, Pinocchio's C++ API), one
instance per robot, built on first use from the robot's model, elements and damping/friction settings.
"""

from __future__ import annotations

import math
from copy import deepcopy

import numpy as np
import pinocchio as pin

from uvms_wbc import _sim
from uvms_wbc.exceptions import FrameNotFoundError, NonFiniteError, ParameterError, QuaternionNormError
from uvms_wbc.model import hydrodynamics as hydro
from uvms_wbc.model.bounds import Bounds
from uvms_wbc.model.parameters import ThrusterLayout, UVMSParameters
from uvms_wbc.model.thrusters import ThrusterSet
from uvms_wbc.validation import as_matrix, as_scalar, as_vector

QUAT_TOL = 1e-6   # |1 - ||quaternion|| | accepted in a configuration


class UVMS:
    """An underwater vehicle-manipulator system. Build it with :func:`uvms_wbc.load_uvms`."""

    def __init__(self, model: pin.Model, visual_model: pin.GeometryModel, elements: hydro.HydroElements,
                 params: UVMSParameters, urdf_text: str, *, damping: bool = True, friction: bool = True):
        self.model = model
        self.data = model.createData()
        self.visual_model = visual_model
        self.hydro = elements
        self.params = params
        self.urdf_text = urdf_text
        self.damping_enabled = damping
        self.friction_enabled = friction
        self.nq, self.nv = model.nq, model.nv
        self.n_joints = model.nv - 6
        self.gravity_I = model.gravity.linear.copy()
        self.ee_frame = params.ee_frame
        self.tool_frame = params.tool_frame
        self.ee_frame_id = self._named_frame(params.ee_frame, "end-effector", "ee")
        self.tool_frame_id = self._named_frame(params.tool_frame, "tool", "tool") if params.tool_frame else None
        fr = params.joint_friction if params.joint_friction is not None else np.zeros(self.n_joints)
        if fr.size != self.n_joints:
            raise ParameterError(f"joint_friction has {fr.size} entries, the model has {self.n_joints} joints")
        self.joint_friction = np.asarray(fr, float)
        if params.thrusters is not None and not isinstance(params.thrusters, ThrusterLayout):
            raise ParameterError("thrusters given by URDF frames must be resolved by load_uvms first")
        self.thrusters = ThrusterSet(params.thrusters) if params.thrusters is not None else None
        self.bounds = self._make_bounds()
        self._water = hydro.displaced_water_model(model, elements, params.water_density)   # buoyancy potential
        self._water_data = self._water.createData()
        self._compiled: _sim.Dynamics | None = None        # built by _core_dynamics on first use
        self._zero = np.zeros(self.nv)
        self._neutral = pin.neutral(model)
        # nq = nv + 1: besides the free flyer's quaternion every joint is a vector space (revolute, prismatic), whose
        # difference is q1 - q0; a continuous joint's (cos, sin) pair needs pin.difference
        self._vector_joints = model.nq == model.nv + 1
        # frame ids by name, as getFrameId gives them (the first frame of a name): read per task and step
        self._frame_ids: dict[str, int] = {}
        for i, f in enumerate(model.frames):
            self._frame_ids.setdefault(f.name, i)

    # ------------------------------------------------------------------ frames
    def frame_id(self, frame: str | int) -> int:
        """The Pinocchio index of ``frame``: a frame's name, or an index checked to be one of the model's
        (``0 <= id < model.nframes``); anything else raises :class:`FrameNotFoundError` naming it."""
        if isinstance(frame, str):
            fid = self._frame_ids.get(frame)
            if fid is None:
                if not self.model.existFrame(frame):
                    raise FrameNotFoundError(f"frame '{frame}' is not in the model (frames: {self._frame_names()})")
                fid = self._frame_ids[frame] = self.model.getFrameId(frame)   # a frame added to the model since
            return fid
        if isinstance(frame, bool) or not isinstance(frame, int | np.integer):
            raise FrameNotFoundError(f"a frame is a name or an index, got {type(frame).__name__} {frame!r}")
        if not 0 <= int(frame) < self.model.nframes:
            raise FrameNotFoundError(f"frame index {int(frame)} is not in the model (0 to {self.model.nframes - 1})")
        return int(frame)

    def _frame_names(self) -> str:
        return ", ".join(f.name for f in self.model.frames if f.name != "universe")

    def _named_frame(self, name: str, role: str, key: str) -> int:
        if not self.model.existFrame(name):
            raise FrameNotFoundError(f"{role} frame '{name}' is not in the URDF: set [frames] {key} in the "
                                     f"parameter file to one of {self._frame_names()}")
        return self.model.getFrameId(name)

    def _make_bounds(self) -> Bounds:
        b, m = self.params.bounds, self.model
        n = self.n_joints
        vel_joint = m.velocityLimit[6:]
        eff_joint = m.effortLimit[6:]
        cap = self.thrusters.axis_capability() if self.thrusters is not None else np.full(6, np.inf)
        vel = np.concatenate([b.linear_velocity_limit, b.angular_velocity_limit, vel_joint])
        eff = np.concatenate([cap, eff_joint])
        lo, hi = np.full(n, -np.pi), np.full(n, np.pi)      # continuous joints: one turn either way
        for j in range(2, m.njoints):
            iq, iv = m.joints[j].idx_q, m.joints[j].idx_v - 6
            if m.joints[j].nq == 1:
                lo[iv], hi[iv] = m.lowerPositionLimit[iq], m.upperPositionLimit[iq]
        return Bounds(
            pose_lower=np.concatenate([b.position_lower, b.attitude_lower, lo]),
            pose_upper=np.concatenate([b.position_upper, b.attitude_upper, hi]),
            velocity_lower=-vel, velocity_upper=vel, effort_lower=-eff, effort_upper=eff,
        )

    def with_options(self, *, damping: bool | None = None, friction: bool | None = None) -> UVMS:
        """A copy (own Pinocchio data and compiled dynamics) with damping and/or joint friction switched on or
        off."""
        return UVMS(self.model, self.visual_model, self.hydro, self.params, self.urdf_text,
                    damping=self.damping_enabled if damping is None else damping,
                    friction=self.friction_enabled if friction is None else friction)

    def copy(self) -> UVMS:
        """An independent copy (deep-copied Pinocchio model and hydrodynamic elements)."""
        return UVMS(self.model.copy(), self.visual_model, deepcopy(self.hydro), self.params, self.urdf_text,
                    damping=self.damping_enabled, friction=self.friction_enabled)

    # ------------------------------------------------------------------ configurations
    def check_configuration(self, q) -> np.ndarray:
        """Validate ``q`` (shape, finite, unit base quaternion) and return it as a float array."""
        if _plain_vector(q, self.nq):       # the per-step case: the checks below on a float64 array, cheaper
            x, y, z, w = q[3:7].tolist()
            norm = math.sqrt(x * x + y * y + z * z + w * w)
        else:
            q = as_vector(q, self.nq, "q")
            norm = float(np.linalg.norm(q[3:7]))
        if abs(norm - 1.0) > QUAT_TOL:
            raise QuaternionNormError(f"q[3:7] (base quaternion x, y, z, w) has norm {norm:.9g}, not 1")
        return q

    def check_velocity(self, v, name: str = "v") -> np.ndarray:
        """``v`` as a float vector of length nv; anything else raises, naming ``name``."""
        return v if _plain_vector(v, self.nv) else as_vector(v, self.nv, name)

    def neutral(self) -> np.ndarray:
        """Vehicle at the origin, level, joints at zero."""
        return pin.neutral(self.model)

    def configuration(self, position=(0.0, 0.0, 0.0), rpy=None, quaternion=None, joints=None) -> np.ndarray:
        """``q`` from the vehicle position in I [m], its attitude as roll-pitch-yaw [rad] (ZYX) *or* as a
        quaternion (w, x, y, z), and the joint angles [rad]."""
        if rpy is not None and quaternion is not None:
            raise ParameterError("give the attitude as rpy or as a quaternion, not both")
        q = self.neutral()
        q[:3] = as_vector(position, 3, "position")
        if rpy is not None:
            quat = pin.Quaternion(pin.rpy.rpyToMatrix(as_vector(rpy, 3, "rpy")))
            q[3:7] = quat.coeffs()
        elif quaternion is not None:
            w, x, y, z = as_vector(quaternion, 4, "quaternion")
            q[3:7] = [x, y, z, w]
            self.check_configuration(q)
        if joints is not None:
            dq = np.concatenate([np.zeros(6), as_vector(joints, self.n_joints, "joints")])
            q = pin.integrate(self.model, q, dq)   # also right for continuous (cos, sin) joints
        return q

    def joint_angles(self, q) -> np.ndarray:
        """The joint angles [rad] (n,) of ``q`` (continuous joints unwrapped to (-pi, pi])."""
        return self._joint_angles(self.check_configuration(q))

    def _joint_angles(self, q: np.ndarray) -> np.ndarray:
        """:meth:`joint_angles` of a checked ``q``."""
        if self._vector_joints:               # every joint a vector space: what pin.difference computes there
            return q[7:] - self._neutral[7:]
        ref = self._neutral.copy()
        ref[:7] = q[:7]
        return pin.difference(self.model, ref, q)[6:]

    def pose_vector(self, q) -> np.ndarray:
        """``eta = [x, y, z, roll, pitch, yaw, q_1..q_n]`` (the paper's pose, Euler ZYX)."""
        return self._pose_vector(self.check_configuration(q))

    def pose_vectors(self, qs) -> np.ndarray:
        """:meth:`pose_vector` of every row of ``qs`` (rows, nq): (rows, nv), in one compiled pass (the same
        bits). Raises :class:`ShapeError` or :class:`NonFiniteError` naming a bad ``qs``."""
        qs = np.ascontiguousarray(as_matrix(qs, (None, self.nq), "qs"), dtype=float)
        norms = np.linalg.norm(qs[:, 3:7], axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > QUAT_TOL)
        if bad.size:
            raise QuaternionNormError(f"qs[{bad[0]}, 3:7] (base quaternion x, y, z, w) has norm {norms[bad[0]]:.9g}, "
                                      "not 1")
        return _sim.pose_rows(self._core_dynamics(), qs)

    def _pose_vector(self, q: np.ndarray) -> np.ndarray:
        """:meth:`pose_vector` of a checked ``q``."""
        R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        return np.concatenate([q[:3], pin.rpy.matrixToRpy(R), self._joint_angles(q)])

    def integrate(self, q, v, dt: float) -> np.ndarray:
        """``q (+) v dt`` on the configuration manifold (SE(3) x R^n); ``dt`` [s] a finite number (negative: back
        in time). Raises :class:`NonFiniteError` if the step overflows."""
        with np.errstate(over="ignore", invalid="ignore"):     # an overflow is named below
            step = self.check_velocity(v) * as_scalar(dt, "UVMS.integrate: dt")
        if not np.all(np.isfinite(step)):
            raise NonFiniteError("UVMS.integrate: v dt overflows (|v dt| beyond the largest float)")
        out = pin.integrate(self.model, self.check_configuration(q), step)
        if not np.all(np.isfinite(out)):
            raise NonFiniteError("UVMS.integrate: the configuration q (+) v dt is not finite")
        return out

    def difference(self, q0, q1) -> np.ndarray:
        """The velocity ``v`` (nv,) with ``integrate(q0, v, 1) = q1``."""
        return pin.difference(self.model, self.check_configuration(q0), self.check_configuration(q1))

    # ------------------------------------------------------------------ dynamics
    def _core_dynamics(self) -> _sim.Dynamics:
        """The compiled ``(M, n)`` of this robot, built on first use (for a robot from ``load_uvms``, by its
        mass check). It copies the model and the elements as they are then, so later edits in place are not
        seen: build a new ``UVMS`` from edited ones, as ``perturbed_model`` does. :attr:`damping_enabled` and
        :attr:`friction_enabled` are fixed per robot (:meth:`with_options` gives a new robot and so a new
        instance)."""
        if self._compiled is None:
            # imported here, not at the top: uvms_wbc.sim imports this module
            from uvms_wbc.sim.compiled import compiled_dynamics

            self._compiled = compiled_dynamics(self)
        return self._compiled

    def dynamics(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """``(M, n)``: the mass matrix (nv, nv) [kg, kg m, kg m^2], rigid body plus added mass, and the nonlinear
        effects (nv,) ``C v + D v + g + friction`` [N, N m] with every hydrodynamic term, in the layout of
        ``tau`` (vehicle wrench in B at B's origin, then joint torques)."""
        return self._checked_dynamics(self.check_configuration(q), self.check_velocity(v))

    def _checked_dynamics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`dynamics` of a checked ``(q, v)``: compiled, then tested for an overflow."""
        M, n = self._core_dynamics().compute(q, v)
        if not (np.isfinite(M).all() and _abs_max(n) < _HUGE):      # NaN compares False
            raise NonFiniteError(f"dynamics: M or n overflows at this state (|v| up to {np.abs(v).max():.3g}): "
                                 "the velocity is far beyond anything physical")
        return M, n

    def frame_state(self, frame_id: int) -> tuple[pin.SE3, np.ndarray]:
        """Placement in I and (6, nv) LOCAL_WORLD_ALIGNED Jacobian of a frame, from the joint kinematics that
        ``self.data`` holds: the caller computes them first (``pin.computeJointJacobians(model, data, q)``, as
        :meth:`uvms_wbc.sim.plant.Plant.step` does before it calls its external wrench)."""
        frame_id = self.frame_id(frame_id)
        pin.updateFramePlacement(self.model, self.data, frame_id)
        J = pin.getFrameJacobian(self.model, self.data, frame_id, pin.LOCAL_WORLD_ALIGNED)
        return self.data.oMf[frame_id], J

    def mass_matrix(self, q) -> np.ndarray:
        """(nv, nv) generalized inertia, rigid body plus added mass of every body."""
        return self.dynamics(q, self._zero)[0]

    def nonlinear_effects(self, q, v) -> np.ndarray:
        """(nv,) ``C(q, v) v + D(q, v) v + g(q) + friction``; at ``v = 0`` the restoring forces alone."""
        return self.dynamics(q, v)[1]

    def restoring_forces(self, q) -> np.ndarray:
        """(nv,) gravity and buoyancy ``g(q)`` (generalized, in the layout of ``tau``)."""
        return self.dynamics(q, self._zero)[1]

    def forward_dynamics(self, q, v, tau, f_ee=None) -> np.ndarray:
        """``zeta_dot`` (nv,) from ``M zeta_dot + n = tau + J_m^I^T f_ee``; ``f_ee`` is a wrench (6,) on E:
        force at E's origin and moment, both in I [N, N m] (``J_m^I``: E's LOCAL_WORLD_ALIGNED Jacobian)."""
        q = self.check_configuration(q)
        v = self.check_velocity(v)
        rhs = as_vector(tau, self.nv, "tau").copy()
        f = None if f_ee is None else as_vector(f_ee, 6, "f_ee")
        M, n = self._checked_dynamics(q, v)
        rhs -= n
        if f is not None:
            rhs += self._core_dynamics().frame(q, self.ee_frame_id)[1].T @ f
        a = np.linalg.solve(M, rhs)
        if not _abs_max(a) < _HUGE:
            raise NonFiniteError(f"forward_dynamics: the acceleration overflows at this state (|v| up to "
                                 f"{np.abs(v).max():.3g}, |tau| up to {np.abs(rhs + n).max():.3g}): far beyond "
                                 "anything physical")
        return a

    def kinetic_energy(self, q, v) -> float:
        """``v^T M v / 2`` [J], added mass included."""
        v = self.check_velocity(v)
        with np.errstate(over="ignore", invalid="ignore"):     # an overflow is named below
            e = 0.5 * float(v @ self.mass_matrix(q) @ v)
        if not math.isfinite(e):
            raise NonFiniteError(f"UVMS.kinetic_energy: v^T M v / 2 overflows (max |v_i| = {np.abs(v).max():.3g})")
        return e

    def potential_energy(self, q) -> float:
        """Gravity plus buoyancy potential [J], zero at the origin of I."""
        q = self.check_configuration(q)
        rigid = pin.computePotentialEnergy(self.model, self.data, q)
        e = float(rigid - pin.computePotentialEnergy(self._water, self._water_data, q))
        if not math.isfinite(e):
            raise NonFiniteError(f"UVMS.potential_energy: not finite at the position {q[:3].tolist()} m")
        return e

    def net_buoyancy(self) -> float:
        """Net upward force at rest [N]: total buoyancy minus total weight (positive floats up)."""
        g = float(np.linalg.norm(self.gravity_I))
        weight = sum(inertia.mass for inertia in self.model.inertias) * g
        return float(self.params.water_density * self.hydro.volume.sum() * g - weight)

    # ------------------------------------------------------------------ kinematics
    def frame_placement(self, q, frame: str | int) -> pin.SE3:
        """Placement of a frame (a name or an index) in I."""
        fid = self.frame_id(frame)
        pin.framesForwardKinematics(self.model, self.data, self.check_configuration(q))
        return self.data.oMf[fid].copy()

    def frame_jacobian(self, q, frame: str | int, world_aligned: bool = True) -> np.ndarray:
        """(6, nv) frame Jacobian: linear and angular velocity of the frame's origin in I
        (``world_aligned=True``, LOCAL_WORLD_ALIGNED) or in the frame itself (LOCAL)."""
        fid = self.frame_id(frame)
        ref = pin.LOCAL_WORLD_ALIGNED if world_aligned else pin.LOCAL
        return pin.computeFrameJacobian(self.model, self.data, self.check_configuration(q), fid, ref)

    def ee_placement(self, q) -> pin.SE3:
        """Placement of the end-effector frame E in I."""
        return self.frame_placement(q, self.ee_frame_id)

    def ee_jacobian(self, q) -> np.ndarray:
        """(6, nv) ``J_m^I``: E's linear and angular velocity, expressed in I."""
        return self.frame_jacobian(q, self.ee_frame_id, world_aligned=True)

    def ee_jacobian_local(self, q) -> np.ndarray:
        """(6, nv) ``J_m^E``: E's linear and angular velocity, expressed in E (paper (4))."""
        return self.frame_jacobian(q, self.ee_frame_id, world_aligned=False)

    def tool_placement(self, q) -> pin.SE3:
        """Placement of the tool tip in I."""
        if self.tool_frame_id is None:
            raise ParameterError("this model has no tool frame")
        return self.frame_placement(q, self.tool_frame_id)

    def summary(self) -> dict:
        """Numbers a person wants to see first: bodies, masses, buoyancy, DOF, thrusters."""
        m = self.model
        bodies = [(m.names[j], float(m.inertias[j].mass)) for j in range(1, m.njoints)]
        g = float(np.linalg.norm(self.gravity_I))
        return {
            "nq": self.nq, "nv": self.nv, "joints": self.n_joints,
            "bodies": bodies,
            "total_mass": float(sum(mass for _, mass in bodies)),
            "displaced_volume": float(self.hydro.volume.sum()),
            "buoyancy": float(self.params.water_density * self.hydro.volume.sum() * g),
            "net_buoyancy": self.net_buoyancy(),
            "hydro_elements": list(self.hydro.names),
            "thrusters": list(self.thrusters.names) if self.thrusters else [],
            "thrust_map_rank": self.thrusters.rank if self.thrusters else 0,
        }


def _plain_vector(x: object, size: int) -> bool:
    """``x`` is a finite float64 vector of length ``size``: what :func:`~uvms_wbc.validation.as_vector` accepts
    unchanged, tested by one sum (finite iff every entry is, barring an overflow, which falls back to the full
    check)."""
    return (type(x) is np.ndarray and x.dtype is _F64 and x.shape == (size,)
            and math.isfinite(_sum(x)))


#: the dtype tested by identity (numpy's float64 dtype is one object; another that equals it takes the general
#: path) and the sum without ndarray.sum's Python wrapper
_F64 = np.dtype(np.float64)
_sum = np.add.reduce


def _abs_max(x: np.ndarray) -> float:
    """The largest ``|x_i|``."""
    return float(np.maximum.reduce(np.abs(x), axis=None))


#: the largest |n| or |zeta_dot| taken as a result [N, N m; m/s^2, rad/s^2]: about the square root of the
#: float64 range (1.8e308), beyond which a product of two such terms overflows; no physical state comes near it
_HUGE = 1e150
