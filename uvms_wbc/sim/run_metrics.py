"""A run's ``metrics.json``: what it was (scenario, controller, seed), how it ended, its wall time, the events,
and from its rows the force metrics (:mod:`uvms_wbc.sim.metrics`; before and after the contact change), the
task errors, the vehicle's roll and pitch range and each level's largest residual.

Every stack gets (beside the paper's force metrics where its force task runs):

- ``tasks.<name>``: ``rms_error``, ``final_error``, ``settling_time``, ``entered_at`` (``left_at``), its
  ``tolerance`` and ``unit`` (:func:`uvms_wbc.sim.metrics.task_metrics`), for every task whose error the
  record keeps;
- ``levels.<name>``: ``max_residual`` over the rows the level is solved strictly in the stack (not blending),
  ``max_residual_blending`` over its blend, in the level's units;
- ``events[i].max_command_jump``: the largest step of ``zeta_ref`` between consecutive rows (inf-norm, m/s or
  rad/s) from the event to the end of its transition (CWBC; its start under HWBC and OWBC) plus
  :data:`~uvms_wbc.sim.metrics.JUMP_AFTER`, with that window (``jump_window``, [s]);
- ``vehicle.roll_range_deg``, ``vehicle.pitch_range_deg`` [deg] and ``thrusters.saturated_fraction``, the
  fraction of rows with a thruster at its limit.

The older keys stay: ``task_rmse`` (over every row), ``task_error_final``, ``roll_pitch_range_deg`` and
``max_residual`` (the same as ``levels.<name>.max_residual``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_wbc.sim.components import RunComponents
from uvms_wbc.sim.metrics import JUMP_AFTER, force_metrics, max_command_jump, rmse, saturated_fraction, task_metrics
from uvms_wbc.sim.run_record import STATUS, RunRecord

#: the trailing window of the mean force [s]
LAST_WINDOW = 2.0
#: the ``level_status`` codes of a level the stack solves strictly (solved, inaccurate, fallback)
_STRICT = (STATUS["solved"], STATUS["inaccurate"], STATUS["fallback"])


@dataclass(frozen=True)
class RunEnd:
    """How a run ended: whether it finished, why it stopped, its wall time [s], the time spent per stage [s],
    when the force task entered the stack [s] (NaN: never) and the events' log."""

    complete: bool
    reason: str
    wall: float
    timing: dict[str, float]
    t_insert: float
    events: list[dict]


def run_metrics(components: RunComponents, record: RunRecord, end: RunEnd) -> dict:
    """The run's metrics from its ``record`` (forces [N], times [s], angles [deg], residuals in the levels'
    units, task errors in the tasks' units; the settling bands are :attr:`RunRecord.tolerances`); a run
    without rows has the header alone."""
    c = components
    t = record.column("t")
    out: dict = {"scenario": c.name, "overrides": dict(c.overrides),
                 "controller": c.controller, "seed": c.seed,
                 "complete": end.complete, "stop_reason": end.reason,
                 "duration": float(t[-1]) if t.size else 0.0, "wall_time": end.wall,
                 "real_time_factor": (float(t[-1]) / end.wall) if t.size and end.wall > 0 else 0.0,
                 "events": [dict(e) for e in end.events], "timing": dict(end.timing)}
    if t.size == 0:
        return out
    if c.scene is not None:
        _force(out, c, t, record.column("force_true"), end.t_insert)
    status = record.column("level_status")
    errors = record.column("task_error")
    names = record.error_names
    out["task_rmse"] = {name: rmse(errors[:, j]) for j, name in enumerate(names)}
    out["task_error_final"] = {name: float(errors[-1, j]) for j, name in enumerate(names)}
    column = {name: i for i, name in enumerate(c.level_names)}
    out["tasks"] = {}
    for j, name in enumerate(names):
        m = task_metrics(t, errors[:, j], status[:, column[name]] >= 0, record.tolerances.get(name))
        m["unit"] = type(c.tasks[name]).error_unit
        out["tasks"][name] = m
    rp = np.degrees(c.robot.pose_vectors(record.column("q"))[:, 3:5])
    out["roll_pitch_range_deg"] = {"roll": [float(rp[:, 0].min()), float(rp[:, 0].max())],
                                   "pitch": [float(rp[:, 1].min()), float(rp[:, 1].max())]}
    out["vehicle"] = {"roll_range_deg": out["roll_pitch_range_deg"]["roll"],
                      "pitch_range_deg": out["roll_pitch_range_deg"]["pitch"]}
    _levels(out, c, record.column("level_residual"), status)
    _events(out, c, t, record.column("zeta_ref"))
    thrusters = c.robot.thrusters
    out["thrusters"] = {"saturated_fraction": saturated_fraction(
        record.column("thrust"), thrusters.min_thrust, thrusters.max_thrust) if thrusters is not None
        else float("nan")}
    return out


