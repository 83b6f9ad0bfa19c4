"""The shipped falcon-bravo7 scenario: example-robot-data's Falcon + Bravo 7 reaches and holds a pose while the
stack changes, roll and pitch held by the restoring moments (its thrusters cannot roll or pitch it)."""

import numpy as np
import pytest

import uvms_wbc
from uvms_wbc.exceptions import ModelFileError
from uvms_wbc.model.loader import example_robot_data_dir, model_dir, resolve_package_path


def test_package_paths_resolve_to_the_shipped_and_example_robot_data_files():
    assert resolve_package_path("package://uvms_wbc/models/falcon_bravo7.toml") == model_dir() / "falcon_bravo7.toml"
    assert resolve_package_path("package://example-robot-data/robots/x.urdf") == (
        example_robot_data_dir() / "example-robot-data/robots/x.urdf")
    assert resolve_package_path("relative/file.urdf") is None
    with pytest.raises(ModelFileError, match="unknown package 'nowhere'"):
        resolve_package_path("package://nowhere/a.urdf")


def test_the_scenario_names_the_falcon_and_its_trimmed_parameters():
    sc = uvms_wbc.load_scenario("falcon-bravo7")
    assert sc.model.urdf.is_file() and sc.model.urdf.name == "falcon_bravo7_no_ee.urdf"
    assert sc.model.params == model_dir() / "falcon_bravo7.toml"
    assert not sc.needs_vision
    assert [e.action for e in sc.stack.events] == ["add", "add", "swap", "remove"]


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["cwbc", "hwbc"])
def test_falcon_reaches_and_holds_the_pose_with_roll_and_pitch_held(controller):
    sc = uvms_wbc.load_scenario("falcon-bravo7")
    sim = uvms_wbc.Simulation(sc, controller=controller)
    result = sim.run()
    assert result.complete
    assert [e["what"] for e in result.metrics["events"]] == [
        "insert reach", "insert orient", "swap posture / station", "remove posture"]
    final = result.metrics["task_error_final"]
    assert final["reach"] < 5e-3 and final["orient"] < np.deg2rad(0.5)
    # the thrusters never asked to roll or pitch: the actuation level holds to solver precision
    assert result.metrics["max_residual"]["actuation"] < 1e-6
    att = result.metrics["roll_pitch_range_deg"]
    assert max(abs(x) for x in att["roll"] + att["pitch"]) < 8.0
    assert att["roll"][1] - att["roll"][0] > 1.0                       # the vehicle did tilt ...
    q_last = result.arrays["q"][result.arrays["t"] >= sc.duration - 2.0]
    roll_pitch = np.array([sim.robot.pose_vector(q)[3:5] for q in q_last])
    assert np.all(np.rad2deg(np.ptp(roll_pitch, axis=0)) < 0.5)        # ... and settled
