"""Metrics of a run (our definitions: the paper gives none; see docs/equations.md, "Metrics").

On the true (noise-free) normal force from the moment the force task enters the stack, ``t_f``:

- RMSE of ``f - f*``;
- settling time: from ``t_f`` until ``|f - f*|`` stays within ``band`` (5 %) of ``f*`` to the end, for at
  least a second (else it never settled in the run);
- overshoot: ``max(f) - f*`` (0 if the force never exceeds ``f*``);
- rise time: from ``t_f`` until ``f`` first reaches 90 % of ``f*``; and ``settled_at``, the run time at which
  the force settles (``t_f`` + settling time), which compares controllers whose ``t_f`` differ.

The 10 dB sensor noise leaves a ripple of a few tenths of a newton on the *true* force too (it reaches
the contact through the force task and the contact damper), and a 5 % band (0.5 N) is only about two of
its standard deviations: the strict settling time then reports the last chance excursion. And the peak
rate of change of the force in the first seconds after the insertion says how abrupt the switch was. So we also give
``settling_time_smoothed``, the same definition on the force averaged over the trailing ``smooth`` seconds.

Every stack, beside the force (:func:`task_metrics`, :func:`max_command_jump`, :func:`saturated_fraction`):
each task's error (RMS while in the stack, at the end, the settling time into its type's band from its last
entry into the stack), the largest step of the commanded velocity around each event, and how often a thruster
is at its limit.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


def rmse(error: np.ndarray) -> float:
    """Root mean square of ``error`` (NaN for an empty array), in its unit."""
    e = np.asarray(error, float)
    return float(np.sqrt(np.mean(e**2))) if e.size else float("nan")


def settling_time(t: np.ndarray, value: np.ndarray, target: float, band: float, t0: float,
                  hold: float = 1.0) -> float:
    """Time after ``t0`` until ``|value - target| <= band`` holds to the end, NaN if it never does or if it
    holds for less than ``hold`` seconds before the end (a last crossing just before the end of a run says
    nothing about settling)."""
    mask = t >= t0
    tt, err = t[mask], np.abs(value[mask] - target)
    if tt.size == 0 or err[-1] > band:
        return float("nan")
    outside = np.flatnonzero(err > band)
    if outside.size == 0:
        return 0.0
    settled = tt[min(outside[-1] + 1, tt.size - 1)]
    return float(settled - t0) if tt[-1] - settled >= hold else float("nan")


def rise_time(t: np.ndarray, value: np.ndarray, target: float, t0: float, fraction: float = 0.9) -> float:
    """Time after ``t0`` until ``value`` first comes within ``(1 - fraction) |target|`` of ``target`` from
    below or above (NaN if it never does)."""
    mask = t >= t0
    reached = np.flatnonzero(np.abs(value[mask] - target) <= (1.0 - fraction) * abs(target))
    return float(t[mask][reached[0]] - t0) if reached.size else float("nan")


def peak_rate(t: np.ndarray, value: np.ndarray, t0: float, t1: float) -> float:
    """Largest ``|d value / dt|`` on ``[t0, t1)`` from consecutive samples [units / s]: how abrupt a change is."""
    mask = (t >= t0) & (t < t1)
    if mask.sum() < 2:
        return float("nan")
    return float(np.max(np.abs(np.diff(value[mask]) / np.diff(t[mask]))))


def force_metrics(t: np.ndarray, force: np.ndarray, f_ref: float, t_insert: float, band: float = 0.05,
                  t_end: float | None = None, transient: float = 5.0, smooth: float = 1.0) -> dict:
    """RMSE [N], settling time [s], overshoot [N] of the force on ``[t_insert, t_end)`` (see the module doc;
    ``t_end`` defaults to the end of the run, a contact change ends the window before it). Also the
    overshoot within the first ``transient`` seconds after the insertion, which isolates the switch from
    the noise-driven ripple of the rest of the run."""
    end = np.inf if t_end is None else t_end
    mask = (t >= t_insert) & (t < end)
    f = force[mask]
    early = force[(t >= t_insert) & (t < min(end, t_insert + transient))]
    window = max(1, round(smooth / float(np.median(np.diff(t))))) if t.size > 1 else 1
    trailing = np.convolve(force, np.ones(window) / window)[: force.size]
    head = min(window - 1, force.size)          # the first samples average what there is so far
    trailing[:head] = np.cumsum(force[:head]) / np.arange(1, head + 1)
    settle = settling_time(t[t < end], force[t < end], f_ref, band * abs(f_ref), t_insert)
    return {
        "rmse": rmse(f - f_ref),
        "settling_time": settle,
        "settled_at": float(t_insert + settle),
        "rise_time": rise_time(t[t < end], force[t < end], f_ref, t_insert),
        "settling_time_smoothed": settling_time(t[t < end], trailing[t < end], f_ref, band * abs(f_ref), t_insert),
        "overshoot": float(max(0.0, f.max() - f_ref)) if f.size else float("nan"),
        "transition_overshoot": float(max(0.0, early.max() - f_ref)) if early.size else float("nan"),
        "transition_peak_rate": peak_rate(t, force, t_insert, min(end, t_insert + transient)),
        "t_insert": float(t_insert),
        "t_end": float(t[mask][-1]) if f.size else float("nan"),
    }


# ---------------------------------------------------------------------- every stack's metrics
#: the stretch after an event's end over which its command jump is still looked for [s]
JUMP_AFTER = 0.1


def task_tolerances(tasks: Mapping[str, object], given: Mapping[str, float] | None = None
                    ) -> dict[str, float | None]:
    """The settling band of each task by name, in its error's unit: ``given[name]`` where given (a scenario's
    own value), else the task type's default (:attr:`uvms_wbc.tasks.Task.settling_tolerance`; ``None``: none)."""
    given = dict(given or {})
    out: dict[str, float | None] = {}
    for name, task in tasks.items():
        value = given.get(name, getattr(type(task), "settling_tolerance", None))
        out[name] = None if value is None else float(value)
    return out


