"""The shipped falcon-bravo7 scenario: example-robot-data's Falcon + Bravo 7 reaches and holds a pose while the
stack changes, roll and pitch held by the restoring moments (its thrusters cannot roll or pitch it)."""

import numpy as np
import pinocchio as pin
import pytest

import uvms_wbc
from uvms_wbc.exceptions import ModelFileError
from uvms_wbc.model.loader import example_robot_data_dir, model_dir, resolve_package_path
from uvms_wbc.sim.experiments import attitude_range, format_pose_table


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


def test_attitude_range_reads_roll_and_pitch_from_quaternions():
    q = np.zeros((2, 7))
    for row, (roll, pitch) in zip(q, ((0.1, -0.2), (-0.3, 0.05)), strict=True):
        quat = pin.Quaternion(pin.rpy.rpyToMatrix(roll, pitch, 0.7))
        row[3:7] = quat.coeffs()                              # x, y, z, w
    out = attitude_range(q)
    np.testing.assert_allclose(out["roll"], np.rad2deg([-0.3, 0.1]))
    np.testing.assert_allclose(out["pitch"], np.rad2deg([-0.2, 0.05]))


def test_pose_table_lists_every_task_and_the_attitude_range():
    row = {"controller": "cwbc", "task_error_final": {"reach": 0.001, "orient": 0.002},
           "max_residual": {"actuation": 3e-11}, "attitude_range": {"roll": [-4.0, 1.0], "pitch": [-2.0, 3.0]},
           "complete": True}
    text = format_pose_table({"scenario": "s", "rows": {"cwbc": row, "hwbc": {**row, "attitude_range": None}},
                              "failures": {}, "kind": "pose"})
    assert "| reach error at the end | orient error at the end |" in text.replace("| run | controller ", "")
    assert "| cwbc | cwbc | 0.0010 | 0.0020 | -4.0 .. 1.0 | -2.0 .. 3.0 | 3.0e-11 | yes |" in text
    assert "| hwbc | cwbc | 0.0010 | 0.0020 | - | - | 3.0e-11 | yes |" in text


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
    att = attitude_range(result.arrays["q"])
    assert max(abs(x) for x in att["roll"] + att["pitch"]) < 8.0
    last = attitude_range(result.arrays["q"][result.arrays["t"] >= sc.duration - 2.0])
    assert att["roll"][1] - att["roll"][0] > 1.0                       # the vehicle did tilt ...
    assert last["roll"][1] - last["roll"][0] < 0.5 and last["pitch"][1] - last["pitch"][0] < 0.5   # ... and settled
