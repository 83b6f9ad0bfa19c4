"""Force metrics against closed forms."""

import numpy as np
import pytest

from uvms_wbc.sim.metrics import force_metrics, peak_rate, rmse, settling_time


def test_first_order_step_metrics_match_the_closed_form():
    t = np.linspace(0.0, 20.0, 20001)
    t0, tau, f_ref = 2.0, 0.8, 10.0
    f = np.where(t < t0, 0.0, f_ref * (1.0 - np.exp(-(t - t0) / tau)))
    m = force_metrics(t, f, f_ref, t0)
    assert m["settling_time"] == pytest.approx(tau * np.log(1.0 / 0.05), abs=2e-3)   # 5 % band
    assert m["overshoot"] == 0.0
    assert m["rise_time"] == pytest.approx(tau * np.log(10.0), abs=2e-3)                # 90 % of f*
    assert m["settled_at"] == pytest.approx(t0 + m["settling_time"])
    analytic = f_ref * np.sqrt(tau / (2 * 18.0))                    # int_0^18 e^{-2s/tau} ds / 18
    assert m["rmse"] == pytest.approx(analytic, rel=2e-3)


def test_overshoot_and_a_signal_that_never_settles():
    t = np.linspace(0.0, 10.0, 1001)
    f = 10.0 + 3.0 * np.exp(-t) * np.sin(4 * t)
    assert force_metrics(t, f, 10.0, 0.0)["overshoot"] == pytest.approx(np.max(f) - 10.0)
    assert np.isnan(settling_time(t, 10.0 + np.sin(t), 10.0, 0.5, 0.0))
    late = np.where(t < 9.5, 12.0, 10.0)                      # inside the band only for the last 0.5 s
    assert np.isnan(settling_time(t, late, 10.0, 0.5, 0.0))
    assert settling_time(t, late, 10.0, 0.5, 0.0, hold=0.4) == pytest.approx(9.5, abs=0.02)
    assert np.isnan(force_metrics(t, np.full_like(t, 5.0), 10.0, 0.0)["rise_time"])       # never near f*
    assert rmse(np.array([3.0, -4.0])) == pytest.approx(np.sqrt(12.5))


def test_the_window_ends_before_a_contact_change_and_the_transient_is_reported_apart():
    t = np.linspace(0.0, 30.0, 3001)
    f = np.where(t < 4.0, 0.0, 10.0 + 3.0 * np.exp(-(t - 4.0)) * np.sin(3.0 * (t - 4.0)))
    f = np.where((t > 20.0) & (t < 21.0), 18.0, f)               # a spike after a contact change at 20 s
    whole = force_metrics(t, f, 10.0, 4.0)
    windowed = force_metrics(t, f, 10.0, 4.0, t_end=20.0)
    assert whole["overshoot"] == pytest.approx(8.0)
    assert windowed["overshoot"] < 3.0 and windowed["t_end"] < 20.0
    assert windowed["transition_overshoot"] == pytest.approx(windowed["overshoot"])
    late = np.where(t > 15.0, f + 1.5, f)
    assert force_metrics(t, late, 10.0, 4.0, transient=5.0)["transition_overshoot"] < 2.0


def test_smoothed_settling_ignores_a_ripple_but_not_a_trend():
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 20.0, 2001)
    step = np.where(t < 2.0, 0.0, 10.0 * (1.0 - np.exp(-(t - 2.0) / 0.5)))
    noisy = step + 0.3 * rng.standard_normal(t.size)
    m = force_metrics(t, noisy, 10.0, 2.0)
    assert not m["settling_time"] <= 10.0                       # chance excursions beyond 0.5 N: late or never
    assert m["settling_time_smoothed"] < 3.0                     # ~0.5 ln 20 plus the 1 s window
    drift = step + np.where(t > 15.0, 1.0, 0.0)
    assert np.isnan(force_metrics(t, drift, 10.0, 2.0)["settling_time_smoothed"])


def test_peak_rate_of_a_ramp_and_of_a_step():
    t = np.linspace(0.0, 10.0, 1001)
    ramp = np.clip(t - 2.0, 0.0, 4.0) * 2.0                       # 2 N/s from 2 s to 6 s
    assert peak_rate(t, ramp, 2.0, 7.0) == pytest.approx(2.0)
    step = np.where(t < 3.0, 0.0, 8.0)
    assert peak_rate(t, step, 2.0, 7.0) == pytest.approx(8.0 / 0.01)
    assert force_metrics(t, step, 8.0, 2.0)["transition_peak_rate"] == pytest.approx(800.0)


