"""Every stack's metrics (task errors, level residuals, command jumps, attitude, thrusters) against hand
computations, and on short real runs: the jump of HWBC's direct switch against CWBC's blend, the record's
rule for a level being blended, and the figures every run and comparison writes."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import uvms_wbc
from uvms_wbc import strict_json
from uvms_wbc.cli import _print_metrics
from uvms_wbc.sim.experiments import compare, format_table, run_one
from uvms_wbc.sim.metrics import last_stay, max_command_jump, saturated_fraction, task_metrics, task_tolerances
from uvms_wbc.sim.recorder import load_run
from uvms_wbc.sim.run_metrics import RunEnd, run_metrics
from uvms_wbc.sim.run_record import STATUS
from uvms_wbc.solvers import Level
from uvms_wbc.solvers.direct_stack import DirectStack
from uvms_wbc.solvers.transition_stack import TransitionStack
from uvms_wbc.tasks import FramePositionTask, PostureTask
from uvms_wbc.viz.outputs import comparison_output, run_outputs
from uvms_wbc.viz.plots import PAPER_FIGURES, STACK_FIGURES

DATA = Path(__file__).parent / "data"
BLENDING = STATUS["blending"]


# ---------------------------------------------------------------------- hand computations
def test_task_metrics_on_a_task_that_enters_settles_and_leaves():
    t = np.round(np.arange(0.0, 10.0 + 1e-9, 0.1), 10)          # 101 rows, 0.1 s apart
    error = np.where(t < 4.0, 1.0, np.where(t < 5.0, 0.5, 5e-4))    # [m]
    error = np.where(t >= 8.0, 2.0, error)                           # drifts once it has left
    inside = (t >= 2.0) & (t < 8.0)                                  # in the stack from 2 s until 8 s
    m = task_metrics(t, error, inside, tolerance=1e-3)
    rows = error[inside]                                             # 20 rows of 1.0, 10 of 0.5, 30 of 5e-4
    assert rows.size == 60
    assert m["rms_error"] == pytest.approx(np.sqrt((20 * 1.0 + 10 * 0.25 + 30 * 2.5e-7) / 60))
    assert m["final_error"] == 2.0                                   # the last row, wherever the task is
    assert m["settling_time"] == pytest.approx(3.0)                  # within 1 mm from 5 s, 3 s after entry
    assert m["entered_at"] == 2.0 and m["left_at"] == 8.0 and m["tolerance"] == 1e-3
    assert np.isnan(task_metrics(t, error, inside, tolerance=1e-4)["settling_time"])   # never within 0.1 mm
    assert np.isnan(task_metrics(t, error, inside, tolerance=None)["settling_time"])   # no band: no time


def test_the_settling_time_counts_from_the_last_entry_and_needs_a_second_inside():
    t = np.round(np.arange(0.0, 10.0 + 1e-9, 0.1), 10)
    inside = (t < 3.0) | (t >= 6.0)                                  # removed at 3 s, back at 6 s
    error = np.where(t < 7.5, 0.1, 0.001)
    m = task_metrics(t, error, inside, tolerance=0.01)
    assert m["entered_at"] == 6.0 and "left_at" not in m
    assert m["settling_time"] == pytest.approx(1.5)
    late = np.where(t < 9.5, 0.1, 0.001)                             # inside for the last 0.5 s only
    assert np.isnan(task_metrics(t, late, inside, tolerance=0.01)["settling_time"])
    never = task_metrics(t, error, np.zeros(t.size, bool), tolerance=0.01)
    assert never["entered_at"] is None and np.isnan(never["rms_error"]) and np.isnan(never["settling_time"])
    assert last_stay(np.array([True, True, False, True, False])) == (3, 4)
    assert last_stay(np.array([False, True, True])) == (1, 3) and last_stay(np.zeros(3, bool)) is None


def test_max_command_jump_on_a_known_sequence():
    t = np.round(np.arange(0.0, 1.0 + 1e-9, 0.01), 10)             # 101 rows
    zeta = np.zeros((t.size, 3))
    zeta[t >= 0.30, 0] = 0.2                                         # a step of 0.2 at 0.30 s
    zeta[t >= 0.50, 2] = -0.7                                        # -0.7 on another axis at 0.50 s
    zeta[:, 1] = 0.01 * np.arange(t.size)                            # a ramp: 0.01 per row everywhere
    assert max_command_jump(t, zeta, 0.30, 0.40) == pytest.approx(0.2)
    assert max_command_jump(t, zeta, 0.31, 0.45) == pytest.approx(0.01)        # after the step: the ramp
    assert max_command_jump(t, zeta, 0.0, 1.0) == pytest.approx(0.7)           # inf-norm, either sign
    assert max_command_jump(t, zeta, 0.29, 0.29) == pytest.approx(0.01)
    assert np.isnan(max_command_jump(t, zeta, 2.0, 3.0))                       # no row in the window
    assert np.isnan(max_command_jump(t, zeta, 0.0, 0.0))                       # only the first row


def test_saturated_fraction_and_the_tolerance_mapping():
    thrust = np.array([[0.0, 1.0], [10.0, 0.0], [0.0, -5.0], [9.9999999, 0.0]])
    assert saturated_fraction(thrust, np.array([-5.0, -5.0]), np.array([10.0, 10.0])) == pytest.approx(0.75)
    assert np.isnan(saturated_fraction(np.zeros((3, 0)), np.zeros(0), np.zeros(0)))
    tasks = {"reach": FramePositionTask("ee", [0.0, 0.0, 0.0], name="reach"),
             "posture": PostureTask([0.0, 0.0], name="posture")}
    assert task_tolerances(tasks) == {"reach": 1e-3, "posture": 1e-2}          # the types' defaults
    assert task_tolerances(tasks, {"reach": 5e-3}) == {"reach": 5e-3, "posture": 1e-2}


def _fake_run(controller: str, every_record: int = 10):
    """A record of 2 tasks and 3 levels over 6 s at 100 Hz, with an insertion at 1 s blended for 1 s (CWBC)
    or switched at once, and the components' few values that the metrics read."""
    t = np.round(np.arange(0.0, 6.0, 0.01), 10)
    k = t.size
    blend = (t >= 1.0) & (t < 2.0) if controller == "cwbc" else np.zeros(k, bool)
    inside = t >= 1.0
    status = np.zeros((k, 3), np.int8)
    status[:, 2] = np.where(blend, BLENDING, np.where(inside, 0, -1))
    residual = np.full((k, 3), 1e-9)
    residual[:, 2] = np.where(inside, np.where(blend, 0.5, 1e-10), np.nan)
    reach = np.where(t < 3.0, 0.2 * np.exp(-(t - 1.0).clip(0)), 1e-4)
    errors = np.column_stack([np.full(k, 0.02), reach])               # "hold" never within its band
    zeta = np.zeros((k, 6))
    zeta[inside, 0] = 0.1 * np.clip((t[inside] - 1.0) / 1.0, 0, 1) if controller == "cwbc" else 0.1
    rows = {"t": t, "q": np.tile([0, 0, 0, 0, 0, 0, 1.0], (k, 1)), "zeta_ref": zeta, "level_status": status,
            "level_residual": residual, "task_error": errors, "thrust": np.zeros((k, 2))}
    record = SimpleNamespace(column=rows.__getitem__, error_names=("hold", "reach"),
                             tolerances={"hold": 1e-2, "reach": 1e-3})
    robot = SimpleNamespace(pose_vectors=lambda qs: np.zeros((len(qs), 6)),
                            thrusters=SimpleNamespace(min_thrust=np.array([-1.0, -1.0]),
                                                      max_thrust=np.array([1.0, 1.0])))
    event = SimpleNamespace(label="insert reach", duration=1.0)
    components = SimpleNamespace(
        name="fake", overrides=(), controller=controller, seed=0, scene=None, robot=robot, events=(event,),
        level_names=["actuation", "hold", "reach"], every_record=every_record, every_stack=10, dt=1e-3,
        tasks={"hold": PostureTask([0.0], name="hold"), "reach": FramePositionTask("ee", [0, 0, 0], name="reach")},
        wbc=SimpleNamespace(transition_duration=2.0))
    end = RunEnd(True, "finished", 1.0, {}, float("nan"), [{"t": 1.0, "what": "insert reach"}])
    return run_metrics(components, record, end)


