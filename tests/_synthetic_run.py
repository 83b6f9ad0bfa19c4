"""A synthetic run folder for tests that need one before the closed-loop simulator exists.

:func:`make_synthetic_run` writes ``RUN_DIR/run.h5`` with :class:`~uvms_wbc.sim.recorder.RunRecorder`, in the
layout the simulator will write (channels and attributes as in ``uvms_wbc.viz``'s docs). The motion is
kinematic, not simulated: from :meth:`Scene.default().initial_configuration` the vehicle translates and the
joints bend smoothly until the tool tip presses 1 cm into the wall near the target centre. Everything that
depends on the pose (``p_tool``, ``p_ee``, ``quat_ee``, the contact force, ``a_n``) is computed from the
default robot; the rest (torques, thrusts, the stack's bookkeeping) is plausible filler.

The stack follows the paper's S1 -> S2 insertion of L_f: S1 = {L_c, L_q, L_pn, L_ps, L_pr} until
``0.45 * duration``, then a transition of ``0.15 * duration`` (``alpha`` rising 0 -> 1, phase "insert"), then S2
with L_f at priority 1. While L_f is blended in, its ``level_position`` stays -1 (run files written before the
``blending`` status), or with ``blending_status`` it is recorded as the simulator now records it: status
``blending`` (3), its place in S2 and a residual. The task errors (``task_error``) are those of L_q, L_pn and
L_ps, decaying exponentially.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from uvms_wbc.model import UVMS
from uvms_wbc.scene import PAPER_S0, Scene
from uvms_wbc.sim.recorder import RunRecorder

LEVEL_NAMES = ["L_c", "L_f", "L_q", "L_pn", "L_ps", "L_pr"]
ERROR_TASKS = ["L_q", "L_pn", "L_ps"]                 # the task_error channel's columns
ERROR_UNITS = ["rad", "m", "m"]
TOLERANCES = [1e-2, 1e-3, 1e-3]
PHASE_NAMES = ["steady", "insert", "remove", "swap", "direct"]      # the simulator's
S_REF = np.array([0.86, 0.74, 0.3516])
QUAT_EE_REF = np.array([0.707, 0.0, 0.707, 0.0])     # (w, x, y, z), the paper's eta_eq*
FORCE_REF = 10.0                                    # [N]
PENETRATION = 0.01                                  # [m] final tool-tip depth into the wall
STIFFNESS, DAMPING = 1000.0, 300.0                  # [N/m], [N s/m] (paper Sec. 5)
JOINT_DELTA = np.deg2rad([10.0, 15.0, -10.0, 0.0, 20.0, 0.0])   # final joints minus the paper's q0 [rad]

SCENARIO_TOML = """[scenario]
name = "synthetic_fixed_contact"
duration = {duration}
controller = "{controller}"
"""


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _configurations(robot: UVMS, scene: Scene, t: np.ndarray, duration: float, lead: float = 0.0) -> np.ndarray:
    """(K, nq) configurations of the kinematic motion at times ``t + lead`` [s]."""
    q0 = scene.initial_configuration()
    joints0 = robot.joint_angles(q0)
    q_end = robot.configuration(position=q0[:3], joints=joints0 + JOINT_DELTA)
    n_I = scene.setup.wall_normal_I
    goal = scene.target.centroid_I.copy()
    goal += (scene.setup.wall_x_e + PENETRATION - float(n_I @ goal)) * n_I
    shift = goal - robot.tool_placement(q_end).translation
    out = np.empty((t.size, robot.nq))
    for k, tk in enumerate(t + lead):
        a = float(_smoothstep(np.array(tk / (0.8 * duration))))
        out[k] = robot.configuration(position=q0[:3] + a * shift, joints=joints0 + a * JOINT_DELTA)
    return out


def make_synthetic_run(run_dir: str | Path, *, duration: float = 6.0, dt: float = 0.01, complete: bool = True,
                       stop_at: float | None = None, controller: str = "cwbc", seed: int = 0,
                       force_ripple: float = 0.0, robot: UVMS | None = None, blending_status: bool = False,
                       scenario_name: str = "synthetic_fixed_contact") -> Path:
    """Write a synthetic run into ``run_dir`` and return the folder.

    Args:
        duration: the planned length [s]; dt: the recording period [s].
        complete: False marks the run as stopped early (``stop_reason`` says why).
        stop_at: when given, only the rows with ``t <= stop_at`` [s] are written (a run that stopped there).
        controller: the ``controller`` attribute; seed: the noise seed.
        force_ripple: amplitude [N] of a decaying 1.5 Hz oscillation added to the force after first contact
            (to tell runs apart in comparison plots).
        blending_status: record the blend of L_f with the ``blending`` status (as the simulator does).
        scenario_name: the ``scenario_name`` attribute (one of the paper's puts its figure numbers in titles).
    """
    run_dir = Path(run_dir)
    scene = Scene.default(robot=robot)
    robot = scene.robot
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    if stop_at is not None:
        t = t[t <= stop_at + 1e-12]
    qs = _configurations(robot, scene, t, duration)
    qs_ref = _configurations(robot, scene, t, duration, lead=0.3)
    n_I = scene.setup.wall_normal_I
    x_e = scene.setup.wall_x_e
    t_ins, t_full = 0.45 * duration, 0.60 * duration
    nl = len(LEVEL_NAMES)
    k_count = t.size

    tool = np.array([robot.tool_placement(q).translation for q in qs])
    tool_ref = np.array([robot.tool_placement(q).translation for q in qs_ref])
    ee = [robot.ee_placement(q) for q in qs]
    depth = tool @ n_I - x_e
    depth_rate = np.gradient(depth, dt) if k_count > 1 else np.zeros(k_count)
    force = np.where(depth > 0.0, np.maximum(STIFFNESS * depth + DAMPING * depth_rate, 0.0), 0.0)
    touching = np.flatnonzero(force > 0.0)
    if force_ripple and touching.size:
        dt_c = np.clip(t - t[touching[0]], 0.0, None)
        ripple = force_ripple * np.exp(-dt_c / 0.6) * np.sin(2.0 * np.pi * 1.5 * dt_c)
        force = np.where(t >= t[touching[0]], np.maximum(force + ripple, 0.0), force)
    vs = np.array([robot.difference(qs[k], qs[min(k + 1, k_count - 1)]) / dt for k in range(k_count)])
    if k_count > 1:
        vs[-1] = vs[-2]
    cam = [scene.mount.camera_pose(T) for T in ee]
    a_n = np.array([x_e - float(n_I @ T.translation) for T in cam])
    blend = 1.0 - np.exp(-t / (0.25 * duration))
    s = np.column_stack([PAPER_S0[0] + (S_REF[0] - PAPER_S0[0]) * blend,
                         PAPER_S0[1] + (S_REF[1] - PAPER_S0[1]) * blend, a_n])

    channels = {
        "t": ((), "f8"), "q": ((robot.nq,), "f8"), "v": ((robot.nv,), "f8"), "zeta_ref": ((robot.nv,), "f8"),
        "tau": ((robot.nv,), "f8"), "thrust": ((6,), "f8"), "s": ((3,), "f8"), "s_ref": ((3,), "f8"),
        "force_true": ((), "f8"), "force_measured": ((), "f8"), "force_ref": ((), "f8"), "alpha": ((), "f8"),
        "quat_ee": ((4,), "f8"), "quat_ee_ref": ((4,), "f8"), "p_tool": ((3,), "f8"), "p_tool_ref": ((3,), "f8"),
        "p_ee": ((3,), "f8"), "level_residual": ((nl,), "f8"), "level_status": ((nl,), "i1"),
        "level_position": ((nl,), "i1"), "phase": ((), "i1"), "solve_time": ((), "f8"),
        "task_error": ((len(ERROR_TASKS),), "f8"),
    }
    R_E_C = scene.mount.R_E_C
    quat_E_C = pin.Quaternion(R_E_C)
    cam_model = scene.camera
    attrs = {
        "scenario": SCENARIO_TOML.format(duration=duration, controller=controller),
        "scenario_name": scenario_name, "controller": controller, "seed": seed, "version": "0.1.0",
        "dt_plant": 1e-3, "dt_record": dt, "level_names": LEVEL_NAMES, "phase_names": PHASE_NAMES,
        "urdf": robot.urdf_text, "target_points_I": scene.target.points_I.tolist(),
        "wall_point_I": (x_e * n_I).tolist(), "wall_normal_I": n_I.tolist(),
        "camera": {"fx": cam_model.fx, "fy": cam_model.fy, "cx": cam_model.cx, "cy": cam_model.cy,
                   "width": cam_model.width, "height": cam_model.height},
        "camera_l_c_E": scene.mount.l_c_E.tolist(),
        "camera_quaternion_E_C": [quat_E_C.w, quat_E_C.x, quat_E_C.y, quat_E_C.z],
        "ee_frame": robot.ee_frame, "tool_frame": robot.tool_frame,
        "task_error_names": ERROR_TASKS, "task_error_units": ERROR_UNITS, "task_tolerances": TOLERANCES,
        "level_units": ["1/s", "m/s", "rad/s", "m/s", "m/s", "rad/s"],
        "events": [{"t": t_ins, "what": "L_f inserted (a_n below threshold): transition S1 -> S2"},
                   {"t": t_full, "what": "transition done: S2 active"}],
    }
    rec = RunRecorder(run_dir / "run.h5", channels, attrs, flush_every=100)
    for k, tk in enumerate(t):
        in_transition = t_ins <= tk < t_full
        inserted = tk >= t_full
        alpha = (tk - t_ins) / (t_full - t_ins) if in_transition else np.nan
        blending = in_transition and blending_status
        position = np.array([0, 1, 2, 3, 4, 5] if inserted or blending else [0, -1, 1, 2, 3, 4], dtype=np.int8)
        status = np.where(position >= 0, 0, -1).astype(np.int8)
        if blending:
            status[1] = 3
        if in_transition and 0.25 <= alpha < 0.45:
            status[2] = 1                                   # L_q solved inaccurately for a while
        residual = np.where(position >= 0, np.abs(rng.normal(0.0, 1e-3, nl)), np.nan)
        quat = pin.Quaternion(ee[k].rotation)
        phase = 1 if in_transition else 0
        rec.append(
            t=tk, q=qs[k], v=vs[k], zeta_ref=1.05 * vs[k] + rng.normal(0.0, 1e-3, robot.nv),
            tau=20.0 * np.sin(0.8 * tk + np.arange(robot.nv)), thrust=15.0 * np.cos(0.6 * tk + np.arange(6)),
            s=s[k], s_ref=S_REF, force_true=force[k], force_measured=force[k] + rng.normal(0.0, 0.3),
            force_ref=FORCE_REF, alpha=alpha, quat_ee=[quat.w, quat.x, quat.y, quat.z], quat_ee_ref=QUAT_EE_REF,
            p_tool=tool[k], p_tool_ref=tool_ref[k], p_ee=ee[k].translation, level_residual=residual,
            level_status=status, level_position=position, phase=phase,
            solve_time=2e-4 + 5e-5 * rng.random(),
            task_error=np.array([0.3, 0.1, 0.5]) * np.exp(-tk / np.array([0.8, 1.2, 2.0])) + 1e-5,
        )
    if complete:
        rec.close(True, "finished")
    else:
        rec.close(False, "synthetic: solver fallback")
    return run_dir
