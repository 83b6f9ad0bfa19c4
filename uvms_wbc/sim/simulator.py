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

The parts this loop drives live beside it: the wiring from the scenario (:mod:`uvms_wbc.sim.components`), the
stack's events and the contact change (:mod:`uvms_wbc.sim.schedule`), the rows and the run file
(:mod:`uvms_wbc.sim.run_record`, with the references of :mod:`uvms_wbc.sim.references`) and the metrics
(:mod:`uvms_wbc.sim.run_metrics`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uvms_wbc import _sim, strict_json
from uvms_wbc.control.whole_body import WholeBodyOutput
from uvms_wbc.exceptions import ThrusterAllocationError, UvmsWbcError
from uvms_wbc.model import UVMS
from uvms_wbc.observation import KinematicObservation
from uvms_wbc.sim.components import RunComponents, build_components, build_tasks, load_robot
from uvms_wbc.sim.interrupts import interrupts_deferred
from uvms_wbc.sim.run_metrics import RunEnd, run_metrics
from uvms_wbc.sim.run_record import PHASES, STATUS, RowBlock, RunRecord
from uvms_wbc.sim.scenario import Scenario
from uvms_wbc.sim.schedule import Schedule
from uvms_wbc.sim.task_scenario import Event, scenario_from_tasks
from uvms_wbc.tasks import Task
from uvms_wbc.vision import TargetNotVisibleError

# (PHASES, STATUS, build_tasks and load_robot live in run_record and components: still importable from here)
__all__ = ["PHASES", "STATUS", "ZETA_DECIMALS", "RunResult", "Simulation", "SimulationError", "build_tasks",
           "load_robot"]

ZETA_DECIMALS = 10
_NO_DRAWS = np.zeros(0)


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


def _wired(name: str, doc: str) -> property:
    """A read-only attribute of :class:`Simulation` that is its components' ``name``."""
    return property(lambda self: getattr(self.components, name), doc=doc)


class Simulation:
    """One run of a scenario with one controller (``owbc``, ``hwbc`` or ``cwbc``).

    ``robot``: the UVMS to simulate (default: the scenario's ``[model]``). ``seed`` and ``duration`` override
    the scenario's. Its parts (:attr:`components`) are built here, once; :meth:`run` runs them.
    """

    def __init__(self, scenario: Scenario, controller: str | None = None, seed: int | None = None,
                 duration: float | None = None, *, robot: UVMS | None = None):
        self.scenario = scenario
        self.components: RunComponents = build_components(scenario, controller, seed, duration, robot=robot)
        # wall time by stage [s]: observation (kinematics, vision), solver (task levels + whole-body solve),
        # controller (velocity controller + allocation), integration (plant dynamics, contact, step), sensor
        # (true contact force + noise + filter), record (the rows, the bounds check)
        self.timing = {"model": 0.0, "solver": 0.0, "controller": 0.0, "integration": 0.0, "sensor": 0.0,
                       "record": 0.0}

    @classmethod
    def from_tasks(cls, robot: UVMS, tasks: Sequence[Task] | Mapping[str, Task],
                   stack: Sequence[Task | str] | None = None,
                   events: Sequence[Event] = (), initial: Mapping[str, Any] | None = None, *,
                   duration: float = 10.0, controller: str = "cwbc", seed: int = 0, model_error: float = 0.0,
                   **options: Any) -> Simulation:
        """A run of ``robot`` under a stack built in Python: ``tasks``, the initial ``stack`` (tasks or names, highest
        first; default: ``tasks`` in their order; a task an event names joins the tasks),
        :class:`~uvms_wbc.sim.task_scenario.Event` objects, ``initial`` (the ``[initial]`` table's keys: ``position``
        [m], ``rpy_deg`` [deg], ``joints`` [rad]), ``duration`` [s], ``controller``, ``seed`` and the controller
        model's relative error ``model_error``. ``options``: the ``[plant]`` table's keys (``disturbance``,
        ``thruster_lag``, ...), ``name``, ``transition_duration``, ``rates`` and ``velocity_controller`` (tables).
        The same scenario object a file gives is built and run: the same run file, metrics and figures as the
        scenario written in TOML."""
        scenario = scenario_from_tasks(tasks, stack, events, initial, duration=duration, controller=controller,
                                       seed=seed, model_error=model_error, **options)
        return cls(scenario, robot=robot)

    controller = _wired("controller", "The whole-body controller's mode: ``owbc``, ``hwbc`` or ``cwbc``.")
    seed = _wired("seed", "The run's seed (model error, sensor noise).")
    duration = _wired("duration", "The simulated time [s].")
    robot = _wired("robot", "The simulated UVMS (the true model).")
    model = _wired("model", "The controller's model of the robot (with the scenario's model error).")
    scene = _wired("scene", "The paper's set-up (camera, target, wall), ``None`` when no task needs it.")
    tasks = _wired("tasks", "The stack's tasks by name.")
    wbc = _wired("wbc", "The whole-body controller (the stack and its solver).")
    sensor = _wired("sensor", "The force sensor, ``None`` without the paper's set-up.")
    velocity = _wired("velocity", "The velocity controller (tracks zeta* with the thrusters and the joints).")
    plant = _wired("plant", "The plant: the true model, stepped by the loop.")
    level_names = _wired("level_names", "The record's levels: the actuation level (if any) and every task.")
    force_ref = _wired("force_ref", "The force task's reference f* [N] (NaN without one).")
    dt = _wired("dt", "The plant step [s].")
    every_control = _wired("every_control", "Plant steps per control step.")
    every_stack = _wired("every_stack", "Plant steps per stack step.")
    every_record = _wired("every_record", "Plant steps per recorded row.")

    def observe(self, q, v, force: float | None = None) -> KinematicObservation:
        """The observation the tasks read: kinematic, or the paper's vision/force one when the set-up exists."""
        return self.components.observe(q, v, force)

    # ------------------------------------------------------------------ the loop
    def run(self, out_dir: str | Path | None = None, progress: bool = False) -> RunResult:
        """Run; with ``out_dir``, write ``run.h5`` and ``metrics.json`` there (incrementally). The result holds
        every recorded channel as arrays either way.

        Between two stack updates the plant steps run compiled, as one call (:class:`uvms_wbc._sim.InnerLoop`:
        force sensor samples, velocity controller with allocation, plant steps with the contact and ``f_d(t)``,
        the finiteness check, the rows to record); the stack step, the events, the bounds check and the recording
        are Python's, at the stack rate (the bounds are tested in the call, :meth:`_check` names a bound exceeded)."""
        c, plant, dt = self.components, self.plant, self.dt
        steps = round(self.duration / dt)
        out = Path(out_dir) if out_dir is not None else None
        record = RunRecord(c, steps, out / "run.h5" if out else None)
        schedule = Schedule(c)
        loop = self._inner_loop(schedule, steps)
        bar = _progress(steps, f"{c.name}/{c.controller}") if progress else None
        wall_start = time.perf_counter()
        reason, complete = "finished", True
        k = 0
        try:
            if steps > 0 and loop.begin_step(0, self._noise(0, 0)):
                schedule.contact_changed(0)
            for k0 in range(0, steps, self.every_stack):
                k = k0
                obs, wbc_out, zeta_ref = self._stack_step(k0 * dt, plant.q, plant.v, loop.force[1], schedule)
                k1 = min(k0 + self.every_stack, steps)
                full = k1 % self.every_stack == 0          # the bounds at the stack rate, as _check
                block = loop.advance(k0, k1, steps, zeta_ref, self._noise(k0 + 1, min(k1, steps - 1)), full)
                t3 = time.perf_counter()
                self.timing["controller"] += block["controller_s"]
                self.timing["integration"] += block["plant_s"]
                self.timing["sensor"] += block["sensor_s"]
                record.add(RowBlock.from_inner_loop(block, zeta_ref, wbc_out, obs, k0))
                if block["contact_change"] >= 0:
                    schedule.contact_changed(int(block["contact_change"]))
                if block["status"] == 1:
                    k = int(block["next_step"]) - 1
                    raise SimulationError(f"t = {k * dt + dt:.3f} s: the state is not finite (diverged)")
                if block["status"] == 2:
                    k = int(block["next_step"])
                    raise ThrusterAllocationError("thrust allocation did not converge")
                if block["status"] == 3:               # a bound exceeded: _check names it
                    self._check((k1 - 1) * dt + dt)
                self.timing["record"] += time.perf_counter() - t3
                if bar is not None:
                    bar.update(k1 - k0)
        except UvmsWbcError as exc:     # a named failure: stop, keep the rows, say why
            complete, reason = False, str(exc)
            if isinstance(exc, SimulationError):
                raise
            raise SimulationError(f"t = {k * dt:.3f} s: {reason}") from exc
        except BaseException as exc:    # a bug or Ctrl-C: the file still says the run did not finish
            complete = False
            reason = "interrupted" if isinstance(exc, KeyboardInterrupt) else f"{type(exc).__name__}: {exc}"
            raise
        finally:
            with interrupts_deferred():       # a Ctrl-C now waits until the run file and metrics are written
                if bar is not None:
                    bar.close()
                self._finish(record, schedule, out, complete, reason, time.perf_counter() - wall_start)
        return RunResult(out, self.metrics, complete, reason, self.arrays)

    def _finish(self, record: RunRecord, schedule: Schedule, out: Path | None, complete: bool, reason: str,
                wall: float) -> None:
        """The run's end: its metrics (:attr:`metrics`), the run file closed and ``metrics.json`` written
        (with ``out``), the recorded rows as :attr:`arrays`. ``wall``: the run's wall time [s]."""
        end = RunEnd(complete, reason, wall, self.timing, schedule.t_insert, schedule.log)
        metrics = run_metrics(self.components, record, end)
        if out is not None:
            record.close(schedule.log, complete, reason)
            (out / "metrics.json").write_text(strict_json.dumps(metrics, indent=2))
        self.metrics = metrics
        self.arrays = record.arrays()

    def _stack_step(self, t: float, q: np.ndarray, v: np.ndarray, f_meas: float, schedule: Schedule
                    ) -> tuple[KinematicObservation, WholeBodyOutput, np.ndarray]:
        """The stack-rate work at ``t`` [s]: observe (with the measured force ``f_meas`` [N]), apply the
        scheduled events that are due (the force task's entry noted once solved), solve. Returns the
        observation, the whole-body output and ``zeta*`` quantized."""
        t0 = time.perf_counter()
        try:
            obs = self.observe(q, v, f_meas)
        except TargetNotVisibleError as exc:
            raise SimulationError(f"t = {t:.3f} s: target lost from view: {exc}") from exc
        t1 = time.perf_counter()
        force_added = schedule.apply_due(obs, t)
        wbc_out = self.wbc.step(t, obs)
        # quantized to 1e-10 (far below the solver's tolerance): vectorised kernels leave last-bit differences
        # that depend on memory alignment, and a chaotic closed loop grows them; on this grid a seed reproduces
        # its run file bit for bit
        zeta_ref = wbc_out.zeta.round(ZETA_DECIMALS)      # (np.round without its Python wrapper)
        t2 = time.perf_counter()
        self.timing["model"] += t1 - t0
        self.timing["solver"] += t2 - t1
        if force_added:
            schedule.force_task_entered(t)
        return obs, wbc_out, zeta_ref

    def _check(self, t: float) -> None:
        """The state at ``t`` [s]: finite, within the pose bounds and within twice the velocity bounds (else a
        :class:`SimulationError` naming what is out)."""
        q, v = self.plant.q, self.plant.v
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise SimulationError(f"t = {t:.3f} s: the state is not finite (diverged)")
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

    def _inner_loop(self, schedule: Schedule, steps: int) -> _sim.InnerLoop:
        """The compiled steps between two stack updates, on the plant's and the velocity controller's cores,
        with the wall, the sensor and the contact change of a run of ``steps`` plant steps."""
        c = self.components
        A, w = c.disturbance
        loop = _sim.InnerLoop(self.plant.core, self.velocity.core, c.dt, c.every_control, c.every_record, A, w)
        b = self.robot.bounds
        loop.set_bounds(b.pose_lower, b.pose_upper, 2.0 * b.velocity_upper)      # what _check tests
        if c.scene is not None:
            wall = c.scene.contact
            self.plant.core.set_contact(True, wall.point_I, wall.normal_I, wall.stiffness, wall.damping)
            s = c.sensor
            loop.set_sensor(True, s.noise_std, s.alpha is not None, s.alpha or 0.0)
        after = schedule.contact_after()
        if after is not None:
            loop.schedule_contact_change(schedule.contact_change_step(steps), after.point_I, after.stiffness,
                                         after.damping)
        return loop

    def _noise(self, first: int, last: int) -> np.ndarray:
        """The sensor's noise draws for its samples at the control steps ``first`` .. ``last`` (inclusive)."""
        if self.sensor is None or last < first:
            return _NO_DRAWS
        ec = self.every_control
        count = last // ec - (first - 1) // ec if first > 0 else last // ec + 1
        return self.sensor.standard_normals(count)


def _progress(total: int, label: str):
    """A bar on a terminal, cleared when the run ends; nothing where stderr is a file or a pipe (a log would
    keep every redraw, and the cleared line, as lines of its own)."""
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="step", unit_scale=True, leave=False, disable=None)