def test_run_metrics_on_a_synthetic_record():
    m = _fake_run("cwbc")
    reach = m["tasks"]["reach"]
    assert reach["entered_at"] == 1.0 and reach["unit"] == "m" and reach["final_error"] == 1e-4
    # 0.2 exp(-(t - 1)) falls below 1 mm at 1 + ln 200 = 6.3 s, after the run: the step to 1e-4 at 3 s decides
    assert reach["settling_time"] == pytest.approx(2.0)
    assert np.isnan(m["tasks"]["hold"]["settling_time"]) and m["tasks"]["hold"]["rms_error"] == pytest.approx(0.02)
    assert m["task_error_final"] == {"hold": 0.02, "reach": 1e-4}            # the older keys stay
    level = m["levels"]["reach"]
    assert level["max_residual"] == pytest.approx(1e-10) and level["max_residual_blending"] == 0.5
    assert m["max_residual"]["reach"] == level["max_residual"]
    event = m["events"][0]
    assert event["jump_window"] == [1.0, pytest.approx(2.1)]                 # the event's 1 s + 0.1 s
    assert event["max_command_jump"] == pytest.approx(0.001)                 # 0.1 m/s over 100 rows
    assert m["vehicle"] == {"roll_range_deg": [0.0, 0.0], "pitch_range_deg": [0.0, 0.0]}
    assert m["thrusters"]["saturated_fraction"] == 0.0 and "notes" not in m
    direct = _fake_run("hwbc")
    assert direct["events"][0]["jump_window"] == [1.0, pytest.approx(1.1)]
    assert direct["events"][0]["max_command_jump"] == pytest.approx(0.1)
    assert direct["levels"]["reach"]["max_residual_blending"] is None
    text = strict_json.dumps(m)                                              # strict JSON, NaN as null + why
    assert '"settling_time": null, "settling_time_null": "never happened in the run"' in text


