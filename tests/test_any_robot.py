"""The toolkit on a robot it does not ship: a box hull with a 3-link arm (tests/data/box_arm.urdf), its
scenario in the file schema (tests/data/box_arm_reach.toml), run through the command line in CWBC and HWBC."""

from pathlib import Path

import numpy as np
import pytest

from uvms_wbc.cli import main
from uvms_wbc.sim.recorder import load_run
from uvms_wbc.sim.scenario import load_scenario

pytestmark = pytest.mark.slow   # closed-loop runs of the test robot through the CLI

DATA = Path(__file__).parent / "data"
SCENARIO = DATA / "box_arm_reach.toml"
TARGET = np.array([1.3, 0.25, 5.0])


@pytest.fixture(scope="module", params=["cwbc", "hwbc"])
def run(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(request.param)
    code = main(["run", str(SCENARIO), "--controller", request.param, "--out", str(out), "--quiet"])
    assert code == 0
    return request.param, load_run(out), out


def _column(run, name):
    names = run.attrs["level_names"]
    return names.index(name)


def test_the_run_has_no_vision_set_up_and_the_scenarios_tasks(run):
    _, r, out = run
    assert r.complete
    assert r.attrs["level_names"] == ["limits", "attitude", "posture", "reach"]
    for name in ("s", "force_true", "force_measured", "p_tool"):
        assert name not in r.arrays, name                      # no camera, wall or sensor
    assert "target_points_I" not in r.attrs
    assert (out / "commands.png").is_file() and (out / "replay.html").is_file()
    assert not (out / "vehicle_velocity.png").exists()              # the paper's figures: its set-up only


def test_the_added_task_enters_smoothly_or_at_once(run):
    mode, r, _ = run
    t, alpha = r["t"], r["alpha"]
    pos = r["level_position"][:, _column(r, "reach")]
    assert np.all(pos[t < 1.0] == -1)                           # not in the stack before its event
    window = (t >= 1.0) & (t <= 2.0)
    if mode == "cwbc":
        a = alpha[window]
        assert a[0] == 0.0 and a[-1] == 1.0 and np.all(np.diff(a) >= -1e-12)      # one monotone ramp 0 -> 1
        assert np.all(np.isfinite(a)) and 0.2 < a[len(a) // 2] < 0.8
        assert pos[np.searchsorted(t, 2.05)] == 3                # at the bottom once the ramp is over
    else:
        assert pos[np.searchsorted(t, 1.0)] == 3                 # HWBC switches at the event
        assert np.isfinite(alpha).sum() <= 3                      # only the switching rows carry alpha = 1


def test_the_swap_reorders_the_two_tasks_and_the_removed_task_leaves(run):
    _, r, _ = run
    t = r["t"]
    reach = r["level_position"][:, _column(r, "reach")]
    posture = r["level_position"][:, _column(r, "posture")]
    before, after = np.searchsorted(t, 2.9), np.searchsorted(t, 4.2)
    assert (posture[before], reach[before]) == (2, 3)
    assert (reach[after], posture[after]) == (2, 3)
    assert np.all(posture[t > 5.6] == -1) and np.all(reach[t > 5.6] == 2)
    assert np.all(np.isnan(r["level_residual"][t > 5.6, _column(r, "posture")]))


def test_the_target_frame_converges_and_strict_levels_keep_zero_residual(run):
    _, r, _ = run
    err = np.linalg.norm(r["p_ee"] - TARGET, axis=1)
    assert err[0] > 0.4 and err[-1] < 5e-3                       # from 0.42 m away to within 5 mm
    res = r["level_residual"]
    for name in ("limits", "attitude"):
        assert np.nanmax(res[:, _column(r, name)]) < 1e-6, name
    eta_roll_pitch = np.abs(r["q"][:, 3:5])                       # the hull stays level (quaternion x, y)
    assert eta_roll_pitch.max() < 0.02


def test_the_scenario_file_needs_no_paper_sections():
    sc = load_scenario(SCENARIO)
    assert not sc.needs_vision and sc.rates.plant == 1000.0 and sc.plant.model_error == 0.0   # defaults
    assert sc.model.urdf == (DATA / "box_arm.urdf").resolve()
    assert [e.action for e in sc.stack.events] == ["add", "swap", "remove"]


def test_compare_on_a_robot_without_a_wall_tabulates_the_task_errors(tmp_path):
    from uvms_wbc.sim.experiments import compare

    table = compare(load_scenario(SCENARIO), tmp_path, controllers=("hwbc",), duration=1.5)
    text = (tmp_path / "table.md").read_text()
    assert "| task | run | controller | error at the end |" in text and "RMSE (N)" not in text
    row = table["rows"]["hwbc"]
    reach = row["task_error_final"]["reach"]
    assert 0.3 < reach < 0.41                           # 0.42 m at the start, at most 0.2 m/s for 0.5 s
    assert f"| attitude [rad] | hwbc | hwbc | {row['task_error_final']['attitude']:.4f} |" in text
    assert row["tasks"]["reach"]["final_error"] == reach and row["tasks"]["reach"]["unit"] == "m"