def test_settling_before_a_contact_change_is_measured_on_its_own_segment():
    """A first-order rise settles tau ln 20 after the insertion; a contact change later throws the force out
    of the band and it recovers only near the end of the run. With t_end at the change, the settling time,
    rise time, RMSE and overshoot are those of the first segment alone."""
    t = np.linspace(0.0, 30.0, 30001)
    t0, tau, t_change = 2.0, 0.6, 12.0
    f = np.where(t < t0, 0.0, 10.0 * (1.0 - np.exp(-(t - t0) / tau)))
    after = t >= t_change
    f = np.where(after, 10.0 + 8.0 * np.exp(-(t - t_change) / 2.5), f)      # back in the band ~6.9 s later
    m = force_metrics(t, f, 10.0, t0, t_end=t_change)
    assert m["settling_time"] == pytest.approx(tau * np.log(20.0), abs=2e-3)
    assert m["settled_at"] == pytest.approx(t0 + tau * np.log(20.0), abs=2e-3)
    assert m["rise_time"] == pytest.approx(tau * np.log(10.0), abs=2e-3)
    assert m["overshoot"] == 0.0 and m["t_end"] < t_change
    seg = (t >= t0) & (t < t_change)
    assert m["rmse"] == pytest.approx(np.sqrt(np.mean((f[seg] - 10.0) ** 2)), rel=1e-12)
    whole = force_metrics(t, f, 10.0, t0)
    assert whole["settling_time"] == pytest.approx(t_change + 2.5 * np.log(8.0 / 0.5) - t0, abs=2e-3)
    assert whole["overshoot"] == pytest.approx(8.0, abs=1e-3)


def test_second_order_step_overshoot_and_rise_match_the_closed_form():
    """f = f* (1 - e^(-z w s) (cos(w_d s) + z / sqrt(1 - z^2) sin(w_d s))): peak overshoot
    f* exp(-z pi / sqrt(1 - z^2)) at s = pi / w_d; 90 % first reached where the closed form crosses it."""
    t = np.linspace(0.0, 20.0, 200001)
    t0, z, w = 1.0, 0.3, 4.0
    wd = w * np.sqrt(1.0 - z**2)
    s = np.clip(t - t0, 0.0, None)
    f = 10.0 * (1.0 - np.exp(-z * w * s) * (np.cos(wd * s) + z / np.sqrt(1.0 - z**2) * np.sin(wd * s)))
    m = force_metrics(t, f, 10.0, t0)
    assert m["overshoot"] == pytest.approx(10.0 * np.exp(-z * np.pi / np.sqrt(1.0 - z**2)), rel=1e-6)
    from scipy.optimize import brentq

    def step(x):
        return 10.0 * (1.0 - np.exp(-z * w * x) * (np.cos(wd * x) + z / np.sqrt(1.0 - z**2) * np.sin(wd * x)))

    rise = brentq(lambda x: step(x) - 9.0, 1e-6, np.pi / wd)
    assert m["rise_time"] == pytest.approx(rise, abs=2e-4)
    # the envelope 10 e^(-z w s) sqrt(1 / (1 - z^2)) bounds the error; the last exit from the band is before
    # the envelope enters it and after the last exit of a pure cosine ripple of the same envelope
    settle_env = np.log(10.0 / np.sqrt(1.0 - z**2) / 0.5) / (z * w)
    assert 0.5 * settle_env < m["settling_time"] <= settle_env + 1e-3


def test_rise_time_from_above_and_a_ripple_that_only_the_trailing_mean_removes():
    t = np.linspace(0.0, 20.0, 20001)
    down = np.where(t < 1.0, 20.0, 10.0 + 10.0 * np.exp(-(t - 1.0) / 0.5))
    assert force_metrics(t, down, 10.0, 1.0)["rise_time"] == pytest.approx(0.5 * np.log(10.0), abs=2e-3)
    ripple = np.where(t < 1.0, 0.0, 10.0 + 1.0 * np.sin(2 * np.pi * 5.0 * t))   # +-1 N at 5 Hz: 5 periods/s
    m = force_metrics(t, ripple, 10.0, 1.0)
    assert np.isnan(m["settling_time"])                    # the raw force leaves the 0.5 N band to the end
    # the 1 s trailing mean after x seconds is 10 x plus at most 1 / (10 pi) of ripple: it enters the band
    # (9.5 N) at x = 0.95 s, give or take 0.032 / 10 s
    assert m["settling_time_smoothed"] == pytest.approx(0.95, abs=0.006)


