"""Release the UVMS with an initial velocity and no control; print its energy as damping takes it.

    python examples/free_decay.py
"""

from uvms_wbc import load_uvms
from uvms_wbc.sim import default_initial_state, free_decay

robot = load_uvms()
q, v = default_initial_state(robot)
trace = free_decay(robot, q, v, duration=2.0)
print("t [s]   kinetic [J]   potential [J]   total [J]")
for t, ke, pe in zip(trace.t, trace.kinetic, trace.potential, strict=True):
    print(f"{t:5.2f} {ke:13.4f} {pe:15.4f} {ke + pe:11.4f}")

# Without damping and friction the same motion keeps its energy: the check on the added-mass Coriolis terms.
ideal = robot.with_options(damping=False, friction=False)
ideal_trace = free_decay(ideal, q, v, duration=2.0)
drift = abs(ideal_trace.total[-1] - ideal_trace.total[0])
print(f"\nno dissipation: total energy drift over 2 s = {drift:.2e} J")
