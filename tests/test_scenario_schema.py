"""The scenario file's schema: its parser tables, defaults, events and the errors that name the file, the
table and the key (through the command line: one line, exit code 2)."""

from pathlib import Path

import numpy as np
import pytest

import uvms_wbc
from uvms_wbc.cli import main
from uvms_wbc.config_reader import Key
from uvms_wbc.exceptions import ModelFileError, ParameterError
from uvms_wbc.sim.scenario import (
    EVENT_KEYS,
    ROOT_KEYS,
    SECTIONS,
    SIGNALS,
    TASK_KEYS,
    load_scenario,
    parse_scenario,
    with_model,
    with_overrides,
)

DATA = Path(__file__).parent / "data"
BASE = (DATA / "box_arm_reach.toml").read_text()


def _file(tmp_path, text, name="mine.toml"):
    for f in ("box_arm.urdf", "box_arm.toml"):
        (tmp_path / f).write_text((DATA / f).read_text())
    path = tmp_path / name
    path.write_text(text)
    return path


def _error(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err                      # one line
    return err


BAD = {
    "unknown task type": (('type = "frame_position"', 'type = "frame_pos"'),
                          r"mine.toml.tasks\[3\] \('reach'\).type: unknown task type 'frame_pos' .*known types: "
                          r"collision_avoidance, ee_orientation, field_of_view, frame_orientation, frame_position, "
                          r"joint_limits"),
    "event after the end": (("at = 5.0", "at = 9.0"),
                            r"mine.toml.stack.events\[2\].at: 9 s is after the run's end \(8 s\)"),
    "swap of a task not in the stack": (('tasks = ["reach", "posture"]', 'tasks = ["reach", "gripper"]'),
                                        r"mine.toml.stack.events\[1\].tasks: cannot swap 'gripper': it is not in "
                                        r"the stack"),
    "when on an unknown signal": (('at = 1.0\naction = "add"', 'when = "depth < 3"\naction = "add"'),
                                  r"mine.toml.stack.events\[0\].when: unknown signal 'depth' \(signals: a_n"),
    "when on a vision signal without vision": (('at = 1.0\naction = "add"', 'when = "a_n < 3"\naction = "add"'),
                                               r"events\[0\].when: signal 'a_n' needs the vision/force set-up"),
    "misspelled task key": (("gain = 0.5", "gian = 0.5"),
                            r"mine.toml.tasks\[2\] \('posture'\): unknown key\(s\) 'gian' \(did you mean 'gain'\?\)"),
    "remove a task not in the stack": (('task = "posture"\nduration = 0.5', 'task = "reach2"\nduration = 0.5'),
                                       r"events\[2\].task: unknown task 'reach2'"),
    "events out of order": (("at = 3.0", "at = 0.5"), r"events\[1\].at: 0.5 s is before the event listed above"),
    "bad condition": (('at = 1.0\naction = "add"', 'when = "reach.error less 3"\naction = "add"'),
                      r"events\[0\].when: cannot read 'reach.error less 3'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_input_names_the_file_the_table_and_the_key(case, tmp_path, capsys):
    (old, new), pattern = BAD[case]
    assert old in BASE
    path = _file(tmp_path, BASE.replace(old, new))
    err = _error(capsys, ["run", str(path), "--duration", "0.1", "--quiet", "--no-plots", "--no-replay",
                          "--out", str(tmp_path / "o")])
    assert np.any([__import__("re").search(pattern, err)]), err
    assert not (tmp_path / "o").exists()                  # refused before anything ran


def test_removing_the_last_task_is_refused(tmp_path, capsys):
    text = ('name = "solo"\nduration = 2.0\n[model]\nurdf = "box_arm.urdf"\nparams = "box_arm.toml"\n'
            '[[tasks]]\nname = "p"\ntype = "posture"\njoints = [0, 0, 0]\n[stack]\ninitial = ["p"]\n'
            '[[stack.events]]\nat = 1.0\naction = "remove"\ntask = "p"\n')
    err = _error(capsys, ["run", str(_file(tmp_path, text)), "--quiet"])
    assert "mine.toml.stack.events[0].task: cannot remove 'p', the last task of the stack" in err


def test_a_typo_in_extends_lists_the_scenarios(tmp_path, capsys):
    err = _error(capsys, ["run", str(_file(tmp_path, 'extends = "transitoin"\n')), "--quiet"])
    assert "mine.toml.extends: no scenario 'transitoin' (did you mean 'transition'?)" in err
    assert "fixed-contact, gain-study, moving-contact, transition" in err


def test_overrides_are_blamed_for_their_own_errors(capsys):
    err = _error(capsys, ["run", "transition", "--set", "plant.force_filter_hz=-1", "--quiet"])
    assert err == "uvms-wbc: error: --set plant.force_filter_hz: must be in [0, 50000] Hz, got -1"
    err = _error(capsys, ["run", "transition", "--set", "tasks.L_f.rows=a_n", "--quiet"])
    assert err.startswith("uvms-wbc: error: --set tasks.L_f.rows: unknown key(s) 'rows' (did you mean 'row'?)")
    assert "transition.toml" not in err
    err = _error(capsys, ["run", "transition", "--set", "tasks.L_x.gain=1", "--quiet"])
    assert "--set tasks.L_x.gain: no entry 'L_x' in tasks (L_c, L_f" in err


def test_a_scenario_that_extends_without_a_name_is_named_after_its_file(tmp_path):
    path = _file(tmp_path, 'extends = "fixed-contact"\nduration = 2.0\n', "my-variant.toml")
    sc = load_scenario(path)
    assert sc.name == "my-variant" and sc.duration == 2.0 and sc.task("L_ps").values["radius"] == 0.0
    assert load_scenario("gain-study").name == "gain-study"


def test_sections_not_given_take_their_documented_defaults(tmp_path):
    text = ('name = "bare"\nduration = 1.0\n[model]\nurdf = "box_arm.urdf"\nparams = "box_arm.toml"\n'
            '[[tasks]]\nname = "p"\ntype = "posture"\njoints_deg = [0, 30, 0]\n[stack]\ninitial = ["p"]\n')
    sc = load_scenario(_file(tmp_path, text))
    defaults = {sec: {k.name: k.default for k in keys} for sec, keys in SECTIONS.items()}
    assert sc.rates.plant == defaults["rates"]["plant"] and sc.rates.stack == defaults["rates"]["stack"]
    assert sc.velocity_controller.omega == defaults["velocity_controller"]["omega"]
    assert sc.plant.model_error == defaults["plant"]["model_error"] and sc.plant.disturbance == (0.0, 0.0)
    assert sc.controller == "cwbc" and sc.seed == 0 and sc.stack.events == ()
    np.testing.assert_allclose(sc.task("p").values["joints_deg"], [0, 30, 0])
    result = uvms_wbc.Simulation(sc).run()
    assert result.complete and result.run_dir is None
    assert result.arrays["t"].shape == (100,) and result.arrays["q"].shape == (100, 10)
    assert abs(result.arrays["zeta_ref"][0, 7] - 1.0 * np.radians(30)) < 1e-6     # gain 1 x 30 deg on joint 2


def test_every_key_of_the_parser_tables_is_documented():
    tables = [ROOT_KEYS, TASK_KEYS, EVENT_KEYS, *SECTIONS.values()]
    for table in tables:
        for key in table:
            assert isinstance(key, Key) and key.doc and key.kind in ("number", "integer", "vector", "string",
                                                                     "name", "path", "strings", "flag"), key
    assert set(SIGNALS) >= {"a_n", "force", "<task>.error"}


def test_a_kinematic_when_signal_fires_when_it_holds(tmp_path):
    """Posture enters when the reach task's error falls below 10 cm (time-free), at the first stack step where
    it holds."""
    text = BASE.replace('initial = ["limits", "attitude", "posture"]', 'initial = ["limits", "attitude", "reach"]')
    text = text[: text.index("[[stack.events]]")] + ('[[stack.events]]\nwhen = "reach.error < 0.1"\naction = "add"\n'
                                                     'task = "posture"\nindex = 2\n')
    sc = load_scenario(_file(tmp_path, text.replace("duration = 8.0", "duration = 3.0")))
    result = uvms_wbc.Simulation(sc, controller="hwbc").run()
    (event,) = result.metrics["events"]
    assert event["what"].startswith("insert posture (reach.error = ")
    t, p = result.arrays["t"], result.arrays["p_ee"]
    err = np.linalg.norm(p - [1.3, 0.25, 5.0], axis=1)
    k = int(np.searchsorted(t, event["t"]))
    assert err[k] < 0.1 <= err[k - 1]                     # the first recorded step below the threshold


def test_urdf_and_params_on_the_command_line_replace_the_model(tmp_path, capsys):
    text = BASE.replace('urdf = "box_arm.urdf"\nparams = "box_arm.toml"\n', "")
    path = _file(tmp_path, text)
    with pytest.raises(ParameterError, match=r"mine.toml.tasks 'posture' \(posture\): .*robot with 6 joints"):
        uvms_wbc.Simulation(load_scenario(path))          # the default robot is the paper's: 6 joints
    sc = with_model(load_scenario(path), DATA / "box_arm.urdf", DATA / "box_arm.toml")
    assert uvms_wbc.Simulation(sc, duration=0.1).robot.nv == 9
    assert with_overrides(sc, {"seed": 4}).model == sc.model              # kept through an override
    assert main(["run", str(path), "--urdf", str(DATA / "box_arm.urdf"), "--params", str(DATA / "box_arm.toml"),
                 "--duration", "0.2", "--out", str(tmp_path / "o"), "--quiet", "--no-plots", "--no-replay"]) == 0
    with pytest.raises(ModelFileError, match="--urdf: no file"):
        with_model(sc, tmp_path / "nope.urdf")


def test_parse_scenario_without_a_file_needs_a_name():
    with pytest.raises(ParameterError, match="missing key 'name'"):
        parse_scenario('duration = 1.0\n[[tasks]]\nname = "p"\ntype = "posture"\njoints = [0, 0, 0]\n'
                       '[stack]\ninitial = ["p"]\n')


def test_the_force_task_can_enter_on_the_measured_force():
    """The paper's insertion of L_f on `force > 2.0` instead of `a_n < 0.361`: it happens at the first stack step
    whose measured (filtered) force exceeds 2 N (about 18 standard deviations of the filtered noise), after the
    tool has touched the wall (contact starts at a_n = 0.3616 m)."""
    sc = with_overrides(load_scenario("transition"), {"stack.events.0.when": "force > 2.0"})
    result = uvms_wbc.Simulation(sc, controller="hwbc", duration=4.6).run()
    (event,) = [e for e in result.metrics["events"] if e["what"].startswith("insert L_f")]
    assert float(event["what"].split("force = ")[1].split(" N")[0]) > 2.0
    t, a_n = result.arrays["t"], result.arrays["s"][:, 2]
    assert a_n[np.searchsorted(t, event["t"])] < 0.3616 and 3.0 < event["t"] < 4.6


def test_a_child_giving_joints_replaces_the_parents_joints_deg(tmp_path):
    """``joints`` and ``joints_deg`` say one thing in two units: the child's choice wins, with no clash."""
    text = 'extends = "transition"\n[initial]\njoints = [0.1, -1.0, -1.1, 0.0, 0.2, 0.0]\n'
    child = load_scenario(_file(tmp_path, text))
    np.testing.assert_array_equal(child.initial.joints, [0.1, -1.0, -1.1, 0.0, 0.2, 0.0])
    parent = load_scenario("transition")
    np.testing.assert_array_equal(child.initial.position, parent.initial.position)   # the rest still inherited
    back = load_scenario(_file(tmp_path, f'extends = "{tmp_path / "mine.toml"}"\n[initial]\n'
                                          'joints_deg = [0.0, -60.0, -60.0, 0.0, 0.0, 0.0]\n', "back.toml"))
    np.testing.assert_allclose(back.initial.joints, parent.initial.joints)
    with pytest.raises(ParameterError, match="not both"):       # both in one table is still a contradiction
        load_scenario(_file(tmp_path, 'extends = "transition"\n[initial]\njoints = [0, 0, 0, 0, 0, 0]\n'
                                      'joints_deg = [0, 0, 0, 0, 0, 0]\n', "both.toml"))


def test_a_posture_task_of_a_child_replaces_its_reference_in_the_other_unit(tmp_path):
    text = ('extends = "falcon-bravo7"\n[[tasks]]\nname = "posture"\n'
            'joints_deg = [-90.0, 30.0, 140.0, 0.0, 90.0, 0.0]\n')
    child = load_scenario(_file(tmp_path, text))
    posture = next(t for t in child.tasks if t.name == "posture")
    assert posture.values["joints"] is None
    np.testing.assert_allclose(posture.values["joints_deg"], [-90.0, 30.0, 140.0, 0.0, 90.0, 0.0])


def test_the_disturbance_is_not_inherited_and_every_paper_scenario_writes_its_own(tmp_path):
    """A disturbance is sized for a robot: a child scenario has none unless it writes one."""
    child = load_scenario(_file(tmp_path, 'extends = "transition"\nduration = 2.0\n'))
    paper = load_scenario("transition").plant.disturbance
    assert tuple(paper) == (10.0, 0.6) and tuple(child.plant.disturbance) == (0.0, 0.0)
    for name in ("fixed-contact", "moving-contact", "gain-study", "transition-slow-thrusters"):
        assert tuple(load_scenario(name).plant.disturbance) == tuple(paper), name