# ---------------------------------------------------------------------- edges of the definitions
T = np.arange(0, 91) / 10.0          # 0.0, 0.1, ..., 9.0 s, exact decimals


def test_settling_counts_from_the_sample_after_the_last_one_outside():
    v = np.full(T.size, 10.0)
    v[:31] = 20.0                                     # outside up to t = 3.0 s
    assert settling_time(T, v, 10.0, 0.5, 1.0) == pytest.approx(2.1)       # settled at 3.1 s
    v[50] = 12.0                                      # one more excursion at 5.0 s
    assert settling_time(T, v, 10.0, 0.5, 1.0) == pytest.approx(4.1)
    single = np.full(T.size, 10.0)
    single[20] = 12.0                                 # a single sample outside
    assert settling_time(T, single, 10.0, 0.5, 0.0) == pytest.approx(2.1)
    assert settling_time(T, np.full(T.size, 10.0), 10.0, 0.5, 0.0) == 0.0   # never outside
    on_band = np.full(T.size, 10.5)                   # exactly on the band's edge counts as inside
    assert settling_time(T, on_band, 10.0, 0.5, 0.0) == 0.0


def test_settling_window_starts_at_t0_inclusive_and_needs_the_last_sample_inside():
    v = np.full(T.size, 10.0)
    v[10] = 20.0                                      # outside exactly at t0 = 1.0
    assert settling_time(T, v, 10.0, 0.5, 1.0) == pytest.approx(0.1)
    v = np.full(T.size, 10.0)
    v[-1] = 20.0                                      # only the last sample outside
    assert np.isnan(settling_time(T, v, 10.0, 0.5, 0.0))
    v = np.full(T.size, 10.0)
    v[-2] = 20.0                                      # outside at 8.9 s, back at 9.0 s
    assert settling_time(T, v, 10.0, 0.5, 0.0, hold=0.0) == pytest.approx(9.0)
    assert np.isnan(settling_time(T, v, 10.0, 0.5, 0.0))
    assert np.isnan(settling_time(T, v, 10.0, 0.5, 10.0))                    # t0 after the end
    assert settling_time(T, np.full(T.size, 10.0), 10.0, 0.5, 9.0) == 0.0    # one sample, inside


def test_settling_must_hold_for_the_hold_time_exactly():
    v = np.full(T.size, 10.0)
    v[:80] = 20.0                                     # settled at 8.0 s: 1.0 s left of the run
    assert settling_time(T, v, 10.0, 0.5, 0.0) == pytest.approx(8.0)          # default hold = 1 s
    assert np.isnan(settling_time(T, v, 10.0, 0.5, 0.0, hold=1.05))
    v[:85] = 20.0                                     # settled at 8.5 s: only 0.5 s left
    assert np.isnan(settling_time(T, v, 10.0, 0.5, 0.0))


def test_rise_time_edges():
    from uvms_wbc.sim.metrics import rise_time

    v = np.where(T < 2.0, 0.0, 10.0)
    assert rise_time(T, v, 10.0, 1.0) == pytest.approx(1.0)                  # first sample at 2.0 s
    assert rise_time(T, np.full(T.size, 10.0), 10.0, 1.0) == 0.0              # already there at t0
    v = np.where(T < 3.0, 0.0, 5.0)                                           # exactly on the edge counts
    assert rise_time(T, v, 10.0, 0.0, fraction=0.5) == pytest.approx(3.0)


