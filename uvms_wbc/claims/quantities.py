"""Per-run quantities behind the claims: numbers computed from one run's recorded arrays and metrics.

:func:`run_quantities` is what a claims sweep hands to :func:`uvms_wbc.sim.sweep.run_sweep` (it runs on the
workers and pickles by reference). Every quantity is a float in SI units, NaN where it does not apply (no
force task, no contact change, a force that never rose). Our definitions (the paper gives none):

- ``t_f``: the time the force task L_f entered the stack; ``f``: the true (noise-free) normal force; ``f*``
  its reference; ``t_c``: the contact change, if the scenario has one; ``T``: the end of the run.
- **force ripple** [N]: the RMS of ``f - f*`` on the *steady* windows ``[t_f + 5 s, t_c)`` and
  ``[t_c + 5 s, T]`` (5 s after each transient: the transient window of :mod:`uvms_wbc.sim.metrics`); its
  *slow* part is that of the trailing 1 s mean of ``f`` about ``f*`` (drifts and offsets below about 1 Hz), its
  *fast* part that of ``f`` minus its centred 1 s mean taken within each window (oscillations above about
  1 Hz); and the *fluctuation* alone, the RMS of ``f`` about each window's own mean (the ripple without the
  steady offset).
- **transition fluctuation** [N]: the RMS of ``f - f*`` on ``[t_f + t_90, t_f + 5 s)``, from the moment the
  force first comes within 10 % of ``f*`` (the rise time) to the end of the transient: how far the force swings
  about its reference once it got there (a slower rise is not counted as a fluctuation).
- **feature errors**: the RMS over the run of ``||(x_n, y_n) - (x_n*, y_n*)||`` [m] and of the end-effector's
  attitude error, the angle ``2 acos |<eta, eta*>|`` between the recorded and the reference quaternion [rad];
  and the RMS over the last 2 s of the tangential feature error [m].
- **velocity fluctuations**: the RMS over the run of the deviation of a velocity group from its own centred
  1 s moving average (the part faster than about 1 Hz): vehicle linear [m/s], vehicle angular [rad/s] (the
  first six entries of ``v``), joints [rad/s] (the rest); and the same from ``t_f`` on (``..._in_contact``).

``version`` (:data:`VERSION`) says which definitions a stored set of quantities follows.
"""

from __future__ import annotations

import math

import numpy as np

from uvms_wbc.sim.simulator import RunResult

VERSION = 2
"""The definitions' version, stored with each run's quantities: a change of any definition above bumps it."""
STEADY_AFTER = 5.0
"""[s] how long after the insertion of L_f (and after a contact change) the force counts as steady."""
SMOOTH = 1.0
"""[s] the window of the moving averages that split slow motion from fluctuations."""
FINAL = 2.0
"""[s] the last part of the run over which the final errors are taken (as ``force_mean_last_2s``)."""

NAN = float("nan")
FORCE_METRICS = ("rmse", "settling_time", "settling_time_smoothed", "overshoot", "rise_time", "settled_at",
                 "transition_overshoot", "transition_peak_rate", "t_insert")
"""The contact-force metrics of :func:`uvms_wbc.sim.metrics.force_metrics` copied into the quantities."""


def centred_mean(x: np.ndarray, window: int) -> np.ndarray:
    """The centred moving average of ``x`` (rows: samples) over ``window`` samples, edges padded with the
    first and last rows; same shape as ``x``."""
    x = np.asarray(x, float)
    flat = x.reshape(len(x), -1)
    window = max(1, min(int(window), len(x)))
    before, after = window // 2, window - 1 - window // 2
    padded = np.concatenate([np.repeat(flat[:1], before, 0), flat, np.repeat(flat[-1:], after, 0)])
    c = np.cumsum(np.vstack([np.zeros((1, flat.shape[1])), padded]), axis=0)
    return ((c[window:] - c[:-window]) / window).reshape(x.shape)


def trailing_mean(x: np.ndarray, window: int) -> np.ndarray:
    """The mean of ``x`` over the last ``window`` samples (fewer at the start), as the metrics' smoothed force."""
    x = np.asarray(x, float)
    c = np.concatenate([[0.0], np.cumsum(x)])
    i = np.arange(1, len(x) + 1)
    lo = np.maximum(0, i - int(window))
    return (c[i] - c[lo]) / (i - lo)


def rms(x: np.ndarray) -> float:
    """Root mean square of the rows' norms of ``x`` (NaN for no rows), in its unit."""
    x = np.asarray(x, float)
    if x.size == 0:
        return NAN
    sq = x**2 if x.ndim == 1 else np.sum(x.reshape(len(x), -1) ** 2, axis=1)
    return float(np.sqrt(np.mean(sq)))


