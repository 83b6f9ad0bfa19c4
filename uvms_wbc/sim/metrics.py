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
"""

from __future__ import annotations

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
