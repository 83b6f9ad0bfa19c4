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
