"""Tasks of a stack, one per file; each turns an observation into a Level. The generic ones need only the
robot's kinematics (frame_position, frame_orientation, posture, joint_limits, vehicle_attitude) or its
collision geometry (collision_avoidance); the paper's vision/force ones (field_of_view, normal_force,
ee_orientation, normal_moment, tangential_moments, Table 2) read the paper's set-up. ``TASK_TYPES`` maps the type
names a scenario file uses to the classes."""

from uvms_wbc.tasks.collision_avoidance_task import CollisionAvoidanceTask
from uvms_wbc.tasks.field_of_view_task import FieldOfViewTask
from uvms_wbc.tasks.frame_orientation_task import FrameOrientationTask, quaternion_error
from uvms_wbc.tasks.frame_position_task import FramePositionTask
from uvms_wbc.tasks.joint_limits_task import JointLimitsTask, joint_indices
from uvms_wbc.tasks.normal_force_task import NormalForceTask
from uvms_wbc.tasks.normal_moment_task import NormalMomentTask
from uvms_wbc.tasks.orientation_task import OrientationTask
from uvms_wbc.tasks.posture_task import PostureTask
from uvms_wbc.tasks.registry import TASK_TYPES, register_task, task_class
from uvms_wbc.tasks.tangential_moments_task import TangentialMomentsTask
from uvms_wbc.tasks.task import Reference, Task, TaskContext
from uvms_wbc.tasks.vehicle_attitude_task import VehicleAttitudeTask, euler_rate_rows

__all__ = [
    "TASK_TYPES", "CollisionAvoidanceTask", "FieldOfViewTask", "FrameOrientationTask", "FramePositionTask",
    "JointLimitsTask", "NormalForceTask", "NormalMomentTask", "OrientationTask", "PostureTask", "Reference",
    "TangentialMomentsTask", "Task", "TaskContext", "VehicleAttitudeTask", "euler_rate_rows", "joint_indices",
    "quaternion_error", "register_task", "task_class",
]