def test_peak_rate_window_edges():
    step_at = np.where(T < 2.05, 0.0, 1.0)            # the jump is between 2.0 and 2.1 s
    assert peak_rate(T, step_at, 2.0, 5.0) == pytest.approx(10.0)             # both samples in [t0, t1)
    late = np.where(T < 5.05, 0.0, 1.0)               # between 5.0 and 5.1: outside [2, 5)
    assert peak_rate(T, late, 2.0, 5.0) == 0.0
    early = np.where(T < 1.05, 0.0, 1.0)              # before the window
    assert peak_rate(T, early, 2.0, 5.0) == 0.0
    edge = np.where(T < 4.95, 0.0, 1.0)               # between 4.9 and 5.0: 5.0 is outside [2, 5)
    assert peak_rate(T, edge, 2.0, 5.0) == 0.0
    assert peak_rate(T, step_at, 2.0, 2.15) == pytest.approx(10.0)           # two samples are enough
    assert np.isnan(peak_rate(T, step_at, 2.0, 2.05))                         # one is not
    assert np.isnan(rmse(np.array([])))


def test_the_transient_window_is_five_seconds_from_the_insertion_inclusive():
    f = np.full(T.size, 10.0)
    f[55] = 14.0                                      # at 5.5 s: 4.5 s after an insertion at 1.0 s
    m = force_metrics(T, f, 10.0, 1.0)
    assert m["transition_overshoot"] == pytest.approx(4.0)
    f[55], f[65] = 10.0, 14.0                         # at 6.5 s: past the transient
    assert force_metrics(T, f, 10.0, 1.0)["transition_overshoot"] == 0.0
    f[65], f[10] = 10.0, 13.0                         # at the insertion sample itself
    assert force_metrics(T, f, 10.0, 1.0)["transition_overshoot"] == pytest.approx(3.0)
    f[10], f[60] = 10.0, 13.0                         # at 6.0 s = t_insert + transient: outside [t, t + 5)
    assert force_metrics(T, f, 10.0, 1.0)["transition_overshoot"] == 0.0


def test_a_trailing_mean_shorter_than_a_sample_is_the_force_itself():
    v = np.where(T < 3.0, 0.0, 10.0)
    v[40] = 20.0
    m = force_metrics(T, v, 10.0, 1.0, smooth=0.01)
    assert m["settling_time_smoothed"] == pytest.approx(m["settling_time"]) == pytest.approx(3.1)


def test_the_trailing_mean_grows_over_the_first_window_and_empty_windows_are_nan():
    f = np.full(T.size, 10.0)                          # at f* from the first sample
    m = force_metrics(T, f, 10.0, 0.0)
    assert m["settling_time_smoothed"] == 0.0          # the mean of the samples so far, not of a full window
    step = np.where(T < 3.0, 0.0, 10.0)
    m = force_metrics(T, step, 10.0, 1.0, t_end=6.05)
    assert m["t_end"] == pytest.approx(6.0)            # the last sample before t_end
    empty = force_metrics(T, step, 10.0, 20.0)          # insertion after the end of the run
    for key in ("rmse", "overshoot", "transition_overshoot", "t_end", "rise_time"):
        assert np.isnan(empty[key]), key


# ---------------------------------------------------------------- every stack's metrics, by hand
def test_last_stay_is_the_last_entry_and_the_row_it_left_at():
    from uvms_wbc.sim.metrics import last_stay

    assert last_stay([False, False]) is None and last_stay([]) is None
    assert last_stay([True, True, False, True, True, False, False]) == (3, 5)
    assert last_stay([False, True, True]) == (1, 3)                 # stayed to the end
    assert last_stay([True]) == (0, 1)
    assert last_stay([True, False, False, True]) == (3, 4)


def test_task_metrics_of_an_exponential_decay_from_its_entry():
    from uvms_wbc.sim.metrics import task_metrics

    t = np.arange(0.0, 10.0, 0.01)
    inside = t >= 2.0
    e = np.where(inside, np.exp(-(t - 2.0)), 5.0)               # 5 outside the stack, then e^-(t - 2)
    m = task_metrics(t, e, inside, tolerance=0.01)
    # in the band from the first sample after the last one outside: e^-(t - 2) <= 0.01 at t - 2 >= ln 100
    assert m["settling_time"] == pytest.approx(np.log(100.0), abs=0.011)
    assert m["entered_at"] == pytest.approx(2.0) and "left_at" not in m and m["tolerance"] == 0.01
    assert m["rms_error"] == pytest.approx(np.sqrt(np.mean(e[inside] ** 2)), rel=1e-12)
    assert m["final_error"] == e[-1]
    # removed at t = 4 s: the stay ends there, the error need only settle before it
    inside_until = inside & (t < 4.0)
    m = task_metrics(t, e, inside_until, tolerance=0.5, hold=1.0)
    assert m["left_at"] == pytest.approx(4.0)
    assert m["settling_time"] == pytest.approx(np.log(2.0), abs=0.011)
    assert np.isnan(task_metrics(t, e, inside, tolerance=None)["settling_time"])
    never = task_metrics(t, e, np.zeros_like(inside), tolerance=0.01)
    assert never["entered_at"] is None and np.isnan(never["rms_error"]) and np.isnan(never["settling_time"])
    assert np.isnan(task_metrics(t[:0], e[:0], inside[:0], tolerance=0.1)["final_error"])


