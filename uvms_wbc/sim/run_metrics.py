"""A run's ``metrics.json``: what it was (scenario, controller, seed), how it ended, its wall time, the events,
and from its rows the force metrics (:mod:`uvms_wbc.sim.metrics`; before and after the contact change), the
task errors, the vehicle's roll and pitch range and each level's largest residual."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_wbc.sim.components import RunComponents
from uvms_wbc.sim.metrics import force_metrics, rmse
from uvms_wbc.sim.run_record import RunRecord

#: the trailing window of the mean force [s]
LAST_WINDOW = 2.0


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
    units); a run without rows has the header alone."""
    c = components
    t = record.column("t")
    out: dict = {"scenario": c.name, "overrides": dict(c.overrides),
                 "controller": c.controller, "seed": c.seed,
                 "complete": end.complete, "stop_reason": end.reason,
                 "duration": float(t[-1]) if t.size else 0.0, "wall_time": end.wall,
                 "real_time_factor": (float(t[-1]) / end.wall) if t.size and end.wall > 0 else 0.0,
                 "events": end.events, "timing": dict(end.timing)}
    if t.size == 0:
        return out
    if c.scene is not None:
        _force(out, c, t, record.column("force_true"), end.t_insert)
    errors = record.errors
    names = list(errors[0]) if errors else []
    out["task_rmse"] = {name: rmse(np.array([e[name] for e in errors])) for name in names}
    out["task_error_final"] = {name: errors[-1][name] for name in names}
    rp = np.degrees(np.array([c.robot.pose_vector(q)[3:5] for q in record.column("q")]))
    out["roll_pitch_range_deg"] = {"roll": [float(rp[:, 0].min()), float(rp[:, 0].max())],
                                   "pitch": [float(rp[:, 1].min()), float(rp[:, 1].max())]}
    res = record.column("level_residual")
    out["max_residual"] = {name: float(np.nanmax(res[:, i])) if np.any(np.isfinite(res[:, i])) else None
                           for i, name in enumerate(c.level_names)}
    return out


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
