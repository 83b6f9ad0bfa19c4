"""The shipped falcon-bravo7-contact scenario: vision and force on a second robot (example-robot-data's Falcon +
Bravo 7, z up, roll and pitch unactuated), the camera on the jaw, the force task inserted once the jaw
touches the wall. Asserts what the README reports of it."""

import numpy as np
import pytest

import uvms_wbc

pytestmark = pytest.mark.slow      # two 30 s runs


@pytest.fixture(scope="module")
def runs():
    sc = uvms_wbc.load_scenario("falcon-bravo7-contact")
    return {c: uvms_wbc.Simulation(sc, controller=c).run() for c in ("cwbc", "hwbc")}


@pytest.mark.parametrize("controller", ["cwbc", "hwbc"])
def test_the_jaw_touches_the_wall_and_holds_the_force(runs, controller):
    m = runs[controller].metrics
    assert runs[controller].complete
    (event,) = m["events"]
    assert event["what"].startswith("insert force") and 6.0 < event["t"] < 8.0
    assert m["force_mean_last_2s"] == pytest.approx(5.0, abs=1.0)            # f* = 5 N, README: 5.66 N
    assert m["force"]["rmse"] < 0.8                                           # README: 0.61 N
    assert m["task_error_final"]["orient"] < 0.1                              # README: 0.045 rad
    assert m["task_error_final"]["centre"] < 0.02                             # README: 5.5 mm
    # the thrusters never asked for roll or pitch; the hull rolls and pitches only a few degrees
    assert m["max_residual"]["actuation"] < 1e-6
    att = m["roll_pitch_range_deg"]
    assert max(abs(x) for x in att["roll"] + att["pitch"]) < 5.0


def test_the_smooth_insertion_steps_the_command_less_and_the_force_slower(runs):
    cw, hw = runs["cwbc"].metrics, runs["hwbc"].metrics
    jump = hw["events"][0]["max_command_jump"] / cw["events"][0]["max_command_jump"]
    assert jump > 4.0                                                          # README: 7.5x
    assert hw["force"]["transition_peak_rate"] > 1.5 * cw["force"]["transition_peak_rate"]   # README: 2.2x
    contact = runs["cwbc"].arrays["t"] < cw["events"][0]["t"]
    assert np.all(runs["cwbc"].arrays["force_true"][contact][:100] == 0.0)     # no contact at the start
