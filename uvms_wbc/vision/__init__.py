"""Robot-independent vision maths: pinhole camera, camera mount, planar target, reprojection
on the virtual camera A, normalized moments, visual features and their Jacobians.

Works on camera poses and twists only; the robot model composes it with the arm's J_m^E.
"""

from uvms_wbc.vision.camera import PinholeCamera
from uvms_wbc.vision.camera_mount import CameraMount
from uvms_wbc.vision.config import VisionSetup, default_config_path, load_vision_config
from uvms_wbc.vision.exceptions import (
    DegenerateTargetError,
    TargetNotVisibleError,
    VisionConfigError,
    VisionError,
)
from uvms_wbc.vision.features import (
    L_A,
    feature_jacobian,
    feature_jacobian_camera,
    features,
    features_from_image,
)
from uvms_wbc.vision.image_points import (
    image_centroid,
    image_centroid_jacobian,
    image_jacobian,
    image_point_jacobian,
    image_points,
    points_in_camera,
)
from uvms_wbc.vision.moments import centred_moments, desired_area, normalized_moments
from uvms_wbc.vision.reprojection import reproject, rotation_camera_to_virtual
from uvms_wbc.vision.target import Target, plane_axes

__all__ = [
    "L_A",
    "CameraMount",
    "DegenerateTargetError",
    "PinholeCamera",
    "Target",
    "TargetNotVisibleError",
    "VisionConfigError",
    "VisionError",
    "VisionSetup",
    "centred_moments",
    "default_config_path",
    "desired_area",
    "feature_jacobian",
    "feature_jacobian_camera",
    "features",
    "features_from_image",
    "image_centroid",
    "image_centroid_jacobian",
    "image_jacobian",
    "image_point_jacobian",
    "image_points",
    "load_vision_config",
    "normalized_moments",
    "plane_axes",
    "points_in_camera",
    "reproject",
    "rotation_camera_to_virtual",
]
