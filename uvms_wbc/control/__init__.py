"""Control: the whole-body controllers (OWBC, HWBC, CWBC) and the dynamic velocity controller."""

from uvms_wbc.control.model_error import perturbed_model
from uvms_wbc.control.velocity_controller import ControlOutput, VelocityController

__all__ = ["ControlOutput", "VelocityController", "perturbed_model"]
