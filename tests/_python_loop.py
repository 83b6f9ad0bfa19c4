"""Test oracle: the closed loop as it ran before the compiled inner loop (uvms_wbc._sim.InnerLoop): every plant
step driven from Python, with the Python plant, velocity controller and allocation of tests/_python_*.py and the
Python force sensor. ``OracleSimulation`` is a :class:`~uvms_wbc.sim.simulator.Simulation` with that loop."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from _python_plant import PythonPlant
from _python_velocity_controller import PythonVelocityController

from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.sim.disturbance import paper_disturbance
from uvms_wbc.sim.run_record import RowBlock, RunRecord
from uvms_wbc.sim.schedule import Schedule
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
        self.components = replace(
            self.components, plant=PythonPlant(self.robot, p.q, p.v, p.method, thruster_lag=p.thruster_lag),
            velocity=PythonVelocityController(self.model, omega=vc.omega, omega_joints=vc.omega_joints,
                                              model_every=self.velocity.model_every))

    def run(self, out_dir: str | Path | None = None, progress: bool = False) -> RunResult:
        """Run; with ``out_dir``, write ``run.h5`` and ``metrics.json`` there (incrementally). The result holds
        every recorded channel as arrays either way."""
        c, scene, plant, robot = self.components, self.scene, self.plant, self.robot
        steps = round(self.duration / self.dt)
        out = Path(out_dir) if out_dir is not None else None
        record = RunRecord(c, steps, out / "run.h5" if out else None)
        schedule = Schedule(c)
        change = c.contact_change
        changed = change is None
        zeta_ref = np.zeros(robot.nv)
        f_meas = f_true = 0.0
        wbc_out = obs = None
        ctrl = None
        A, w = c.disturbance
        bar = _progress(steps, f"{c.name}/{self.controller}") if progress else None
        wall_start = time.perf_counter()
        reason, complete = "finished", True
        try:
            for k in range(steps):
                t = k * self.dt
                q, v = plant.q, plant.v
                if not changed and t >= change.time:
                    schedule.contact_changed(k)
                    changed = True
                if scene is not None and k % self.every_control == 0:
                    f_true = scene.contact_force(q, v)
                    f_meas = float(self.sensor.measure(f_true))
                stack_step = -1                   # this step, if the stack ran (its observation is reused)
                if k % self.every_stack == 0:
                    obs, wbc_out, zeta_ref = self._stack_step(t, q, v, f_meas, schedule)
                    stack_step = k
                    if self._zeta_replay is not None:
                        zeta_ref = np.array(self._zeta_replay[k // self.every_stack])
                if k % self.every_control == 0:
                    t0 = time.perf_counter()
                    ctrl = self.velocity.step(q, v, zeta_ref, self.every_control * self.dt)
                    self.timing["controller"] += time.perf_counter() - t0
                if k % self.every_record == 0:
                    f_raw = self.sensor.raw if self.sensor is not None else np.nan
                    record.add(RowBlock.from_channels([k], self.dt, q[None], v[None], ctrl.tau[None],
                                                      ctrl.thrust[None], np.array([f_true]), np.array([f_meas]),
                                                      np.array([f_raw]), zeta_ref, wbc_out, obs, stack_step))
                t0 = time.perf_counter()
                f_d = paper_disturbance(t, A, w)
                if scene is not None:
                    plant.step(ctrl.tau, lambda robot, vv, f_d=f_d: scene.contact_wrench_from_data(robot, vv) + f_d,
                               self.dt)
                else:
                    plant.step(ctrl.tau, lambda robot, vv, f_d=f_d: f_d, self.dt)
                self.timing["integration"] += time.perf_counter() - t0
                if (k + 1) % self.every_stack == 0:     # the bounds at the stack rate, divergence every step
                    self._check(t + self.dt)
                elif not (np.isfinite(plant.q).all() and np.isfinite(plant.v).all()):
                    raise SimulationError(f"t = {t + self.dt:.3f} s: the state is not finite (diverged)")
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
            self._finish(record, schedule, out, complete, reason, time.perf_counter() - wall_start)
        return RunResult(out, self.metrics, complete, reason, self.arrays)