def test_a_record_slower_than_the_stack_says_so_and_the_summary_line_names_the_new_metrics(capsys):
    slow = _fake_run("cwbc", every_record=20)
    assert any("measured between recorded rows (50 Hz), not between the stack's steps (100 Hz)" in note
               for note in slow["notes"])
    _print_metrics("fake/hwbc", _fake_run("hwbc"))
    line = capsys.readouterr().out
    assert line.count("\n") == 1 and line.startswith("fake/hwbc: complete; task errors at the end: ")
    assert "hold 0.02 rad (ST never), reach 0.0001 m (ST 2.00 s)" in line
    assert "largest command jump 0.1 at insert reach (t = 1.00 s)" in line
    assert "a thruster at its limit in 0.0 % of rows" in line


# ---------------------------------------------------------------------- the stack solvers' blends
def _level(name: str, n: int = 3) -> Level:
    return Level(np.eye(n)[:1], np.ones(1), np.ones(1), name)


def test_the_transition_stack_names_the_levels_it_blends_and_where():
    stack = TransitionStack(["a", "b"], n=3)
    levels = {"a": _level("a"), "b": Level(np.eye(3)[1:2], np.zeros(1), np.zeros(1), "b"),
              "c": Level(np.eye(3)[2:3], np.ones(1), np.ones(1), "c")}
    stack.add("c", 1, 0.2, t=0.0)
    seen = []
    for t in np.round(np.arange(0.0, 0.35, 0.1), 10):
        stack.step(t, levels)
        seen.append((stack.blending, stack.blend_stack, stack.active_names))
    assert seen[0] == (("c",), ("a", "c", "b"), ("a", "b"))                 # alpha = 0: blending starts
    assert seen[1] == (("c",), ("a", "c", "b"), ("a", "b"))
    assert seen[2] == ((), ("a", "c", "b"), ("a", "c", "b"))                 # alpha = 1: the new stack, done
    stack.remove("a", 0.1, t=0.4)
    stack.step(0.4, levels)
    assert stack.blending == ("a",) and stack.blend_stack == ("a", "c", "b")   # from the stack it leaves
    stack.step(0.5, levels)
    assert stack.blending == () and stack.active_names == ("c", "b")
    stack.swap("c", "b", 0.1, t=0.6)
    stack.step(0.6, levels)
    assert stack.blending == ("c", "b") and stack.blend_stack == ("c", "b")
    direct = DirectStack(["a"], n=3)
    direct.add("b", 1, 0.0, t=0.0)
    direct.step(0.0, levels)
    assert direct.blending == () and direct.blend_stack == ("a", "b")


@pytest.fixture(scope="module")
def box_cwbc():
    """6 s of the test robot's stack under CWBC: reach added at 1 s (1 s), swapped with the posture at 3 s
    (1 s), the posture removed at 5 s (0.5 s)."""
    sc = uvms_wbc.load_scenario(DATA / "box_arm_reach.toml")
    sim = uvms_wbc.Simulation(sc, controller="cwbc", duration=6.0)
    result = sim.run()
    return sim, result


