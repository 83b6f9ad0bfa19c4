"""The paper's camera observation in numpy, as :meth:`uvms_wbc.scene.Scene.extend` computed it before the
compiled :class:`uvms_wbc._sim.CameraObserver` took it over: the oracle the compiled one is checked against."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from uvms_wbc.observation import VisionForceObservation
from uvms_wbc.vision.features import seen_features
from uvms_wbc.vision.image_points import point_interaction


def python_extend(scene, base, force: float | None = None) -> VisionForceObservation:
    """``scene.extend(base, force)`` computed in numpy (the same refusals, raised by ``seen_features``)."""
    T_I_E = base.T_I_E
    R_I_E = T_I_E.rotation
    R_I_C = R_I_E @ scene._R_E_C
    p_I_C = T_I_E.translation + R_I_E @ scene._l_c_E
    J_c = scene._Jc @ base.J_m_E
    s, xy, P_C, R_A_C = seen_features(R_I_C, p_I_C, scene.target, scene.camera, scene.a_star, scene.z_star,
                                      scene._offset())
    L = np.zeros((3, 6))                     # L_a J_c^a = [-R_A_C, 0]
    L[:, :3] = -R_A_C
    J_sa = L @ J_c
    J_image = point_interaction(xy, P_C[:, 2]) @ J_c
    J_tool_n = (scene.contact.normal_I @ base.jacobian(scene.robot.tool_frame_id)[:3])[None, :]
    if force is None:
        force = scene.contact_force(base.q, base.v)
    return VisionForceObservation(base, T_I_C=pin.SE3(R_I_C, p_I_C), s=s, J_sa=J_sa, image_xy=xy, J_image=J_image,
                                  force=force, J_tool_n=J_tool_n)
