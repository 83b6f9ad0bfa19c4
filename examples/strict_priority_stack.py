"""Strict priorities vs weights, and a smooth task insertion, on a 3-level toy stack.

zeta = (vx, vy, wz) [m/s, m/s, rad/s]. Three levels, highest first:
  L_lim  an inequality: |vx| <= 0.2 (a speed limit);
  L_goal an equality:   vx + vy = 1.0 (reach a point);
  L_rest an equality:   zeta = 0 (stay still), which conflicts with L_goal.
The weighted QP (OWBC) trades them off; the cascade (HWBC) meets L_lim and L_goal exactly and
uses what is left for L_rest. Then L_turn (wz = 0.5) enters below L_lim, smoothly (CWBC, 1 s
cosine ramp) and, for comparison, by a direct switch.

Run: python examples/strict_priority_stack.py
"""

import numpy as np

from uvms_wbc.solvers import Level, make_stack_solver, solve_hierarchy, solve_weighted

levels = {
    "L_lim": Level([[1.0, 0.0, 0.0]], [-0.2], [0.2], "L_lim"),
    "L_goal": Level.equality([[1.0, 1.0, 0.0]], [1.0], "L_goal"),
    "L_rest": Level.equality(np.eye(3), np.zeros(3), "L_rest"),
    "L_turn": Level.equality([[0.0, 0.0, 1.0]], [0.5], "L_turn"),
}
stack = [levels[k] for k in ("L_lim", "L_goal", "L_rest")]

weighted = solve_weighted(stack, [100.0, 10.0, 1.0])
strict = solve_hierarchy(stack)
print("                     zeta                   vx - 0.2   vx + vy - 1   |zeta|")
for label, z in (("weighted (100/10/1)", weighted), ("strict cascade     ", strict)):
    line = f"{label}  {np.array2string(z, precision=3):22s}  {z[0] - 0.2:+.1e}   {z[0] + z[1] - 1:+.1e}"
    print(f"{line}      {np.linalg.norm(z):.3f}")
print("(the cascade meets its rows to its 1e-8 feasibility tolerance)")

times = np.arange(0.0, 1.6, 0.01)  # [s], the simulator's clock
paths = {}
for direct in (False, True):  # the same requests to either stack solver: CWBC's or HWBC's
    ts = make_stack_solver("hwbc" if direct else "cwbc", ["L_lim", "L_goal", "L_rest"], n=3, activation="cosine")
    ts.add("L_turn", index=1, duration=1.0, t=0.2)
    paths[direct] = np.array([ts.step(t, levels).zeta for t in times])

print("\nL_turn enters at t = 0.2 s (index 1):")
for t in (0.0, 0.2, 0.45, 0.7, 0.95, 1.2, 1.5):
    k = round(t / 0.01)
    print(f"  t = {t:4.2f} s  CWBC wz = {paths[False][k, 2]:.3f}   direct wz = {paths[True][k, 2]:.3f}")
for direct, name in ((False, "CWBC smooth"), (True, "direct switch")):
    step = np.linalg.norm(np.diff(paths[direct], axis=0), axis=1).max()
    print(f"  largest change of zeta in one 10 ms step, {name}: {step:.4f}")
