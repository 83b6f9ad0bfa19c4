"""Task plugins: a scenario's ``plugins`` key and the command line's ``--plugin`` load a user's file or module
of task types before the tasks are read, and every process that builds a run loads them again (a sweep's dask
workers); the example plugin (examples/task_plugin/half_space.py, a one-sided inequality task) through the API,
``run``, ``compare`` and ``sweep``; and every way a plugin can fail, as one named error (exit 2 on the command
line) or, on a worker, as its cases' failure."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from _cli_process import ROOT, run_cli

import uvms_wbc
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.observation import KinematicObserver
from uvms_wbc.sim.scenario import load_scenario, parse_scenario, with_overrides, with_plugins
from uvms_wbc.sim.sweep import run_case
from uvms_wbc.tasks import TASK_TYPES
from uvms_wbc.tasks.plugins import PluginError, load_plugin, load_plugins

EXAMPLE = ROOT / "examples" / "task_plugin"
SCENARIO = EXAMPLE / "half_space.toml"
PLUGIN = EXAMPLE / "half_space.py"
BAD = ROOT / "tests" / "data" / "plugins"
FLOOR = 5.4          # [m] the example's floor: z <= 5.4 (NED, z down)


@pytest.fixture(autouse=True)
def _registry_as_it_was():
    """Each test's plugins leave the task registry (and the cache of loaded plugins) as they found it: the
    other tests of the session see the shipped types only."""
    from uvms_wbc.tasks import plugins

    types, loaded = dict(TASK_TYPES), dict(plugins._LOADED)
    yield
    TASK_TYPES.clear()
    TASK_TYPES.update(types)
    plugins._LOADED.clear()
    plugins._LOADED.update(loaded)


def _kinematic_text(tmp_path: Path, plugin_line: str) -> Path:
    """A scenario file in ``tmp_path`` that uses the type ``half_space`` and lists ``plugin_line`` (or none)."""
    text = SCENARIO.read_text().replace('plugins = ["half_space.py"]', plugin_line)
    path = tmp_path / "floor.toml"
    path.write_text(text)
    return path


# ---------------------------------------------------------------- loading, through the API

def test_the_scenario_loads_its_plugin_once_and_keeps_its_absolute_path():
    sc = load_scenario(SCENARIO)
    assert sc.plugins == (str(PLUGIN.resolve()),)
    cls = TASK_TYPES["half_space"]
    assert cls.type_name == "half_space" and cls.__module__.startswith("uvms_wbc_plugin_half_space_")
    assert load_plugin(sc.plugins[0]) is load_plugin(str(PLUGIN))            # once per process
    again = load_scenario(SCENARIO)
    assert TASK_TYPES["half_space"] is cls and again.task("floor").type == "half_space"
    assert sc.task("floor").values == {"frame": "E", "normal": pytest.approx([0.0, 0.0, -1.0]), "offset": -5.4}


def test_the_plugins_task_is_a_one_sided_row_with_the_jacobian_of_n_dot_p(tmp_path):
    sc = load_scenario(SCENARIO)
    robot = uvms_wbc.Simulation(sc, controller="hwbc", duration=0.01).robot
    task = TASK_TYPES["half_space"](frame="E", normal=[0.0, 0.6, -0.8], offset=-4.0, gain=2.0, name="plane")
    rng = np.random.default_rng(4)
    q = robot.configuration(position=[0.2, -0.1, 5.0], rpy=[0.05, -0.02, 0.3], joints=rng.uniform(-0.5, 0.5, 6))
    v = rng.normal(size=robot.nv)
    observer = KinematicObserver(robot)
    obs = observer.observe(q, v)
    level = task.level(obs, 0.0)
    n = np.array([0.0, 0.6, -0.8])
    assert level.upper[0] == np.inf and level.lower[0] == pytest.approx(2.0 * (-4.0 - n @ obs.position("E")))
    # J zeta = d/dt (n . p), by a central difference of the frame's position along the velocity v
    h = 1e-6
    rate = (n @ observer.observe(robot.integrate(q, v, h), v).position("E")
            - n @ observer.observe(robot.integrate(q, -v, h), v).position("E")) / (2 * h)
    assert (level.J @ v)[0] == pytest.approx(rate, rel=1e-6, abs=1e-9)


def test_the_floor_holds_the_end_effector_that_reaches_below_it():
    sc = load_scenario(SCENARIO)
    result = uvms_wbc.Simulation(sc, controller="hwbc", duration=4.0).run()
    z = result.arrays["p_ee"][:, 2]
    assert z.max() <= FLOOR + 2e-3                                # the one-sided bound holds (NED: down is +z)
    assert z[-1] == pytest.approx(FLOOR, abs=5e-3)                # the reach pushed it onto the floor
    target = np.array([1.3, 0.0, 5.6])
    error = np.linalg.norm(target - result.arrays["p_ee"], axis=1)
    reach = result.metrics["tasks"]["reach"]
    assert reach["final_error"] == pytest.approx(error[-1], rel=1e-9)
    assert reach["final_error"] > 0.19                            # it stays 0.2 m from a point below the floor
    assert reach["tolerance"] == 0.005 and np.isnan(reach["settling_time"])
    assert "floor" not in result.metrics["tasks"]                 # an inequality task has no error
    assert result.metrics["levels"]["floor"]["max_residual"] < 1e-6


def test_a_file_that_extends_another_keeps_its_parents_plugins_relative_to_the_parent(tmp_path):
    child = tmp_path / "deeper.toml"
    child.write_text(f'extends = "{SCENARIO}"\n[[tasks]]\nname = "floor"\noffset = -5.5\n')
    sc = load_scenario(child)
    assert sc.plugins == (str(PLUGIN.resolve()),) and sc.task("floor").values["offset"] == -5.5


def test_plugin_option_plugins_survive_overrides_and_reach_the_runs(tmp_path):
    path = _kinematic_text(tmp_path, "")
    load_plugins([PLUGIN])
    sc = with_plugins(load_scenario(path), [str(PLUGIN)])
    assert sc.plugins == (str(PLUGIN.resolve()),)
    over = with_overrides(sc, {"tasks.floor.offset": -5.3})
    assert over.plugins == sc.plugins and over.task("floor").values["offset"] == -5.3


def test_every_way_a_plugin_fails_is_one_plugin_error_naming_it(tmp_path):
    with pytest.raises(PluginError, match=r"plugin fails_on_import.py \(.*\) failed to import: RuntimeError: "
                                          r"the plugin's own error \(line 4\)"):
        load_plugins([BAD / "fails_on_import.py"])
    with pytest.raises(PluginError, match=r"takes_frame_position.py .*task type 'frame_position' is already "
                                          r"registered to FramePositionTask"):
        load_plugins([BAD / "takes_frame_position.py"])
    assert TASK_TYPES["frame_position"].__module__ == "uvms_wbc.tasks.frame_position_task"
    with pytest.raises(PluginError, match=r"plugin gone.py .*: no such file"):
        load_plugins(["gone.py"], base=tmp_path)
    with pytest.raises(PluginError, match=r"plugin module 'no_such_pkg.tasks': no such module"):
        load_plugins(["no_such_pkg.tasks"])
    for bad in ("a/b", "", 3, "my tasks"):
        with pytest.raises(PluginError, match=r"neither a \.py file nor a module name|expected a \.py file"):
            load_plugins([bad])
    with pytest.raises(ParameterError, match=r"unknown task type 'half_spac'.*list its file or module under the "
                                             r"scenario's `plugins`"):
        parse_scenario(SCENARIO.read_text().replace('type = "half_space"', 'type = "half_spac"'), SCENARIO)
    path = _kinematic_text(tmp_path, 'plugins = ["nowhere.py"]')
    with pytest.raises(PluginError, match=rf"plugin nowhere.py \({re.escape(str(tmp_path))}/nowhere.py\)"):
        load_scenario(path)


def test_a_case_whose_plugin_cannot_load_fails_with_that_error(tmp_path):
    sc = replace(load_scenario(SCENARIO), plugins=(str(tmp_path / "gone.py"),))
    row = run_case(sc, "hwbc", 1, 0.5)
    assert row["status"] == "failed" and row["stop_reason"].startswith("PluginError: plugin gone.py")
    assert "unknown task type" not in row["stop_reason"]


# ---------------------------------------------------------------- the command line

@pytest.mark.slow
def test_run_and_compare_use_a_plugin_from_the_file_and_from_the_option(tmp_path):
    p = run_cli("run", str(SCENARIO), "--duration", "1.5", "--quiet", "--no-replay", "--out", "one", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    metrics = json.loads((tmp_path / "one" / "metrics.json").read_text())
    assert metrics["tasks"]["reach"]["tolerance"] == 0.005 and "floor" in metrics["levels"]
    assert (tmp_path / "one" / "level_residuals.png").is_file()
    path = _kinematic_text(tmp_path, "")
    p = run_cli("compare", str(path), "--duration", "1.5", "--quiet", "--no-replay", "--no-plots", "--out", "cmp",
                cwd=tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "unknown task type 'half_space'" in p.stderr and "--plugin" in p.stderr
    p = run_cli("compare", str(path), "--plugin", str(PLUGIN), "--duration", "1.5", "--quiet", "--no-replay",
                "--out", "cmp", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    table = json.loads((tmp_path / "cmp" / "table.json").read_text())
    assert set(table["rows"]) == {"cwbc", "hwbc"} and (tmp_path / "cmp" / "task_errors_comparison.png").is_file()


@pytest.mark.slow
@pytest.mark.parametrize(("plugin", "message"), [
    (str(BAD / "fails_on_import.py"), "failed to import: RuntimeError: the plugin's own error (line 4)"),
    (str(BAD / "takes_frame_position.py"), "task type 'frame_position' is already registered"),
    ("gone.py", "plugin gone.py"),
    ("no_such_pkg.tasks", "plugin module 'no_such_pkg.tasks': no such module"),
])
def test_a_bad_plugin_is_one_line_and_exit_2(tmp_path, plugin, message):
    commands = ("run", "compare", "sweep") if "fails_on_import" in plugin else ("run",)   # one path for all three
    for command in commands:
        p = run_cli(command, "transition", "--plugin", plugin, "--duration", "0.5", "--quiet", "--out", "x",
                    cwd=tmp_path)
        assert p.returncode == 2, p.stderr
        assert len(p.stderr.strip().splitlines()) == 1 and message in p.stderr, p.stderr
        assert not (tmp_path / "x").exists()


def _table(out: Path) -> dict:
    return json.loads((out / "sweep.json").read_text())


@pytest.mark.slow
def test_a_sweep_of_a_plugin_stack_on_two_workers_reports_every_metric(tmp_path):
    p = run_cli("sweep", str(SCENARIO), "--seeds", "1-4", "--jobs", "2", "--duration", "1.5", "--quiet",
                "--out", "sw", cwd=tmp_path, timeout=600)
    assert p.returncode == 0, p.stderr
    out = tmp_path / "sw"
    table = _table(out)
    assert table["counts"] == {"cases": 8, "done": 8, "failed": 0, "missing": 0, "skipped": 0}
    metrics = table["metrics"]
    assert "rmse" not in metrics                                       # no force task: no force metrics
    for task in ("reach", "attitude"):
        for m in ("rms_error", "final_error", "settling_time"):
            assert f"tasks.{task}.{m}" in metrics
    assert {"levels.floor.max_residual", "events.0.max_command_jump", "vehicle.pitch_range_deg",
            "thrusters.saturated_fraction"} <= set(metrics)
    cases = [json.loads(line) for line in (out / "cases.jsonl").read_text().splitlines()]
    for group in table["summary"]:
        rows = [c for c in cases if c["label"] == group["label"]]
        assert group["n"] == 4 and sorted(r["seed"] for r in rows) == [1, 2, 3, 4]
        d = group["metrics"]["tasks.reach.rms_error"]
        values = np.array([r["tasks.reach.rms_error"] for r in rows])
        assert d["mean"] == pytest.approx(values.mean()) and d["ci95"][0] <= d["mean"] <= d["ci95"][1]
        assert all(group["metrics"][f"tasks.{t}.{m}"]["n"] == 4 for t in ("reach", "attitude")
                   for m in ("rms_error", "final_error"))
    md = (out / "sweep.md").read_text()
    assert re.search(r"\| cwbc \| reach: RMS error \(m\) \| 4 of 4 \| \S+ \| \[\S+, \S+\] \|", md), md[:2000]
    assert "hwbc / cwbc" in md
    plots = sorted(out.glob("sweep_*.png"))
    assert [f"sweep_{m}.png" for m in sorted(metrics)] == [p.name for p in plots]
    assert all(p.stat().st_size > 1000 for p in plots)
    assert f"{len(metrics)} box plots (sweep_<metric>.png, one per metric)" in p.stdout


@pytest.mark.slow
def test_a_worker_that_cannot_load_the_plugin_fails_its_cases_with_that_error(tmp_path):
    path = tmp_path / "client-only.toml"
    path.write_text(f'extends = "{SCENARIO}"\nplugins = ["{BAD / "only_in_the_client.py"}"]\n'
                    '[[tasks]]\nname = "reach"\ntype = "client_only_position"\n')
    p = run_cli("sweep", str(path), "--seeds", "1", "--controllers", "hwbc", "--jobs", "1", "--duration", "0.5",
                "--quiet", "--out", "sw", cwd=tmp_path, timeout=600)
    assert p.returncode == 1, p.stderr
    (case,) = [json.loads(line) for line in (tmp_path / "sw" / "cases.jsonl").read_text().splitlines()]
    assert case["status"] == "failed"
    assert case["stop_reason"].startswith("PluginError: plugin only_in_the_client.py"), case["stop_reason"]
    assert "ImportError: a dependency of this plugin is not installed here" in case["stop_reason"]
