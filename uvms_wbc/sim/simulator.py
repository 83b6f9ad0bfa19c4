"""The closed loop: plant (true model) + task stack + whole-body solver + velocity controller, on any UVMS,
and, when a task needs it, the paper's set-up (camera, target, wall, force sensor).

Time is owned here. Per plant step ``k`` (``t = k dt``, 1 kHz by default), in this order:

1. at the control rate (vision/force set-up): the force sensor samples the true contact force (noise, optional
   low-pass);
2. at the stack rate: observation (kinematics; vision and force only when a task needs them), the stack's
   scheduled events (``[[stack.events]]``: at their time or when their signal crosses its threshold, in the
   order listed; the contact change at its time), whole-body solve -> ``zeta*``;
3. at the control rate: the velocity controller turns ``zeta*`` into ``tau`` (thrusters, saturation);
4. at the record rate: one row of the run file (and of :attr:`RunResult.arrays`);
5. the plant steps under ``tau``, the contact wrench and the disturbance ``f_d(t)``.

A vehicle whose thrusters do not span all six axes gets a top-priority level ``U^T zeta[:6] = 0`` (``U``:
:attr:`~uvms_wbc.model.ThrusterSet.unactuated_basis`, see
:class:`~uvms_wbc.control.whole_body.WholeBodyController`): the stack never asks for motion the thrusters cannot
produce, and those axes are left to the restoring forces. A fully actuated vehicle gets no such level.

A run stops early, with a :class:`SimulationError` naming why, on a non-finite state, a pose bound
exceeded (vehicle position box, roll/pitch, joint limits), a velocity beyond twice its bound, the target
lost from view, or a failed solve; the run file keeps every row recorded until then.
"""

from __future__ import annotations

import contextlib
import functools
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from uvms_wbc import _sim, strict_json
from uvms_wbc._version import __version__
from uvms_wbc.contact import ContactPlane
from uvms_wbc.control import VelocityController, perturbed_model
from uvms_wbc.control.modes import mode as as_mode
from uvms_wbc.control.whole_body import ACTUATION, WholeBodyController
from uvms_wbc.exceptions import ParameterError, ThrusterAllocationError, UvmsWbcError
from uvms_wbc.force_sensor import ForceSensor
from uvms_wbc.model import UVMS, load_uvms
from uvms_wbc.observation import KinematicObservation, KinematicObserver
from uvms_wbc.scene import Scene
from uvms_wbc.sim.interrupts import interrupts_deferred
from uvms_wbc.sim.metrics import force_metrics, rmse
from uvms_wbc.sim.plant import Plant
from uvms_wbc.sim.recorder import RunFileWriteError, RunRecorder
from uvms_wbc.sim.scenario import Event, Scenario
from uvms_wbc.small_arrays import norm
from uvms_wbc.tasks import Task, TaskContext
from uvms_wbc.vision import TargetNotVisibleError

ZETA_DECIMALS = 10
PHASES = ("steady", "insert", "remove", "swap", "direct")
STATUS = {"solved": 0, "inaccurate": 1, "fallback": 2}
_NO_DRAWS = np.zeros(0)
_NAN3 = np.full(3, np.nan)


class SimulationError(UvmsWbcError):
    """A run stopped before its end (divergence, bound exceeded, target lost, failed solve)."""


@dataclass
class RunResult:
    """A run's outcome: its folder (``None`` without one), metrics, whether it finished, and every recorded
    channel as a numpy array (``arrays["t"]``, ``arrays["q"]``, ``arrays["zeta_ref"]``, ...; one row per record
    step, as in ``run.h5``)."""

    run_dir: Path | None
    metrics: dict
    complete: bool
    stop_reason: str
    arrays: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def data(self) -> dict[str, np.ndarray]:
        """The recorded channels by name (the same dict as :attr:`arrays`)."""
        return self.arrays


def load_robot(scenario: Scenario) -> UVMS:
    """The scenario's robot: ``[model]`` urdf and params (the paper's UVMS when none is given)."""
    return load_uvms(scenario.model.urdf, scenario.model.params)


