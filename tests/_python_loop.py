"""Test oracle: the closed loop as it ran before the compiled inner loop (uvms_wbc._sim.InnerLoop): every plant
step driven from Python, with the Python plant, velocity controller and allocation of tests/_python_*.py and the
Python force sensor. ``OracleSimulation`` is a :class:`~uvms_wbc.sim.simulator.Simulation` with that loop."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from _python_plant import PythonPlant
from _python_velocity_controller import PythonVelocityController

from uvms_wbc import strict_json
from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.sim.disturbance import paper_disturbance
from uvms_wbc.sim.recorder import RunRecorder
from uvms_wbc.sim.simulator import RunResult, Simulation, SimulationError, _progress


class OracleSimulation(Simulation):
    """The same run with the former per-step Python loop.

    ``zeta_replay``: the whole-body references of another run, one row per stack step, used in place of this
    run's own solves (which still run, so the stack's events and transitions advance as they did there). The
    compiled cascade warm-starts ProxSuite, whose answer can move by its tolerance (~1e-8) when its input moves
    by a last bit; replaying the references compares the 1 kHz loops alone, to rounding.
    """

    def __init__(self, *args, zeta_replay: np.ndarray | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self._zeta_replay = zeta_replay
        p, vc = self.plant, self.scenario.velocity_controller
        self.plant = PythonPlant(self.robot, p.q, p.v, p.method, thruster_lag=p.thruster_lag)
        self.velocity = PythonVelocityController(self.model, omega=vc.omega, omega_joints=vc.omega_joints,
                                                 model_every=self.velocity.model_every)

    def run(self, out_dir: str | Path | None = None, progress: bool = False) -> RunResult:
        """Run; with ``out_dir``, write ``run.h5`` and ``metrics.json`` there (incrementally). The result holds
        every recorded channel as arrays either way."""
        sc, scene, plant, robot = self.scenario, self.scene, self.plant, self.robot
        steps = round(self.duration / self.dt)
        out = Path(out_dir) if out_dir is not None else None
        recorder = RunRecorder(out / "run.h5", self._channels(), self._attrs()) if out else None
        self._start_rows(steps)
        events: list[dict] = []
        pending = list(sc.stack.events)
        changed = sc.contact_change is None or scene is None
        t_insert = 0.0 if self._force_task in sc.stack.initial else float("nan")
        zeta_ref = np.zeros(robot.nv)
        f_meas = f_true = 0.0
        wbc_out = None
        ctrl = None
        A, w = sc.plant.disturbance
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
                if scene is not None and k % self.every_control == 0:
                    f_true = scene.contact_force(q, v)
                    f_meas = float(self.sensor.measure(f_true))
                fresh = None                      # this step's observation, if the stack ran
                if k % self.every_stack == 0:
                    obs, wbc_out, zeta_ref, force_added = self._stack_step(t, q, v, f_meas, pending, events)
                    if force_added and np.isnan(t_insert):
                        t_insert = t
                    fresh = obs
                    if self._zeta_replay is not None:
                        zeta_ref = np.array(self._zeta_replay[k // self.every_stack])
                if k % self.every_control == 0:
                    t0 = time.perf_counter()
                    ctrl = self.velocity.step(q, v, zeta_ref, self.every_control * self.dt)
                    self.timing["controller"] += time.perf_counter() - t0
                if k % self.every_record == 0:
                    self._record(recorder, t, q, v, zeta_ref, ctrl.tau, ctrl.thrust, f_true, f_meas,
                                 self.sensor.raw if self.sensor is not None else np.nan, wbc_out, fresh)
                t0 = time.perf_counter()
                f_d = paper_disturbance(t, A, w)
                if scene is not None:
                    plant.step(ctrl.tau, lambda robot, vv, f_d=f_d: scene.contact_wrench_from_data(robot, vv) + f_d,
                               self.dt)
                else:
                    plant.step(ctrl.tau, lambda robot, vv, f_d=f_d: f_d, self.dt)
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
                self._close_run_file(recorder, events, complete, reason)
                (out / "metrics.json").write_text(strict_json.dumps(metrics, indent=2))
            self.metrics = metrics
            self.arrays = self._recorded_arrays()
        return RunResult(out, metrics, complete, reason, self.arrays)

