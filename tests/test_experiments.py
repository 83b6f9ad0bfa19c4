"""The paper's four experiments at full length, asserting the results the README reports (Sec. 5 of the paper).

Each run is the shipped scenario with its own seed; the numbers are those `uvms-wbc compare` prints. A
change that breaks the physics, the solvers or the controllers shows here as a missed result.
"""

import numpy as np
import pytest

from uvms_wbc.sim.experiments import cases
from uvms_wbc.sim.scenario import load_scenario
from uvms_wbc.sim.simulator import Simulation

pytestmark = pytest.mark.slow   # full-length closed-loop runs

F_REF = 10.0

pytestmark = pytest.mark.slow        # four experiments at full length: minutes


def _run(scenario, controller):
    return Simulation(scenario, controller=controller).run().metrics


@pytest.fixture(scope="module")
def transition():
    sc = load_scenario("transition")
    return {c: _run(sc, c) for c in ("cwbc", "hwbc")}


@pytest.fixture(scope="module")
def fixed_contact():
    sc = load_scenario("fixed-contact")
    return {c: _run(sc, c) for c in ("cwbc", "owbc")}


@pytest.fixture(scope="module")
def gain_study():
    return {label: _run(sc, c) for label, (sc, c) in cases(load_scenario("gain-study")).items()}


def _ends_at_the_reference(m):
    assert m["complete"]
    assert abs(m["force_mean_last_2s"] - F_REF) <= 0.5


def test_sec_5_4_cwbc_meets_the_papers_table_3_row(transition):
    f = transition["cwbc"]["force"]
    assert f["rmse"] <= 1.6
    assert f["settling_time"] <= 5.9          # strict: |f - f*| <= 5 % from then to the end
    assert f["overshoot"] <= 1.8
    _ends_at_the_reference(transition["cwbc"])


def test_sec_5_4_the_direct_switch_overshoots_three_times_more(transition):
    cwbc, hwbc = transition["cwbc"]["force"], transition["hwbc"]["force"]
    assert hwbc["overshoot"] >= 3.0 * cwbc["overshoot"]
    assert hwbc["transition_peak_rate"] >= 3.0 * cwbc["transition_peak_rate"]
    _ends_at_the_reference(transition["hwbc"])


def test_sec_5_4_strict_priority_holds_over_the_whole_run(transition):
    for m in transition.values():
        res = m["max_residual"]
        for name in ("L_c", "L_f", "L_q", "L_pr"):          # feasible levels: met at every step
            assert res[name] < 1e-6, name
        assert res["L_ps"] > 1e-3                           # the lowest conflicting level gives way


def test_sec_5_1_the_weighted_controller_overshoots_and_both_end_at_the_reference(fixed_contact):
    cwbc, owbc = fixed_contact["cwbc"]["force"], fixed_contact["owbc"]["force"]
    assert owbc["overshoot"] >= 3.0 * cwbc["overshoot"]
    assert np.isfinite(cwbc["settling_time"]) and np.isfinite(owbc["settling_time"])
    for m in fixed_contact.values():
        _ends_at_the_reference(m)


def test_sec_5_3_the_low_gain_is_slowest_and_the_high_gain_oscillates_most(gain_study):
    f = {label: m["force"] for label, m in gain_study.items()}    # case1 lambda_f, case2 / 5, case3 x 5
    assert f["case2"]["rise_time"] > f["case1"]["rise_time"] > f["case3"]["rise_time"]
    assert f["case2"]["settling_time_smoothed"] > f["case1"]["settling_time_smoothed"]
    assert f["case3"]["overshoot"] > max(f["case1"]["overshoot"], f["case2"]["overshoot"])
    for m in gain_study.values():
        _ends_at_the_reference(m)


def test_sec_5_2_the_force_recovers_from_the_contact_change():
    m = _run(load_scenario("moving-contact"), "cwbc")
    change = m["contact_change"]
    assert change["peak_force"] > F_REF + 5.0                # the wall moved 2 cm nearer: a real jolt
    assert change["recovery_time"] <= 5.0                     # back within 5 % of f*, strictly
    _ends_at_the_reference(m)
