"""Features and contact force along a straight approach of the UVMS to the wall.

    python examples/approach_wall.py

The vehicle surges along the wall's normal at 0.05 m/s from the paper's start; the arm holds q0.
a_n (the camera's distance to the wall) falls one for one with the advance; once the tool tip passes the
wall the spring-damper law (9) gives f = k_e x + b_e x_dot.
"""

import numpy as np

from uvms_wbc import Scene

scene = Scene.default()
q0 = scene.initial_configuration()
speed = 0.05                      # [m/s] surge
v = np.zeros(scene.robot.nv)
v[0] = speed
print(" advance [m]    x_n      y_n      a_n    tip x [m]  force [N]")
for advance in np.linspace(0.0, 0.2, 11):
    q = q0.copy()
    q[0] += advance
    s = scene.features(q)
    tip, _ = scene.tool_state(q, v)
    force = scene.contact_force(q, v)
    print(f"  {advance:8.3f}   {s[0]:6.3f}   {s[1]:6.3f}   {s[2]:6.3f}   {tip[0]:8.4f}  {force:8.2f}")