def test_an_inserted_and_a_removed_level_follow_one_rule_while_they_blend(box_cwbc):
    sim, result = box_cwbc
    a = result.arrays
    t, status, position, residual = a["t"], a["level_status"], a["level_position"], a["level_residual"]
    names = sim.level_names
    reach, posture = names.index("reach"), names.index("posture")
    top = 1 if sim.wbc.has_actuation_level else 0
    adding = (t >= 1.0 - 1e-9) & (t < 2.0 - 1e-9)
    assert np.all(status[adding, reach] == BLENDING)
    assert np.all(position[adding, reach] == top + 3)                        # its place in the stack it joins
    assert np.all(np.isfinite(residual[adding, reach])) and residual[adding, reach].max() > 1e-3
    assert np.all(status[(t < 1.0 - 1e-9), reach] == -1) and np.all(np.isnan(residual[t < 1.0 - 1e-9, reach]))
    assert np.all(np.isin(status[(t >= 2.0) & (t < 3.0), reach], [0, 1]))    # then solved strictly
    swapping = (t >= 3.0 - 1e-9) & (t < 4.0 - 1e-9)
    assert np.all(status[swapping][:, [reach, posture]] == BLENDING)
    assert np.all(position[swapping, reach] == top + 3) and np.all(position[swapping, posture] == top + 2)
    removing = (t >= 5.0 - 1e-9) & (t < 5.5 - 1e-9)
    assert np.all(status[removing, posture] == BLENDING)
    assert np.all(position[removing, posture] == top + 3)                    # its place in the stack it leaves
    assert np.all(np.isfinite(residual[removing, posture]))
    after = t >= 5.5 - 1e-9
    assert np.all(status[after, posture] == -1) and np.all(np.isnan(residual[after, posture]))
    for column in range(len(names)):             # every blending row is one of the three blends
        rows = status[:, column] == BLENDING
        assert np.all(adding[rows] | swapping[rows] | removing[rows])
    levels = result.metrics["levels"]
    strict = np.isin(status[:, reach], [0, 1, 2])
    assert levels["reach"]["max_residual"] == pytest.approx(np.nanmax(residual[strict, reach]))
    assert levels["reach"]["max_residual_blending"] == pytest.approx(residual[adding | swapping, reach].max())


# ---------------------------------------------------------------------- real runs with their figures
@pytest.fixture(scope="module")
def falcon(tmp_path_factory):
    """falcon-bravo7 to the end of the reach's insertion (2 s + 1.5 s) with CWBC and HWBC, with figures."""
    out = tmp_path_factory.mktemp("falcon")
    table = compare(uvms_wbc.load_scenario("falcon-bravo7"), out, duration=3.7,
                    figures=run_outputs(plots=True, replay=False), comparison_figure=comparison_output(True))
    return out, table


def test_hwbc_jumps_at_the_insertion_at_least_three_times_more_than_cwbc(falcon):
    out, table = falcon
    jumps = {}
    for controller in ("cwbc", "hwbc"):
        m = strict_json.loads((out / controller / "metrics.json").read_text())
        (event,) = m["events"]
        assert event["what"] == "insert reach" and event["t"] == pytest.approx(2.0)
        jumps[controller] = event["max_command_jump"]
    ratio = jumps["hwbc"] / jumps["cwbc"]
    print(f"\nfalcon-bravo7, insert reach: HWBC {jumps['hwbc']:.3g}, CWBC {jumps['cwbc']:.3g}, ratio {ratio:.1f}")
    assert ratio >= 3.0
    m = strict_json.loads((out / "hwbc" / "metrics.json").read_text())
    assert not np.any(load_run(out / "hwbc")["level_status"] == BLENDING)       # HWBC: nothing blends
    assert set(m["tasks"]) == {"reach", "orient", "station", "posture"} and m["tasks"]["reach"]["unit"] == "m"
    text = format_table(table)
    assert "| reach [m] | cwbc | cwbc |" in text and "| insert reach |" in text and "RMSE (N)" not in text


def test_falcon_gets_every_stack_figure_and_none_of_the_papers(falcon):
    out, _ = falcon
    for controller in ("cwbc", "hwbc"):
        pngs = {p.name for p in (out / controller).glob("*.png")}
        assert pngs == set(STACK_FIGURES), pngs
    assert (out / "task_errors_comparison.png").is_file() and not (out / "force_comparison.png").exists()


def test_transition_gets_the_stack_figures_and_the_papers(tmp_path):
    run_one(uvms_wbc.load_scenario("transition"), "hwbc", tmp_path, duration=1.0,
            figures=run_outputs(plots=True, replay=False))
    pngs = {p.name for p in tmp_path.glob("*.png")}
    assert pngs == set(STACK_FIGURES) | set(PAPER_FIGURES), pngs
