"""The compiled inner loop (uvms_wbc._sim.InnerLoop driven by Simulation.run) against the former per-step Python
loop (tests/_python_loop.py, on the Python plant, controller and sensor): every recorded channel equal to 1e-12
(relative to the channel's scale) and the same events, on short runs of the paper's set-up and of a rank-4
vehicle, and (slow) through a contact change and over the full transition scenario."""

import numpy as np
import pytest
from _python_loop import OracleSimulation

from uvms_wbc.force_sensor import ForceSensor
from uvms_wbc.sim.scenario import load_scenario, with_overrides
from uvms_wbc.sim.simulator import Simulation


def test_a_block_of_noise_draws_is_the_stream_of_scalar_samples():
    one, block = ForceSensor(snr_db=10.0, seed=42), ForceSensor(snr_db=10.0, seed=42)
    draws = np.concatenate([block.standard_normals(200), block.standard_normals(57)])
    # measure(0) is 0 + sigma w exactly: the scalar samples' draws, one by one
    np.testing.assert_array_equal([one.measure(0.0) for _ in range(257)], one.noise_std * draws)
    assert ForceSensor(snr_db=np.inf, seed=1).standard_normals(5).size == 0


def _assert_same_run(scenario, duration, controller=None):
    sim = Simulation(scenario, controller, duration=duration)
    # the oracle replays the compiled run's references: the 1 kHz loops are compared, not the warm-started
    # cascade's tolerance (the cascade has its own oracle test, tests/test_core_cascade.py)
    assert sim.every_record == sim.every_stack
    new = sim.run()
    old = OracleSimulation(scenario, controller, duration=duration, zeta_replay=new.arrays["zeta_ref"]).run()
    assert new.complete and old.complete
    assert new.metrics["events"] == old.metrics["events"]
    assert new.arrays.keys() == old.arrays.keys()
    for name, want in old.arrays.items():
        got = new.arrays[name]
        assert got.shape == want.shape, name
        if want.dtype.kind != "f":
            np.testing.assert_array_equal(got, want, err_msg=name)
            continue
        np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want), err_msg=name)
        finite = np.isfinite(want)
        scale = max(1.0, float(np.abs(want[finite]).max())) if finite.any() else 1.0
        np.testing.assert_allclose(got[finite], want[finite], rtol=0, atol=1e-12 * scale, err_msg=name)
    return new


def test_compiled_loop_equals_the_python_loop_on_the_paper_set_up():
    """Filtered sensor, thruster lag, model terms held for 2 control steps: every branch of the compiled step."""
    sc = with_overrides(load_scenario("transition"), {"plant.force_filter_hz": 5.0, "plant.thruster_lag": 0.05,
                                                      "velocity_controller.model_rate": 500.0})
    run = _assert_same_run(sc, 1.0)
    assert np.ptp(run.arrays["force_raw"]) > 0.0           # the noise stream was compared


def test_compiled_loop_equals_the_python_loop_on_a_rank_4_vehicle():
    _assert_same_run(load_scenario("falcon-bravo7"), 1.5)


@pytest.mark.slow
def test_compiled_loop_equals_the_python_loop_through_contact_and_its_change():
    sc = with_overrides(load_scenario("moving-contact"), {"contact_change.time": 4.6055})   # between stack steps
    run = _assert_same_run(sc, 5.5)
    assert run.arrays["force_true"].max() > 5.0
    assert any("contact change" in e["what"] for e in run.metrics["events"])


@pytest.mark.slow
def test_compiled_loop_equals_the_python_loop_over_the_full_transition_scenario():
    run = _assert_same_run(load_scenario("transition"), None)
    assert run.arrays["force_true"].max() > 5.0


def test_a_bound_exceeded_stops_both_loops_at_the_same_step_with_the_same_message():
    from dataclasses import replace

    from uvms_wbc.model import load_uvms
    from uvms_wbc.sim.simulator import SimulationError

    sc = load_scenario("transition")
    messages, rows = [], []
    for cls in (Simulation, OracleSimulation):
        robot = load_uvms()
        sim = cls(sc, duration=2.0, robot=robot)
        q0 = sim.plant.q
        b = robot.bounds
        lo, hi = b.pose_lower.copy(), b.pose_upper.copy()
        lo[2], hi[2] = q0[2] - 2e-3, q0[2] + 2e-3         # depth within 2 mm of the start
        robot.bounds = replace(b, pose_lower=lo, pose_upper=hi)
        with pytest.raises(SimulationError, match="bounds exceeded: pose") as err:
            sim.run()
        messages.append(str(err.value))
        rows.append(sim.arrays["q"])
    assert messages[0] == messages[1]
    assert 1 < len(rows[0]) < 200 and rows[0].shape == rows[1].shape
    np.testing.assert_allclose(rows[0], rows[1], rtol=0, atol=1e-12)
