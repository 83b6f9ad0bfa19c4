"""The UVMS model: Pinocchio free-flyer, hydrodynamics, thrusters, bounds."""

from uvms_wbc.model.bounds import Bounds
from uvms_wbc.model.loader import build_elements, load_uvms, model_dir, urdf_from_parameters
from uvms_wbc.model.parameters import UVMSParameters, load_parameters
from uvms_wbc.model.robot import UVMS
from uvms_wbc.model.thrusters import Allocation, ThrusterSet
from uvms_wbc.model.urdf_builder import ArmGeometry, build_uvms_urdf

__all__ = [
    "UVMS", "Allocation", "ArmGeometry", "Bounds", "ThrusterSet", "UVMSParameters", "build_elements",
    "build_uvms_urdf", "load_parameters", "load_uvms", "model_dir", "urdf_from_parameters",
]