def last_stay(in_stack: np.ndarray) -> tuple[int, int] | None:
    """The rows ``[start, stop)`` of the last stretch in which ``in_stack`` holds (None: it never does): the
    task's last entry into the stack and the row at which it left (the end of the rows if it stayed)."""
    inside = np.asarray(in_stack, bool)
    if not inside.any():
        return None
    entries = np.flatnonzero(inside & ~np.concatenate([[False], inside[:-1]]))
    start = int(entries[-1])
    out = np.flatnonzero(~inside[start:])
    return start, start + int(out[0]) if out.size else inside.size


def task_metrics(t: np.ndarray, error: np.ndarray, in_stack: np.ndarray, tolerance: float | None,
                 hold: float = 1.0) -> dict:
    """One task's metrics from its error norm ``error`` (K,) at the rows' times ``t`` (K,) [s] and whether it
    was in the stack at each row (``in_stack`` (K,), active or blending):

    - ``rms_error``: RMS of the error over the rows in the stack (NaN: never in it), in the task's unit;
    - ``final_error``: the error at the last row;
    - ``settling_time`` [s]: from the task's last entry into the stack until its error stays within
      ``tolerance`` to the end of that stay (the run's end, or its removal), held there at least ``hold``
      seconds (as the force's settling time); NaN if it never does, has no tolerance or never entered;
    - ``entered_at`` [s]: the time of that last entry (None: never), and ``left_at`` [s] when it left after it.
    """
    t, e, inside = np.asarray(t, float), np.asarray(error, float), np.asarray(in_stack, bool)
    out = {"rms_error": rmse(e[inside]), "final_error": float(e[-1]) if e.size else float("nan"),
           "settling_time": float("nan"), "entered_at": None, "tolerance": tolerance}
    stay = last_stay(inside)
    if stay is None:
        return out
    start, stop = stay
    out["entered_at"] = float(t[start])
    if stop < t.size:
        out["left_at"] = float(t[stop])
    if tolerance is not None:
        out["settling_time"] = settling_time(t[start:stop], e[start:stop], 0.0, tolerance, float(t[start]), hold)
    return out


def max_command_jump(t: np.ndarray, zeta: np.ndarray, start: float, stop: float, tol: float = 1e-9) -> float:
    """The largest ``||zeta[k] - zeta[k-1]||_inf`` over the rows ``k`` with ``start <= t[k] <= stop`` [s]
    (``zeta`` (K, n) the commanded velocity, in its mixed units: m/s and rad/s); NaN without such a row after
    the first. ``tol`` [s] absorbs the rounding of the rows' times."""
    t, z = np.asarray(t, float), np.asarray(zeta, float)
    rows = np.flatnonzero((t >= start - tol) & (t <= stop + tol))
    rows = rows[rows >= 1]
    if rows.size == 0:
        return float("nan")
    return float(np.max(np.abs(z[rows] - z[rows - 1])))


def saturated_fraction(thrust: np.ndarray, lower: np.ndarray, upper: np.ndarray, tol: float = 1e-6) -> float:
    """The fraction of rows of ``thrust`` (K, k) [N] with a thruster within ``tol`` [N] of its limit (the
    allocator's own test); NaN without thrusters or rows."""
    u = np.asarray(thrust, float)
    if u.ndim != 2 or u.shape[0] == 0 or u.shape[1] == 0:
        return float("nan")
    at_limit = (u >= np.asarray(upper) - tol) | (u <= np.asarray(lower) + tol)
    return float(at_limit.any(axis=1).mean())
