"""The closed loop: plant (true model) + force sensor + task stack + whole-body solver + velocity controller.

Time is owned here. Per plant step ``k`` (``t = k dt``, 1 kHz by default), in this order:

1. at the control rate: the force sensor samples the true contact force (noise, optional low-pass);
2. at the stack rate: observation (kinematics, vision), scheduled events (the force task enters when
   ``a_n`` falls below the trigger; the contact changes at its time), whole-body solve -> ``zeta*``;
3. at the control rate: the velocity controller turns ``zeta*`` into ``tau`` (thrusters, saturation);
4. at the record rate: one row of the run file;
5. the plant steps under ``tau``, the contact wrench and the disturbance ``f_d(t)``.

A run stops early, with a :class:`SimulationError` naming why, on a non-finite state, a pose bound
exceeded (vehicle position box, roll/pitch, joint limits), a velocity beyond twice its bound, the target
lost from view, or a failed solve; the run file keeps every row recorded until then.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from uvms_wbc import __version__
from uvms_wbc.control import VelocityController, perturbed_model
from uvms_wbc.control.whole_body import WholeBodyController
from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.force_sensor import ForceSensor
from uvms_wbc.model import load_uvms
from uvms_wbc.scene import Scene
from uvms_wbc.sim.disturbance import paper_disturbance
from uvms_wbc.sim.metrics import force_metrics, rmse
from uvms_wbc.sim.plant import Plant
from uvms_wbc.sim.recorder import RunRecorder
from uvms_wbc.sim.scenario import TASK_NAMES, Scenario
from uvms_wbc.tasks import (
    FieldOfViewTask,
    JointLimitsTask,
    NormalForceTask,
    NormalMomentTask,
    OrientationTask,
    TangentialMomentsTask,
    VehicleAttitudeTask,
    quaternion_error,
)
from uvms_wbc.vision import TargetNotVisibleError

ZETA_DECIMALS = 10
PHASES = ("steady", "insert", "remove", "swap", "direct")
STATUS = {"solved": 0, "inaccurate": 1, "fallback": 2}


class SimulationError(UvmsWbcError):
    """A run stopped before its end (divergence, bound exceeded, target lost, failed solve)."""


@dataclass
class RunResult:
    run_dir: Path | None
    metrics: dict
    complete: bool
    stop_reason: str


def build_tasks(scenario: Scenario, scene: Scene) -> dict:
    """The paper's tasks (Table 2) with the scenario's references and gains."""
    g, cap = scenario.gains, scenario.max_rates
    rate = scenario.features_reference_rate if scenario.feedforward else None
    makers = {
        "L_c": lambda: FieldOfViewTask(scene.camera, buffer=scenario.fov_buffer, gain=g.get("L_c", 1.0)),
        "L_f": lambda: NormalForceTask(scenario.force_ref, gain=g["L_f"], max_rate=cap.get("L_f"),
                                      row=scenario.force_row),
        "L_q": lambda: OrientationTask(scenario.ee_quaternion_ref, gain=g["L_q"], max_rate=cap.get("L_q")),
        "L_pn": lambda: NormalMomentTask(float(scenario.features_ref[2]), gain=g["L_pn"], max_rate=cap.get("L_pn")),
        "L_ps": lambda: TangentialMomentsTask(lambda t: scenario.features_reference(t)[:2], gain=g["L_ps"],
                                              rate=(lambda t: rate(t)[:2]) if rate else None,
                                              max_rate=cap.get("L_ps")),
        "L_pr": lambda: VehicleAttitudeTask(scenario.attitude_ref, gain=g["L_pr"], max_rate=cap.get("L_pr")),
        "L_jl": lambda: JointLimitsTask(scene.robot.bounds, gain=g.get("L_jl", 1.0)),
    }
    names = list(scenario.initial_stack) + ([scenario.insert_task] if scenario.insert_task else [])
    return {name: makers[name]() for name in names}


class Simulation:
    """One run of a scenario with one controller (``owbc``, ``hwbc`` or ``cwbc``)."""

    def __init__(self, scenario: Scenario, controller: str | None = None, seed: int | None = None,
                 duration: float | None = None):
        self.scenario = sc = scenario
        self.controller = controller or sc.controller
        self.seed = sc.seed if seed is None else int(seed)
        self.duration = sc.duration if duration is None else float(duration)
        self.robot = load_uvms()
        self.model = perturbed_model(self.robot, sc.model_error, seed=self.seed)
        self.scene = Scene.default(self.robot, initial_features=sc.initial_features,
                                   initial_joints=sc.initial_joints)
        self.dt = 1.0 / sc.plant_rate
        self.every_control = round(sc.plant_rate / sc.control_rate)
        self.every_stack = round(sc.plant_rate / sc.stack_rate)
        self.every_record = round(sc.plant_rate / sc.record_rate)
        self.sensor = ForceSensor(snr_db=sc.snr_db, reference_force=sc.force_ref, seed=self.seed + 1,
                                  cutoff_hz=sc.force_filter_hz or None, dt=self.every_control * self.dt)
        self.tasks = build_tasks(sc, self.scene)
        self.level_names = [n for n in TASK_NAMES if n in self.tasks]
        b = self.robot.bounds
        self.wbc = WholeBodyController(self.tasks, sc.initial_stack, self.controller, n=self.robot.nv,
                                       bounds=(b.velocity_lower, b.velocity_upper), weights=sc.weights,
                                       transition_duration=sc.transition_duration, activation=sc.activation,
                                       velocity_cost=sc.velocity_cost,
                                       damping=sc.solver_damping)
        self.velocity = VelocityController(self.model, omega=sc.velocity_omega, omega_joints=sc.velocity_omega_joints,
                                           model_every=round(sc.control_rate / sc.velocity_model_rate))
        q0 = self.scene.initial_configuration()
        self.plant = Plant(self.robot, q0, np.zeros(self.robot.nv), sc.integrator,
                           thruster_lag=self.robot.thrusters.layout.time_constant if sc.thruster_lag is None
                           else sc.thruster_lag)
        # wall time by stage [s]: observation (kinematics, vision), solver (task levels + whole-body solve),
        # controller (velocity controller + allocation), integration (plant dynamics, contact, step)
        self.timing = {"model": 0.0, "solver": 0.0, "controller": 0.0, "integration": 0.0}

    # ------------------------------------------------------------------ run file layout
    def _channels(self) -> dict:
        r, L = self.robot, len(self.level_names)
        f8 = "f8"
        return {
            "t": ((), f8), "q": ((r.nq,), f8), "v": ((r.nv,), f8), "zeta_ref": ((r.nv,), f8),
            "tau": ((r.nv,), f8), "thrust": ((r.thrusters.count,), f8), "s": ((3,), f8), "s_ref": ((3,), f8),
            "force_true": ((), f8), "force_measured": ((), f8), "force_raw": ((), f8), "force_ref": ((), f8),
            "alpha": ((), f8),
            "quat_ee": ((4,), f8), "quat_ee_ref": ((4,), f8), "p_tool": ((3,), f8), "p_tool_ref": ((3,), f8),
            "p_ee": ((3,), f8), "level_residual": ((L,), f8), "level_status": ((L,), "i1"),
            "level_position": ((L,), "i1"), "phase": ((), "i1"),
        }

    def _attrs(self) -> dict:
        sc, scene = self.scenario, self.scene
        cam = scene.camera
        R = pin.Quaternion(scene.mount.R_E_C)
        return {
            "scenario": sc.source_text, "scenario_name": sc.name, "controller": self.controller, "seed": self.seed,
            "overrides": dict(sc.overrides),
            "version": __version__, "dt_plant": self.dt, "dt_record": self.every_record * self.dt,
            "duration": self.duration, "level_names": self.level_names, "phase_names": list(PHASES),
            "urdf": self.robot.urdf_text, "target_points_I": scene.target.points_I,
            "wall_point_I": scene.contact.point_I, "wall_normal_I": scene.contact.normal_I,
            "camera": {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy, "width": cam.width,
                       "height": cam.height},
            "camera_l_c_E": scene.mount.l_c_E, "camera_quaternion_E_C": [R.w, R.x, R.y, R.z],
            "ee_frame": self.robot.ee_frame, "tool_frame": self.robot.tool_frame,
            "world_frame": self.robot.params.world_frame,
        }

    def _tool_reference(self, s_ref: np.ndarray) -> np.ndarray:
        """Tool-tip position in I at which the camera would see ``s_ref`` with E at its reference attitude."""
        scene = self.scene
        offset = np.array([*scene.offset, 0.0])
        p_C = scene.target.centroid_I - scene.target.R_I_A @ (s_ref - offset)
        w, x, y, z = self.scenario.ee_quaternion_ref
        R_I_E = pin.Quaternion(w, x, y, z).toRotationMatrix()
        return p_C + R_I_E @ (scene.tool_tip_E - scene.mount.l_c_E)

    # ------------------------------------------------------------------ the loop
    def run(self, out_dir: str | Path | None = None, progress: bool = False) -> RunResult:
        """Run; with ``out_dir``, write ``run.h5`` and ``metrics.json`` there (incrementally)."""
        sc, scene, plant, robot = self.scenario, self.scene, self.plant, self.robot
        steps = round(self.duration / self.dt)
        out = Path(out_dir) if out_dir is not None else None
        recorder = RunRecorder(out / "run.h5", self._channels(), self._attrs()) if out else None
        self._memory: dict[str, list] = {k: [] for k in ("t", "force", "s", "s_ref", "quat", "eta", "residual")}
        events: list[dict] = []
        inserted = sc.insert_task is None
        changed = sc.contact_change is None
        t_insert = float("nan")
        zeta_ref = np.zeros(robot.nv)
        f_meas = 0.0
        wbc_out = None
        ctrl = None
        bar = _progress(steps, f"{sc.name}/{self.controller}") if progress else None
        wall_start = time.perf_counter()
        reason, complete = "finished", True
        try:
            for k in range(steps):
                t = k * self.dt
                q, v = plant.q, plant.v
                if not changed and t >= sc.contact_change.time:
                    c = sc.contact_change
                    c.apply(scene.contact)
                    events.append({"t": t, "what": f"contact change: x_e = {c.x_e} m, k_e = {c.stiffness} N/m"})
                    changed = True
                if k % self.every_control == 0:
                    f_true = scene.contact_force(q, v)
                    f_meas = float(self.sensor.measure(f_true))
                fresh = None                      # this step's observation, if the stack ran
                if k % self.every_stack == 0:
                    t0 = time.perf_counter()
                    try:
                        obs = scene.observe(q, v, f_meas)
                    except TargetNotVisibleError as exc:
                        raise SimulationError(f"t = {t:.3f} s: target lost from view: {exc}") from exc
                    t1 = time.perf_counter()
                    if not inserted and obs.s[2] < sc.insert_trigger_a_n:
                        self.wbc.add(sc.insert_task, sc.insert_index, t)
                        t_insert, inserted = t, True
                        events.append({"t": t, "what": f"insert {sc.insert_task} (a_n = {obs.s[2]:.4f} m)"})
                    fresh = obs
                    wbc_out = self.wbc.step(t, obs)
                    # quantized to 1e-10 (far below the solver's tolerance): vectorised kernels leave
                    # last-bit differences that depend on memory alignment, and a chaotic closed loop
                    # grows them; on this grid a seed reproduces its run file bit for bit
                    zeta_ref = np.round(wbc_out.zeta, ZETA_DECIMALS)
                    t2 = time.perf_counter()
                    self.timing["model"] += t1 - t0
                    self.timing["solver"] += t2 - t1
                if k % self.every_control == 0:
                    t0 = time.perf_counter()
                    ctrl = self.velocity.step(q, v, zeta_ref, self.every_control * self.dt)
                    self.timing["controller"] += time.perf_counter() - t0
                if k % self.every_record == 0:
                    self._record(recorder, t, q, v, zeta_ref, ctrl, f_true, f_meas, wbc_out, fresh)
                t0 = time.perf_counter()
                f_d = paper_disturbance(t, sc.disturbance_amplitude, sc.disturbance_frequency)
                plant.step(ctrl.tau, lambda robot, vv, f_d=f_d: scene.contact_wrench_from_data(robot, vv) + f_d,
                           self.dt)
                self.timing["integration"] += time.perf_counter() - t0
                self._check(t + self.dt, full=(k + 1) % self.every_stack == 0)
                if bar is not None and k % 100 == 0:
                    bar.update(min(100, steps - k))
        except UvmsWbcError as exc:     # a named failure: stop, keep the rows, say why
            complete, reason = False, str(exc)
            if isinstance(exc, SimulationError):
                raise
            raise SimulationError(f"t = {k * self.dt:.3f} s: {reason}") from exc
        except BaseException as exc:    # a bug or Ctrl-C: the file still says the run did not finish
            complete = False
            reason = "interrupted" if isinstance(exc, KeyboardInterrupt) else f"{type(exc).__name__}: {exc}"
            raise
        finally:
            if bar is not None:
                bar.close()
            wall = time.perf_counter() - wall_start
            metrics = self._metrics(t_insert, wall, events, complete, reason)
            if recorder is not None:
                recorder.set_attr("events", events)
                recorder.close(complete, reason)
                (out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=_json_default))
            self.metrics = metrics
        return RunResult(out, metrics, complete, reason)

    def _check(self, t: float, full: bool = True) -> None:
        """Divergence every step; the bounds (which need Euler angles) when ``full`` (at the stack rate)."""
        q, v = self.plant.q, self.plant.v
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise SimulationError(f"t = {t:.3f} s: the state is not finite (diverged)")
        if not full:
            return
        b = self.robot.bounds
        eta = self.robot.pose_vector(q)
        bad = [f"pose[{i}] = {eta[i]:.3f}" for i in np.flatnonzero((eta < b.pose_lower) | (eta > b.pose_upper))]
        bad += [f"velocity[{i}] = {v[i]:.3f}" for i in np.flatnonzero(np.abs(v) > 2.0 * b.velocity_upper)]
        if bad:
            raise SimulationError(f"t = {t:.3f} s: bounds exceeded: {', '.join(bad)}")

    def _record(self, recorder, t, q, v, zeta_ref, ctrl, f_true, f_meas, wbc_out, obs=None) -> None:
        """One row; ``obs`` is this step's observation when the stack ran (its kinematics are reused)."""
        robot, sc = self.robot, self.scenario
        ee = obs.T_I_E if obs is not None else robot.ee_placement(q)
        quat = pin.Quaternion(ee.rotation)
        s = obs.s if obs is not None else self.scene.features(q)
        eta = obs.eta if obs is not None else robot.pose_vector(q)
        s_ref = sc.features_reference(t)
        residual = np.full(len(self.level_names), np.nan)
        status = np.full(len(self.level_names), -1, dtype=np.int8)
        position = np.full(len(self.level_names), -1, dtype=np.int8)
        if wbc_out is not None:
            reports = {}
            if wbc_out.diagnostics is not None:
                reports = {lv.name: lv for lv in wbc_out.diagnostics.levels}
            fallback = bool(getattr(wbc_out.diagnostics, "fallback", False))
            for i, name in enumerate(self.level_names):
                if name not in wbc_out.active:
                    continue
                level = wbc_out.levels[name]
                w = (level.J * zeta_ref).sum(axis=1)      # not BLAS: bit-identical from run to run
                residual[i] = float(np.linalg.norm(w - np.clip(w, level.lower, level.upper)))
                position[i] = wbc_out.active.index(name)
                rep = reports.get(name)
                status[i] = STATUS["fallback"] if fallback else STATUS.get(rep.status if rep else "solved", 0)
        tip = robot.tool_placement(q).translation
        self._memory["t"].append(t)
        self._memory["force"].append(f_true)
        self._memory["s"].append(s)
        self._memory["s_ref"].append(s_ref)
        self._memory["quat"].append(quaternion_error(sc.ee_quaternion_ref, ee.rotation))
        self._memory["eta"].append(eta[3:5])
        self._memory["residual"].append(residual)
        if recorder is None:
            return
        recorder.append(
            t=t, q=q, v=v, zeta_ref=zeta_ref, tau=ctrl.tau, thrust=ctrl.thrust, s=s, s_ref=s_ref,
            force_true=f_true, force_measured=f_meas, force_raw=self.sensor.raw, force_ref=sc.force_ref,
            alpha=wbc_out.alpha if wbc_out is not None else np.nan, quat_ee=[quat.w, quat.x, quat.y, quat.z],
            quat_ee_ref=sc.ee_quaternion_ref, p_tool=tip, p_tool_ref=self._tool_reference(s_ref),
            p_ee=ee.translation, level_residual=residual, level_status=status, level_position=position,
            phase=PHASES.index(wbc_out.phase) if wbc_out is not None and wbc_out.phase in PHASES else 0,
        )

    def _metrics(self, t_insert: float, wall: float, events: list, complete: bool, reason: str) -> dict:
        sc, m = self.scenario, self._memory
        t = np.array(m["t"])
        out: dict = {"scenario": sc.name, "overrides": dict(sc.overrides),
                     "controller": self.controller, "seed": self.seed,
                     "complete": complete, "stop_reason": reason, "duration": float(t[-1]) if t.size else 0.0,
                     "wall_time": wall, "real_time_factor": (float(t[-1]) / wall) if t.size and wall > 0 else 0.0,
                     "events": events, "timing": dict(self.timing)}
        if t.size == 0:
            return out
        force = np.array(m["force"])
        if np.isfinite(t_insert):
            t_end = sc.contact_change.time if sc.contact_change is not None else None
            out["force"] = force_metrics(t, force, sc.force_ref, t_insert, t_end=t_end)
        last = t >= t[-1] - 2.0
        out["force_mean_last_2s"] = float(force[last].mean())
        s, s_ref = np.array(m["s"]), np.array(m["s_ref"])
        out["task_rmse"] = {
            "L_ps": rmse(np.linalg.norm(s[:, :2] - s_ref[:, :2], axis=1)),
            "L_q": rmse(np.linalg.norm(np.array(m["quat"]), axis=1)),
            "L_pr": rmse(np.linalg.norm(np.array(m["eta"]), axis=1)),
            "L_pn_before_insert": rmse((s[:, 2] - s_ref[:, 2])[t < t_insert]) if np.isfinite(t_insert) else
            rmse(s[:, 2] - s_ref[:, 2]),
        }
        if sc.contact_change is not None and np.isfinite(t_insert):
            tc = sc.contact_change.time
            after = force_metrics(t, force, sc.force_ref, tc)
            out["contact_change"] = {
                "time": tc,
                "recovery_time": after["settling_time"],
                "recovery_time_smoothed": after["settling_time_smoothed"],
                "peak_force": float(force[t >= tc].max()) if np.any(t >= tc) else float("nan"),
                "rmse_after": after["rmse"],
            }
        res = np.array(m["residual"])
        out["max_residual"] = {name: float(np.nanmax(res[:, i])) if np.any(np.isfinite(res[:, i])) else None
                               for i, name in enumerate(self.level_names)}
        return out


def _json_default(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.floating | np.integer):
        return x.item()
    raise TypeError(type(x).__name__)


def _progress(total: int, label: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="step", unit_scale=True, leave=False)

