"""Tasks of the vision/force stack (paper Table 2), one per file; each turns an observation into a Level."""

from uvms_wbc.tasks.field_of_view_task import FieldOfViewTask
from uvms_wbc.tasks.joint_limits_task import JointLimitsTask
from uvms_wbc.tasks.normal_force_task import NormalForceTask
from uvms_wbc.tasks.normal_moment_task import NormalMomentTask
from uvms_wbc.tasks.orientation_task import OrientationTask, quaternion_error
from uvms_wbc.tasks.tangential_moments_task import TangentialMomentsTask
from uvms_wbc.tasks.task import Reference, Task
from uvms_wbc.tasks.vehicle_attitude_task import VehicleAttitudeTask, euler_rate_rows

__all__ = [
    "FieldOfViewTask", "JointLimitsTask", "NormalForceTask", "NormalMomentTask", "OrientationTask",
    "Reference", "TangentialMomentsTask", "Task", "VehicleAttitudeTask", "euler_rate_rows", "quaternion_error",
]