def test_the_command_jump_is_the_largest_step_of_any_component_within_the_window():
    from uvms_wbc.sim.metrics import max_command_jump

    t = np.arange(0.0, 1.0, 0.1)
    z = np.zeros((t.size, 3))
    z[4:, 1] = 0.5                       # a step of 0.5 between rows 3 and 4 (t = 0.4)
    z[7:, 2] = -2.0                      # and of 2 between rows 6 and 7 (t = 0.7)
    assert max_command_jump(t, z, 0.35, 0.45) == 0.5
    assert max_command_jump(t, z, 0.4, 0.4) == 0.5               # the window's ends belong to it
    assert max_command_jump(t, z, 0.0, 1.0) == 2.0
    assert max_command_jump(t, z, 0.5, 0.6) == 0.0
    assert max_command_jump(t, z, 0.7 + 1e-12, 0.9) == 2.0        # the rows' times rounded
    assert np.isnan(max_command_jump(t, z, 0.0, 0.05))            # only the first row: no step
    assert np.isnan(max_command_jump(t, z, 2.0, 3.0))


def test_the_saturated_fraction_counts_rows_with_any_thruster_at_either_limit():
    from uvms_wbc.sim.metrics import saturated_fraction

    lower, upper = np.array([-10.0, -5.0]), np.array([10.0, 5.0])
    u = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, -5.0 + 1e-7], [9.9, 4.9], [-10.0, 5.0]])
    assert saturated_fraction(u, lower, upper) == 3 / 5
    assert saturated_fraction(u, lower, upper, tol=0.2) == 4 / 5
    assert np.isnan(saturated_fraction(np.zeros((0, 2)), lower, upper))
    assert np.isnan(saturated_fraction(np.zeros((4, 0)), lower[:0], upper[:0]))
    assert np.isnan(saturated_fraction(np.zeros(4), lower, upper))


def test_task_tolerances_take_the_scenarios_value_over_the_types_default():
    from uvms_wbc.sim.metrics import task_tolerances

    class Banded:
        settling_tolerance = 0.02

    class Unbanded:
        settling_tolerance = None

    out = task_tolerances({"a": Banded(), "b": Unbanded(), "c": Banded(), "d": object()}, {"c": 1, "b": 0.5})
    assert out == {"a": 0.02, "b": 0.5, "c": 1.0, "d": None} and type(out["c"]) is float


def test_the_edges_of_the_jump_window_the_one_row_record_and_the_hold_of_a_task():
    from uvms_wbc.sim.metrics import max_command_jump, saturated_fraction, task_metrics

    t = np.arange(0.0, 0.5, 0.1)
    z = np.zeros((t.size, 2))
    z[1:, 0] = 0.3                           # the step between the first two rows
    assert max_command_jump(t, z, 0.0, 0.15) == pytest.approx(0.3)
    assert saturated_fraction(np.array([[10.0, 0.0]]), np.array([-10.0, -5.0]), np.array([10.0, 5.0])) == 1.0
    tt = np.arange(0.0, 3.0, 0.01)
    e = np.where(tt < 2.2, 1.0, 0.0)          # in the band 0.8 s before the end
    inside = np.ones_like(tt, bool)
    assert np.isnan(task_metrics(tt, e, inside, tolerance=0.1)["settling_time"])        # held less than 1 s
    assert task_metrics(tt, e, inside, tolerance=0.1, hold=0.5)["settling_time"] == pytest.approx(2.2, abs=0.011)