def _largest(values: np.ndarray) -> float | None:
    """The largest finite value, None without one."""
    finite = values[np.isfinite(values)]
    return float(finite.max()) if finite.size else None


def _levels(out: dict, c: RunComponents, residual: np.ndarray, status: np.ndarray) -> None:
    """Each level's largest residual while the stack solves it strictly, and while it blends."""
    out["levels"] = {}
    for i, name in enumerate(c.level_names):
        strict = np.isin(status[:, i], _STRICT)
        out["levels"][name] = {"max_residual": _largest(residual[strict, i]),
                               "max_residual_blending": _largest(residual[status[:, i] == STATUS["blending"], i])}
    out["max_residual"] = {name: level["max_residual"] for name, level in out["levels"].items()}


def _events(out: dict, c: RunComponents, t: np.ndarray, zeta: np.ndarray) -> None:
    """Each logged event's largest command jump, from its time to the end of its transition (CWBC: the event's
    duration, else the stack's; the start under HWBC and OWBC, and for the contact change) + JUMP_AFTER."""
    pending = list(c.events)            # the stack's events are logged in their order, the contact change apart
    for entry in out["events"]:
        duration = 0.0
        if pending and str(entry.get("what", "")).startswith(pending[0].label):
            event = pending.pop(0)
            if c.controller == "cwbc":
                duration = event.duration if event.duration is not None else c.wbc.transition_duration
        start = float(entry["t"])
        stop = start + duration + JUMP_AFTER
        entry["max_command_jump"] = max_command_jump(t, zeta, start, stop)
        entry["jump_window"] = [start, stop]
    if out["events"] and c.every_record != c.every_stack:
        out.setdefault("notes", []).append(
            f"the command jumps are measured between recorded rows ({1.0 / (c.every_record * c.dt):g} Hz), "
            f"not between the stack's steps ({1.0 / (c.every_stack * c.dt):g} Hz)")


def _force(out: dict, c: RunComponents, t: np.ndarray, force: np.ndarray, t_insert: float) -> None:
    """The force metrics into ``out``: from the force task's entry (up to the contact change), the mean over
    the last seconds, the recovery after the contact change, and notes on what could not be measured."""
    inserted = c.force_task is not None and np.isfinite(t_insert)
    change = c.contact_change
    if inserted:
        t_end = change.time if change is not None else None
        out["force"] = force_metrics(t, force, c.force_ref, t_insert, t_end=t_end)
    last = t >= t[-1] - LAST_WINDOW
    out["force_mean_last_2s"] = float(force[last].mean())
    notes = out.setdefault("notes", [])
    if c.force_task is not None and not np.isfinite(t_insert):
        notes.append(f"the force task {c.force_task} never entered the stack: no force metrics")
    changed = change is not None and change.time <= t[-1]
    if change is not None and not changed:
        notes.append(f"the contact change at {change.time:g} s did not happen: the run ended at {t[-1]:g} s")
    if changed and inserted:
        tc = change.time
        after = force_metrics(t, force, c.force_ref, tc)
        out["contact_change"] = {
            "time": tc,
            "recovery_time": after["settling_time"],
            "recovery_time_smoothed": after["settling_time_smoothed"],
            "peak_force": float(force[t >= tc].max()) if np.any(t >= tc) else float("nan"),
            "rmse_after": after["rmse"],
        }