def build_tasks(scenario: Scenario, robot: UVMS, scene=None) -> dict[str, Task]:
    """The tasks the scenario's stack uses, by name, made by their registered classes from their keys. ``scene``
    (the paper's set-up) is a function that returns it, called only if a task needs it."""
    context = TaskContext(robot, scene if scene is not None else (lambda: None))
    where = scenario.source.name if scenario.source else scenario.name
    out = {}
    for spec in scenario.used_tasks:
        try:
            out[spec.name] = spec.cls.build(context, name=spec.name, gain=spec.gain, max_rate=spec.max_rate,
                                            **spec.values)
        except UvmsWbcError as exc:
            raise ParameterError(f"{where}.tasks '{spec.name}' ({spec.type}): {exc}") from exc
    return out


class Simulation:
    """One run of a scenario with one controller (``owbc``, ``hwbc`` or ``cwbc``).

    ``robot``: the UVMS to simulate (default: the scenario's ``[model]``). ``seed`` and ``duration`` override
    the scenario's.
    """

    def __init__(self, scenario: Scenario, controller: str | None = None, seed: int | None = None,
                 duration: float | None = None, *, robot: UVMS | None = None):
        self.scenario = sc = scenario
        self.controller = as_mode(controller or sc.controller).value
        self.seed = sc.seed if seed is None else int(seed)
        self.duration = sc.duration if duration is None else float(duration)
        self.robot = robot if robot is not None else load_robot(sc)
        self.model = perturbed_model(self.robot, sc.plant.model_error, seed=self.seed)
        self.scene = self._make_scene() if sc.needs_vision else None
        rates = sc.rates
        self.dt = 1.0 / rates.plant
        self.every_control = round(rates.plant / rates.control)
        self.every_stack = round(rates.plant / rates.stack)
        self.every_record = round(rates.plant / rates.record)
        self.tasks = build_tasks(sc, self.robot, lambda: self.scene)
        self._force_task = next((t.name for t in sc.used_tasks if t.type == "normal_force"), None)
        self.force_ref = float(sc.task(self._force_task).values["force"]) if self._force_task else float("nan")
        self.sensor = None
        if self.scene is not None:
            # the SNR refers to f* (the paper's): 10 N when no force task sets one
            reference = self.force_ref if self._force_task else 10.0
            self.sensor = ForceSensor(snr_db=sc.plant.snr_db, reference_force=reference, seed=self.seed + 1,
                                      cutoff_hz=sc.plant.force_filter_hz or None, dt=self.every_control * self.dt)
        b = self.robot.bounds
        thrusters = self.robot.thrusters
        self.wbc = WholeBodyController(self.tasks, sc.stack.initial, self.controller, n=self.robot.nv,
                                       bounds=(b.velocity_lower, b.velocity_upper), weights=sc.weights,
                                       transition_duration=sc.stack.transition_duration,
                                       activation=sc.stack.activation, velocity_cost=sc.stack.velocity_cost,
                                       actuation=thrusters.unactuated_basis if thrusters is not None else None,
                                       damping=sc.stack.solver_damping)
        self.level_names = ([ACTUATION] if self.wbc.has_actuation_level else []) + list(self.tasks)
        vc = sc.velocity_controller
        model_rate = vc.model_rate if vc.model_rate is not None else rates.control
        self.velocity = VelocityController(self.model, omega=vc.omega, omega_joints=vc.omega_joints,
                                           model_every=round(rates.control / model_rate))
        self._observer = KinematicObserver(self.robot)
        q0 = self._initial_configuration()
        lag = sc.plant.thruster_lag
        if lag is None:
            lag = thrusters.layout.time_constant if thrusters is not None else 0.0
        self.plant = Plant(self.robot, q0, np.zeros(self.robot.nv), rates.integrator, thruster_lag=lag)
        # wall time by stage [s]: observation (kinematics, vision), solver (task levels + whole-body solve),
        # controller (velocity controller + allocation), integration (plant dynamics, contact, step), sensor
        # (true contact force + noise + filter), record (the rows, the bounds check)
        self._unit_reference: tuple[np.ndarray, np.ndarray] | None = None   # (E's reference, normalised)
        self._tool_lever_I: tuple[np.ndarray, np.ndarray] | None = None     # (that, the tool lever in I)
        self._offset3: tuple[object, np.ndarray] | None = None              # (scene.offset, as a 3-vector)
        self.timing = {"model": 0.0, "solver": 0.0, "controller": 0.0, "integration": 0.0, "sensor": 0.0,
                       "record": 0.0}

    # ------------------------------------------------------------------ set-up
    def _make_scene(self) -> Scene:
        ini = self.scenario.initial
        joints = ini.joints if ini.joints is not None else np.zeros(self.robot.n_joints)
        return Scene.default(self.robot, vision=self.scenario.model.vision, initial_features=ini.features,
                             initial_joints=joints)

    def _initial_configuration(self) -> np.ndarray:
        if self.scene is not None:
            return self.scene.initial_configuration()
        ini, r = self.scenario.initial, self.robot
        joints = ini.joints if ini.joints is not None else np.zeros(r.n_joints)
        if joints.size != r.n_joints:
            raise ParameterError(f"{self._where}.initial.joints: {joints.size} angles for a robot with "
                                 f"{r.n_joints} joints")
        return r.configuration(position=ini.position, rpy=ini.rpy, joints=joints)

    @property
    def _where(self) -> str:
        return self.scenario.source.name if self.scenario.source else self.scenario.name

    def observe(self, q, v, force: float | None = None) -> KinematicObservation:
        """The observation the tasks read: kinematic, or the paper's vision/force one when the set-up exists."""
        base = self._observer.observe(q, v)
        return base if self.scene is None else self.scene.extend(base, force)

    # ------------------------------------------------------------------ run file layout
    def _channels(self) -> dict:
        r, L = self.robot, len(self.level_names)
        f8 = "f8"
        count = r.thrusters.count if r.thrusters is not None else 0
        out = {
            "t": ((), f8), "q": ((r.nq,), f8), "v": ((r.nv,), f8), "zeta_ref": ((r.nv,), f8),
            "tau": ((r.nv,), f8), "thrust": ((count,), f8), "alpha": ((), f8),
            "quat_ee": ((4,), f8), "p_ee": ((3,), f8), "level_residual": ((L,), f8), "level_status": ((L,), "i1"),
            "level_position": ((L,), "i1"), "phase": ((), "i1"),
        }
        if self.scene is not None:
            out.update({"s": ((3,), f8), "s_ref": ((3,), f8), "force_true": ((), f8), "force_measured": ((), f8),
                        "force_raw": ((), f8), "force_ref": ((), f8), "quat_ee_ref": ((4,), f8), "p_tool": ((3,), f8),
                        "p_tool_ref": ((3,), f8)})
        return out

    def _attrs(self) -> dict:
        sc, scene, robot = self.scenario, self.scene, self.robot
        out = {
            "scenario": sc.source_text, "scenario_name": sc.name, "controller": self.controller, "seed": self.seed,
            "overrides": dict(sc.overrides),
            "version": __version__, "dt_plant": self.dt, "dt_record": self.every_record * self.dt,
            "duration": self.duration, "level_names": self.level_names, "phase_names": list(PHASES),
            "urdf": robot.urdf_text, "ee_frame": robot.ee_frame, "world_frame": robot.params.world_frame,
        }
        if robot.tool_frame is not None:
            out["tool_frame"] = robot.tool_frame
        if scene is not None:
            cam = scene.camera
            R = pin.Quaternion(scene.mount.R_E_C)
            out.update({
                "target_points_I": scene.target.points_I, "wall_point_I": scene.contact.point_I,
                "wall_normal_I": scene.contact.normal_I,
                "camera": {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy, "width": cam.width,
                           "height": cam.height},
                "camera_l_c_E": scene.mount.l_c_E, "camera_quaternion_E_C": [R.w, R.x, R.y, R.z],
            })
        return out

    @functools.cached_property
    def _reference_tasks(self) -> tuple[Task | None, Task | None, Task | None]:
        """The first tangential-moments, normal-moment and end-effector orientation tasks (``None`` where the
        stack has none): the record's references come from them."""
        def first(kind: str) -> Task | None:
            return next((task for task in self.tasks.values() if type(task).type_name == kind), None)

        return first("tangential_moments"), first("normal_moment"), first("ee_orientation")

    def _features_reference(self, t: float) -> np.ndarray:
        """``s*(t)``: the tangential task's reference and the normal-moment task's a_n* (NaN where absent)."""
        out = _NAN3.copy()
        tangential, normal, _ = self._reference_tasks
        if tangential is not None:
            out[:2] = tangential.reference(t)
        if normal is not None:
            out[2] = normal.reference(t)[0]
        return out

    def _ee_quaternion_reference(self, t: float) -> np.ndarray:
        """The end-effector orientation task's reference at ``t``, normalised (NaN without the task); the same
        array again while the task's reference is the same array (a constant one)."""
        task = self._reference_tasks[2]
        if task is None:
            return np.full(4, np.nan)
        ref = task.reference(t)
        kept = self._unit_reference
        if kept is None or kept[0] is not ref:
            unit = ref / norm(ref)
            unit.setflags(write=False)
            kept = self._unit_reference = (ref, unit)
        return kept[1]

    @functools.cached_property
    def _tool_lever_E(self) -> np.ndarray:
        """The tool tip seen from the camera's origin, in E [m] (both fixed on E)."""
        return self.scene.tool_tip_E - self.scene.mount.l_c_E

    def _tool_reference(self, s_ref: np.ndarray, quat_ref: np.ndarray) -> np.ndarray:
        """Tool-tip position in I at which the camera would see ``s_ref`` with E at its reference attitude."""
        w, x, y, z = quat_ref.tolist()
        if not math.isfinite(w + x + y + z):      # a NaN or an infinity in the quaternion (no task sets it)
            return np.full(3, np.nan)
        scene = self.scene
        offset = scene.offset
        kept = self._offset3
        if kept is None or kept[0] is not offset:          # (x_n, y_n) offset as a 3-vector, made once per offset
            kept = self._offset3 = (offset, np.array([offset[0], offset[1], 0.0]))
        p_C = scene.target.centroid_I - scene.target.R_I_A @ (s_ref - kept[1])
        kept = self._tool_lever_I
        if kept is None or kept[0] is not quat_ref:       # the lever in I, again while the reference stays
            R_I_E = pin.Quaternion(w, x, y, z).toRotationMatrix()
            kept = self._tool_lever_I = (quat_ref, R_I_E @ self._tool_lever_E)
        return p_C + kept[1]

    # ------------------------------------------------------------------ events
    def _signal(self, event: Event, obs: KinematicObservation, t: float) -> float:
        name = event.when.signal
        if name.endswith(".error"):
            return norm(self.tasks[name[: -len(".error")]].error(obs, t))
        if name == "force":
            return float(obs.force)
        return float(obs.s[("x_n", "y_n", "a_n").index(name)])

    def _due(self, event: Event, obs: KinematicObservation, t: float) -> tuple[bool, str]:
        if event.at is not None and t < event.at - 1e-9:
            return False, ""
        if event.when is None:
            return True, ""
        value = self._signal(event, obs, t)
        if not event.when.holds(value):
            return False, ""                # (the detail is only read for an event that is due)
        unit = {"a_n": " m", "x_n": " m", "y_n": " m", "force": " N"}.get(event.when.signal, "")
        return True, f" ({event.when.signal} = {value:.4f}{unit})"

    def _apply(self, event: Event, t: float) -> None:
        if event.action == "add":
            self.wbc.add(event.tasks[0], event.index, t, event.duration)
        elif event.action == "remove":
            self.wbc.remove(event.tasks[0], t, event.duration)
        else:
            self.wbc.swap(event.tasks[0], event.tasks[1], t, event.duration)

    # ------------------------------------------------------------------ the loop
    def _inner_loop(self) -> _sim.InnerLoop:
        """The compiled steps between two stack updates, on the plant's and the velocity controller's cores."""
        A, w = self.scenario.plant.disturbance
        loop = _sim.InnerLoop(self.plant.core, self.velocity.core, self.dt, self.every_control, self.every_record,
                              float(A), float(w))
        b = self.robot.bounds
        loop.set_bounds(b.pose_lower, b.pose_upper, 2.0 * b.velocity_upper)      # what _check tests
        if self.scene is not None:
            c = self.scene.contact
            self.plant.core.set_contact(True, c.point_I, c.normal_I, c.stiffness, c.damping)
            s = self.sensor
            loop.set_sensor(True, s.noise_std, s.alpha is not None, s.alpha or 0.0)
        return loop

    def _contact_change_step(self, steps: int) -> int:
        """The first step ``k`` with ``k dt >= `` the contact change's time (-1: none within the run)."""
        time_ = self.scenario.contact_change.time
        k = max(0, math.ceil(time_ / self.dt) - 1)
        while k > 0 and (k - 1) * self.dt >= time_:
            k -= 1
        while k < steps and k * self.dt < time_:
            k += 1
        return k if k < steps else -1

    def _noise(self, first: int, last: int) -> np.ndarray:
        """The sensor's noise draws for its samples at the control steps ``first`` .. ``last`` (inclusive)."""
        if self.sensor is None or last < first:
            return _NO_DRAWS
        ec = self.every_control
        count = last // ec - (first - 1) // ec if first > 0 else last // ec + 1
        return self.sensor.standard_normals(count)

    def run(self, out_dir: str | Path | None = None, progress: bool = False) -> RunResult:
        """Run; with ``out_dir``, write ``run.h5`` and ``metrics.json`` there (incrementally). The result holds
        every recorded channel as arrays either way.

        Between two stack updates the plant steps run compiled, as one call (:class:`uvms_wbc._sim.InnerLoop`:
        force sensor samples, velocity controller with allocation, plant steps with the contact and ``f_d(t)``,
        the finiteness check, the rows to record); the stack step, the events, the bounds check and the recording
        are Python's, at the stack rate (the bounds are tested in the call, :meth:`_check` names a bound exceeded)."""
        sc, scene, plant, robot = self.scenario, self.scene, self.plant, self.robot
        steps = round(self.duration / self.dt)
        out = Path(out_dir) if out_dir is not None else None
        recorder = RunRecorder(out / "run.h5", self._channels(), self._attrs()) if out else None
        self._start_rows(steps)
        events: list[dict] = []
        pending = list(sc.stack.events)
        t_insert = 0.0 if self._force_task in sc.stack.initial else float("nan")
        zeta_ref = np.zeros(robot.nv)
        wbc_out = None
        loop = self._inner_loop()
        change = sc.contact_change if scene is not None else None
        if change is not None:
            after = ContactPlane(scene.contact.point_I, scene.contact.normal_I, scene.contact.stiffness,
                                 scene.contact.damping)
            change.apply(after)
            loop.schedule_contact_change(self._contact_change_step(steps), after.point_I, after.stiffness,
                                         after.damping)
        bar = _progress(steps, f"{sc.name}/{self.controller}") if progress else None
        wall_start = time.perf_counter()
        reason, complete = "finished", True
        k = 0
        try:
            if steps > 0 and loop.begin_step(0, self._noise(0, 0)):
                self._contact_changed(0, events)
            for k0 in range(0, steps, self.every_stack):
                k = k0
                t = k0 * self.dt
                q, v = plant.q, plant.v
                f_meas = loop.force[1]
                obs, wbc_out, zeta_ref, force_added = self._stack_step(t, q, v, f_meas, pending, events)
                if force_added and np.isnan(t_insert):
                    t_insert = t
                k1 = min(k0 + self.every_stack, steps)
                full = k1 % self.every_stack == 0          # the bounds at the stack rate, as _check
                block = loop.advance(k0, k1, steps, zeta_ref, self._noise(k0 + 1, min(k1, steps - 1)), full)
                t3 = time.perf_counter()
                self.timing["controller"] += block["controller_s"]
                self.timing["integration"] += block["plant_s"]
                self.timing["sensor"] += block["sensor_s"]
                for i, kr in enumerate(block["steps"]):
                    self._record(recorder, int(kr) * self.dt, block["q"][i], block["v"][i], zeta_ref,
                                 block["tau"][i], block["thrust"][i], float(block["force_true"][i]),
                                 float(block["force_measured"][i]), float(block["force_raw"][i]), wbc_out,
                                 obs if kr == k0 else None)
                if block["contact_change"] >= 0:
                    self._contact_changed(int(block["contact_change"]), events)
                if block["status"] == 1:
                    k = int(block["next_step"]) - 1
                    raise SimulationError(f"t = {k * self.dt + self.dt:.3f} s: the state is not finite (diverged)")
                if block["status"] == 2:
                    k = int(block["next_step"])
                    raise ThrusterAllocationError("thrust allocation did not converge")
                if block["status"] == 3:               # a bound exceeded: _check names it
                    self._check((k1 - 1) * self.dt + self.dt)
                self.timing["record"] += time.perf_counter() - t3
                if bar is not None:
                    bar.update(k1 - k0)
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
            with interrupts_deferred():       # a Ctrl-C now waits until the run file and metrics are written
                if bar is not None:
                    bar.close()
                wall = time.perf_counter() - wall_start
                metrics = self._metrics(t_insert, wall, events, complete, reason)
                if recorder is not None:
                    self._close_run_file(recorder, events, complete, reason)
                    (out / "metrics.json").write_text(strict_json.dumps(metrics, indent=2))
                self.metrics = metrics
                self.arrays = self._recorded_arrays()
        return RunResult(out, metrics, complete, reason, self.arrays)

    def _stack_step(self, t: float, q: np.ndarray, v: np.ndarray, f_meas: float, pending: list[Event],
                    events: list[dict]) -> tuple[KinematicObservation, object, np.ndarray, bool]:
        """The stack-rate work at ``t``: observe, apply the scheduled events that are due (popped from
        ``pending``, logged in ``events``), solve. Returns the observation, the whole-body output, ``zeta*``
        quantized and whether the force task was added now."""
        t0 = time.perf_counter()
        try:
            obs = self.observe(q, v, f_meas)
        except TargetNotVisibleError as exc:
            raise SimulationError(f"t = {t:.3f} s: target lost from view: {exc}") from exc
        t1 = time.perf_counter()
        force_added = False
        while pending:
            due, detail = self._due(pending[0], obs, t)
            if not due:
                break
            event = pending.pop(0)
            self._apply(event, t)
            force_added |= event.action == "add" and event.tasks[0] == self._force_task
            events.append({"t": t, "what": event.label + detail})
        wbc_out = self.wbc.step(t, obs)
        # quantized to 1e-10 (far below the solver's tolerance): vectorised kernels leave last-bit differences
        # that depend on memory alignment, and a chaotic closed loop grows them; on this grid a seed reproduces
        # its run file bit for bit
        zeta_ref = wbc_out.zeta.round(ZETA_DECIMALS)      # (np.round without its Python wrapper)
        t2 = time.perf_counter()
        self.timing["model"] += t1 - t0
        self.timing["solver"] += t2 - t1
        return obs, wbc_out, zeta_ref, force_added

    def _contact_changed(self, k: int, events: list[dict]) -> None:
        """The compiled loop changed the contact at the start of step ``k``: the scene's wall follows."""
        c = self.scenario.contact_change
        c.apply(self.scene.contact)
        events.append({"t": k * self.dt, "what": f"contact change: x_e = {c.x_e} m, k_e = {c.stiffness} N/m"})

    def _check(self, t: float, full: bool = True) -> None:
        """Divergence every step; the bounds (which need Euler angles) when ``full`` (at the stack rate)."""
        q, v = self.plant.q, self.plant.v
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise SimulationError(f"t = {t:.3f} s: the state is not finite (diverged)")
        if not full:
            return
        b = self.robot.bounds
        eta = self.robot.pose_vector(q)
        out = (eta < b.pose_lower) | (eta > b.pose_upper)
        fast = np.abs(v) > 2.0 * b.velocity_upper
        if not (out.any() or fast.any()):
            return
        bad = [f"pose[{i}] = {eta[i]:.3f}" for i in np.flatnonzero(out)]
        bad += [f"velocity[{i}] = {v[i]:.3f}" for i in np.flatnonzero(fast)]
        if bad:
            raise SimulationError(f"t = {t:.3f} s: bounds exceeded: {', '.join(bad)}")

    def _start_rows(self, steps: int) -> None:
        """Room for every row a run of ``steps`` plant steps records (one per ``every_record`` steps)."""
        rows = -(-steps // self.every_record)
        self._rows: dict[str, np.ndarray] = {name: np.empty((rows, *shape), dtype)
                                             for name, (shape, dtype) in self._channels().items()}
        self._row_count = 0
        self._rows_written = 0                          # how many of them are in the run file
        self._errors: list[dict[str, float]] = []       # each row's task error norms, by task

    def _recorded_arrays(self) -> dict[str, np.ndarray]:
        """The rows recorded so far, by channel (copies: the result outlives the next run's rows)."""
        return {name: rows[: self._row_count].copy() for name, rows in self._rows.items()}

    @functools.cached_property
    def _recorded_errors(self) -> tuple[tuple[str, Task], ...]:
        """The tasks whose error norm the record keeps (every equality task but the force task), by name."""
        return tuple((name, task) for name, task in self.tasks.items()
                     if type(task).compute_error is not Task.compute_error and name != self._force_task)

    def _record(self, recorder, t, q, v, zeta_ref, tau, thrust, f_true, f_meas, f_raw, wbc_out, obs=None) -> None:
        """One row; ``obs`` is this step's observation when the stack ran (its kinematics are reused). The rows
        go to the run file ``recorder`` (if any) a flush's worth at a time (:meth:`_write_rows`)."""
        robot = self.robot
        if obs is None:
            obs = self.observe(q, v, f_meas)
        k, rows = self._row_count, self._rows
        ee = obs.T_I_E
        quat = pin.Quaternion(ee.rotation)
        residual, status, position = rows["level_residual"][k], rows["level_status"][k], rows["level_position"][k]
        residual.fill(np.nan)
        status.fill(-1)
        position.fill(-1)
        if wbc_out is not None:
            self._level_rows(wbc_out, zeta_ref, residual, status, position)
        # the task errors the levels of this step were built from (Task.error keeps them), else computed now
        errors = {name: norm(task.error(obs, t)) for name, task in self._recorded_errors}
        row = dict(t=t, q=q, v=v, zeta_ref=zeta_ref, tau=tau, thrust=thrust,
                   alpha=wbc_out.alpha if wbc_out is not None else np.nan, quat_ee=[quat.w, quat.x, quat.y, quat.z],
                   p_ee=ee.translation,
                   phase=PHASES.index(wbc_out.phase) if wbc_out is not None and wbc_out.phase in PHASES else 0)
        if self.scene is not None:
            s_ref = self._features_reference(t)
            quat_ref = self._ee_quaternion_reference(t)
            row.update(s=obs.s, s_ref=s_ref, force_true=f_true, force_measured=f_meas, force_raw=f_raw,
                       force_ref=self.force_ref,
                       quat_ee_ref=quat_ref, p_tool=obs.position(robot.tool_frame_id),
                       p_tool_ref=self._tool_reference(s_ref, quat_ref))
        for name, value in row.items():
            rows[name][k] = value           # copied in (q, v, ... are views of the compiled loop's block)
        self._errors.append(errors)
        self._row_count = k + 1
        if recorder is not None and self._row_count - self._rows_written >= recorder.flush_every:
            self._write_rows(recorder)

    @functools.cached_property
    def _level_index(self) -> dict[str, int]:
        """Each level's column in the per-level channels, by name."""
        return {name: i for i, name in enumerate(self.level_names)}

    def _level_rows(self, wbc_out, zeta_ref: np.ndarray, residual: np.ndarray, status: np.ndarray,
                    position: np.ndarray) -> None:
        """The per-level channels of one row: every active level's residual ``||w||``,
        ``w = J zeta_ref - clip(J zeta_ref, lower, upper)`` (compiled: :func:`uvms_wbc._sim.level_residuals`),
        solve status and place in the stack."""
        index = self._level_index
        active = [(j, name) for j, name in enumerate(wbc_out.active) if name in index]
        if not active:
            return
        diagnostics = wbc_out.diagnostics
        fallback = bool(getattr(diagnostics, "fallback", False))
        statuses = {} if fallback else _level_statuses(diagnostics)
        levels = wbc_out.levels
        norms = _sim.level_residuals([levels[name] for _, name in active], zeta_ref).tolist()
        for (j, name), r in zip(active, norms, strict=True):
            i = index[name]
            residual[i] = r
            position[i] = j
            status[i] = STATUS["fallback"] if fallback else STATUS.get(statuses.get(name, "solved"), 0)

    def _write_rows(self, recorder: RunRecorder) -> None:
        """The rows recorded since the last write, to the run file (and to disk)."""
        start, stop = self._rows_written, self._row_count
        self._rows_written = stop
        if stop > start:
            recorder.append_rows({name: rows[start:stop] for name, rows in self._rows.items()})

    def _close_run_file(self, recorder: RunRecorder, events: list[dict], complete: bool, reason: str) -> None:
        """The rows not yet written, the events and the run's end, to the run file; then it is closed (a write
        that fails now marks the run incomplete with that failure as its reason, as :meth:`RunRecorder.close`
        says)."""
        if recorder.failure is None:
            with contextlib.suppress(RunFileWriteError):
                self._write_rows(recorder)
        recorder.set_attr("events", events)
        recorder.close(complete, reason)

    def _metrics(self, t_insert: float, wall: float, events: list, complete: bool, reason: str) -> dict:
        sc, n, errors = self.scenario, self._row_count, self._errors
        t = self._rows["t"][:n]
        out: dict = {"scenario": sc.name, "overrides": dict(sc.overrides),
                     "controller": self.controller, "seed": self.seed,
                     "complete": complete, "stop_reason": reason, "duration": float(t[-1]) if t.size else 0.0,
                     "wall_time": wall, "real_time_factor": (float(t[-1]) / wall) if t.size and wall > 0 else 0.0,
                     "events": events, "timing": dict(self.timing)}
        if t.size == 0:
            return out
        if self.scene is not None:
            force = self._rows["force_true"][:n]
            if self._force_task is not None and np.isfinite(t_insert):
                t_end = sc.contact_change.time if sc.contact_change is not None else None
                out["force"] = force_metrics(t, force, self.force_ref, t_insert, t_end=t_end)
            last = t >= t[-1] - 2.0
            out["force_mean_last_2s"] = float(force[last].mean())
            notes = out.setdefault("notes", [])
            if self._force_task is not None and not np.isfinite(t_insert):
                notes.append(f"the force task {self._force_task} never entered the stack: no force metrics")
            changed = sc.contact_change is not None and sc.contact_change.time <= t[-1]
            if sc.contact_change is not None and not changed:
                notes.append(f"the contact change at {sc.contact_change.time:g} s did not happen: the run ended "
                             f"at {t[-1]:g} s")
            if changed and self._force_task is not None and np.isfinite(t_insert):
                tc = sc.contact_change.time
                after = force_metrics(t, force, self.force_ref, tc)
                out["contact_change"] = {
                    "time": tc,
                    "recovery_time": after["settling_time"],
                    "recovery_time_smoothed": after["settling_time_smoothed"],
                    "peak_force": float(force[t >= tc].max()) if np.any(t >= tc) else float("nan"),
                    "rmse_after": after["rmse"],
                }
        names = list(errors[0]) if errors else []
        out["task_rmse"] = {name: rmse(np.array([e[name] for e in errors])) for name in names}
        out["task_error_final"] = {name: errors[-1][name] for name in names}
        rp = np.degrees(np.array([self.robot.pose_vector(q)[3:5] for q in self._rows["q"][: self._row_count]]))
        out["roll_pitch_range_deg"] = {"roll": [float(rp[:, 0].min()), float(rp[:, 0].max())],
                                       "pitch": [float(rp[:, 1].min()), float(rp[:, 1].max())]}
        res = self._rows["level_residual"][:n]
        out["max_residual"] = {name: float(np.nanmax(res[:, i])) if np.any(np.isfinite(res[:, i])) else None
                               for i, name in enumerate(self.level_names)}
        return out


def _level_statuses(diagnostics) -> dict[str, str]:
    """Each level's solve status by name. The cascade's diagnostics hold them beside the level names; reading
    them there spares the per-level reports, which compute every residual again (the record has its own)."""
    names, statuses = getattr(diagnostics, "names", None), getattr(diagnostics, "_statuses", None)
    if names is None or statuses is None:
        return {r.name: r.status for r in diagnostics.levels} if diagnostics is not None else {}
    return {name: statuses[i] if i < len(statuses) else "" for i, name in enumerate(names)}


def _progress(total: int, label: str):
    """A bar on a terminal, cleared when the run ends; nothing where stderr is a file or a pipe (a log would
    keep every redraw, and the cleared line, as lines of its own)."""
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="step", unit_scale=True, leave=False, disable=None)