def steady_windows(t: np.ndarray, t_insert: float, t_change: float | None) -> list[np.ndarray]:
    """The samples of each steady window (see the module doc), as masks; empty windows left out."""
    if not math.isfinite(t_insert):
        return []
    if t_change is None:
        windows = [t >= t_insert + STEADY_AFTER]
    else:
        windows = [(t >= t_insert + STEADY_AFTER) & (t < t_change), t >= t_change + STEADY_AFTER]
    return [w for w in windows if w.any()]


def steady_mask(t: np.ndarray, t_insert: float, t_change: float | None) -> np.ndarray:
    """The samples of the steady windows together (see the module doc)."""
    out = np.zeros(t.shape, bool)
    for w in steady_windows(t, t_insert, t_change):
        out |= w
    return out


def quaternion_angle(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """The rotation angle [rad] between unit quaternions, row by row (either sign of a quaternion)."""
    dot = np.abs(np.sum(np.asarray(q, float) * np.asarray(q_ref, float), axis=1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


def force_quantities(t: np.ndarray, f: np.ndarray, f_ref: float, metrics: dict) -> dict[str, float]:
    """The force quantities of the module doc from the time ``t`` [s], true force ``f`` [N], its reference
    ``f_ref`` [N] and the run's metrics (for ``t_f``, the rise time and the contact change)."""
    force = metrics.get("force") or {}
    out = {k: float(force.get(k, NAN)) for k in FORCE_METRICS}
    change = metrics.get("contact_change") or {}
    out["recovery_time"] = float(change.get("recovery_time", NAN))
    out["recovery_time_smoothed"] = float(change.get("recovery_time_smoothed", NAN))
    out["contact_peak_force"] = float(change.get("peak_force", NAN))
    last = t >= t[-1] - FINAL
    out["final_force_error"] = float(abs(f[last].mean() - f_ref)) if math.isfinite(f_ref) else NAN
    t_f = out["t_insert"]
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    window = max(1, round(SMOOTH / dt))
    windows = steady_windows(t, t_f, change.get("time"))
    steady = steady_mask(t, t_f, change.get("time"))
    e = f - f_ref
    out["force_ripple"] = rms(e[steady]) if steady.any() else NAN
    out["force_ripple_slow"] = rms(trailing_mean(f, window)[steady] - f_ref) if steady.any() else NAN
    # within each window: a centred mean across the contact change would see its jump
    fast = [f[w] - centred_mean(f[w], window) for w in windows]
    about_mean = [f[w] - f[w].mean() for w in windows]
    out["force_ripple_fast"] = rms(np.concatenate(fast)) if windows else NAN
    out["force_fluctuation"] = rms(np.concatenate(about_mean)) if windows else NAN
    rise = out["rise_time"]
    if math.isfinite(t_f) and math.isfinite(rise):
        window_tr = (t >= t_f + rise) & (t < t_f + STEADY_AFTER)
        out["transition_fluctuation"] = rms(e[window_tr]) if window_tr.any() else NAN
    else:
        out["transition_fluctuation"] = NAN
    return out


def motion_quantities(arrays: dict[str, np.ndarray], t_insert: float = NAN) -> dict[str, float]:
    """The feature errors and velocity fluctuations of the module doc from a run's recorded channels (``t_insert``
    [s]: when L_f entered, for the fluctuations in contact)."""
    t = arrays["t"]
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    window = max(1, round(SMOOTH / dt))
    v = arrays["v"]
    wiggle = v - centred_mean(v, window)
    out = {"vehicle_linear_fluctuation": rms(wiggle[:, :3]), "vehicle_angular_fluctuation": rms(wiggle[:, 3:6]),
           "joint_fluctuation": rms(wiggle[:, 6:])}
    contact = t >= t_insert if math.isfinite(t_insert) else np.zeros(t.shape, bool)
    for name, part in (("vehicle_linear", slice(0, 3)), ("vehicle_angular", slice(3, 6)), ("joint", slice(6, None))):
        out[f"{name}_fluctuation_in_contact"] = rms(wiggle[contact, part]) if contact.any() else NAN
    if "s" in arrays:
        tangential = arrays["s"][:, :2] - arrays["s_ref"][:, :2]
        out["tangential_rms"] = rms(tangential)
        out["tangential_final"] = rms(tangential[t >= t[-1] - FINAL])
        out["quaternion_rms"] = rms(quaternion_angle(arrays["quat_ee"], arrays["quat_ee_ref"]))
    return out


def run_quantities(result: RunResult) -> dict[str, float]:
    """Every quantity of the module doc for one finished run (the hook a claims sweep runs on its workers)."""
    a = result.arrays
    t_insert = float((result.metrics.get("force") or {}).get("t_insert", NAN))
    out: dict[str, float] = {"version": float(VERSION), **motion_quantities(a, t_insert)}
    if "force_true" in a and a["t"].size:
        f_ref = float(a["force_ref"][0]) if a["force_ref"].size else NAN
        out.update(force_quantities(a["t"], a["force_true"], f_ref, result.metrics))
    return out
