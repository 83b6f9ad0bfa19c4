"""Metrics of a run (our definitions: the paper gives none; PAPER-EQUATIONS §7).

On the true (noise-free) normal force from the moment the force task enters the stack, ``t_f``:
- RMSE of ``f - f*``;
- settling time: from ``t_f`` until ``|f - f*|`` stays within ``band`` (5 %) of ``f*`` to the end;
- overshoot: ``max(f) - f*`` (0 if the force never exceeds ``f*``).
"""

from __future__ import annotations

import numpy as np


def rmse(error: np.ndarray) -> float:
    e = np.asarray(error, float)
    return float(np.sqrt(np.mean(e**2))) if e.size else float("nan")


def settling_time(t: np.ndarray, value: np.ndarray, target: float, band: float, t0: float) -> float:
    """Time after ``t0`` until ``|value - target| <= band`` holds to the end (NaN if it never does)."""
    mask = t >= t0
    tt, err = t[mask], np.abs(value[mask] - target)
    if tt.size == 0 or err[-1] > band:
        return float("nan")
    outside = np.flatnonzero(err > band)
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    return float(tt[min(last + 1, tt.size - 1)] - t0)


def force_metrics(t: np.ndarray, force: np.ndarray, f_ref: float, t_insert: float, band: float = 0.05) -> dict:
    """RMSE [N], settling time [s], overshoot [N] of the force from ``t_insert`` (see the module doc)."""
    mask = t >= t_insert
    f = force[mask]
    return {
        "rmse": rmse(f - f_ref),
        "settling_time": settling_time(t, force, f_ref, band * abs(f_ref), t_insert),
        "overshoot": float(max(0.0, f.max() - f_ref)) if f.size else float("nan"),
        "t_insert": float(t_insert),
    }
