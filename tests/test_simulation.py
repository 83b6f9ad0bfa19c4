"""The closed loop on short versions of the paper's scenarios: recording, determinism, failure handling."""

import numpy as np
import pytest

from uvms_wbc.exceptions import ModelFileError, ParameterError
from uvms_wbc.sim.recorder import load_run
from uvms_wbc.sim.scenario import load_scenario, parse_scenario, with_overrides
from uvms_wbc.sim.simulator import Simulation, SimulationError

ISSUE_CHANNELS = ("t", "q", "v", "zeta_ref", "tau", "thrust", "s", "s_ref", "force_true", "force_measured",
                  "alpha", "level_residual", "level_status", "level_position")


@pytest.fixture(scope="module")
def short_cwbc(tmp_path_factory):
    """6.5 s of the Sec. 5.4 scenario with CWBC: the force task enters at ~4 s and its transition runs."""
    out = tmp_path_factory.mktemp("cwbc")
    sim = Simulation(load_scenario("transition"), controller="cwbc", duration=6.5)
    result = sim.run(out)
    return sim, result, load_run(out)


def test_the_run_file_holds_every_channel_and_the_metadata(short_cwbc):
    sim, result, run = short_cwbc
    assert result.complete and run.complete
    for name in ISSUE_CHANNELS:
        assert run[name].shape[0] == len(run)
    assert len(run) == round(6.5 * sim.scenario.rates.record)
    assert run.attrs["controller"] == "cwbc" and run.attrs["seed"] == sim.seed
    assert "name = \"transition\"" in run.attrs["scenario"] and run.attrs["version"]
    assert run.attrs["level_names"] == ["L_c", "L_f", "L_q", "L_pn", "L_ps", "L_pr"]
    assert (result.run_dir / "metrics.json").is_file()


def test_the_force_task_enters_with_a_smooth_transition(short_cwbc):
    _, _, run = short_cwbc
    events = [e for e in run.attrs["events"] if e["what"].startswith("insert L_f")]
    assert len(events) == 1 and 3.0 < events[0]["t"] < 5.0
    alpha = run["alpha"][np.isfinite(run["alpha"])]
    assert alpha.size > 50 and alpha.min() == 0.0 and alpha.max() == 1.0
    assert np.all(np.diff(alpha) >= -1e-12)                       # one monotone ramp
    assert run["force_true"][-1] > 5.0                           # pressing the wall by the end


def test_strict_priority_holds_at_every_recorded_step(short_cwbc):
    """L_c (field of view) and L_q are feasible at the top of the stack: their residuals stay zero, while a
    lower level (L_ps, far from its reference at first) is left with a residual."""
    _, _, run = short_cwbc
    names = run.attrs["level_names"]
    res = run["level_residual"]
    for top in ("L_c", "L_q"):
        column = res[:, names.index(top)]
        assert np.nanmax(column) < 1e-6
    assert np.nanmax(res[:, names.index("L_ps")]) > 1e-3
    assert np.all(run["level_status"][:, names.index("L_c")] == 0)


def test_the_target_stays_in_view_and_the_state_in_bounds(short_cwbc):
    sim, _, run = short_cwbc
    b = sim.robot.bounds
    for q, v in zip(run["q"], run["v"], strict=True):
        assert not b.violations(sim.robot.pose_vector(q), v)
    assert np.all(np.isfinite(run["s"]))


def test_the_same_seed_gives_the_same_run_file(tmp_path):
    sc = load_scenario("transition")
    a = Simulation(sc, "hwbc", seed=5, duration=1.0)
    a.run(tmp_path / "a")
    b = Simulation(sc, "hwbc", seed=5, duration=1.0)
    b.run(tmp_path / "b")
    ra, rb = load_run(tmp_path / "a"), load_run(tmp_path / "b")
    for name in ra.arrays:
        np.testing.assert_array_equal(ra[name], rb[name], err_msg=name)
    c = Simulation(sc, "hwbc", seed=6, duration=1.0)
    c.run(tmp_path / "c")
    assert not np.array_equal(load_run(tmp_path / "c")["force_measured"], ra["force_measured"]) or \
        not np.array_equal(load_run(tmp_path / "c")["tau"], ra["tau"])


def test_a_run_that_loses_the_target_stops_and_keeps_its_rows(tmp_path):
    """E asked to point its camera along -x, away from the wall, with the orientation task above the field of view."""
    sc = with_overrides(load_scenario("transition"), {
        "tasks.L_q.quaternion": [np.sqrt(0.5), 0.0, -np.sqrt(0.5), 0.0], "tasks.L_q.max_rate": 1.0,
        "stack.initial": ["L_q", "L_c", "L_pn", "L_ps", "L_pr"]})
    # turning at up to 1 rad/s: fast enough to lose the target, slow enough not to hit a velocity bound first
    sim = Simulation(sc, "hwbc", duration=5.0)
    with pytest.raises(SimulationError, match="target lost from view"):
        sim.run(tmp_path)
    run = load_run(tmp_path)
    assert not run.complete and "target lost" in run.attrs["stop_reason"]
    assert 0 < len(run) < 500
    assert (tmp_path / "metrics.json").is_file()


def test_owbc_runs_with_weights(tmp_path):
    sim = Simulation(load_scenario("fixed-contact"), "owbc", duration=2.0)
    assert sim.run(tmp_path).complete
    assert np.all(np.isnan(load_run(tmp_path)["alpha"]))


def test_bad_scenarios_are_named(tmp_path):
    with pytest.raises(ModelFileError, match="no scenario 'nope'"):
        load_scenario("nope")
    text = (load_scenario("transition").source).read_text()
    with pytest.raises(ParameterError, match=r"rates: unknown key\(s\) 'plnt'"):
        parse_scenario(text.replace("plant = 1000.0", "plnt = 1000.0\nplant = 1000.0"))
    with pytest.raises(ParameterError, match="must divide the plant rate"):
        parse_scenario(text.replace("stack = 100.0", "stack = 300.0"))
    with pytest.raises(ParameterError, match="unknown task 'L_x'"):
        parse_scenario(text.replace('task = "L_f"', 'task = "L_x"'))
    with pytest.raises(ParameterError, match="row: must be one of a_n, tool, got 'tip'"):
        parse_scenario(text.replace('row = "tool"', 'row = "tip"'))
    with pytest.raises(ModelFileError, match="malformed TOML"):
        parse_scenario("name = ")
    loop = tmp_path / "loop.toml"
    loop.write_text('extends = "loop.toml"\nname = "x"\n')
    with pytest.raises(ParameterError, match="cycle"):
        load_scenario(loop)


def test_extends_merges_tables(tmp_path):
    mine = tmp_path / "mine.toml"
    mine.write_text('extends = "fixed-contact"\nname = "mine"\nduration = 3.0\n[[tasks]]\nname = "L_f"\n'
                    'force = 7.0\n')
    sc = load_scenario(mine)
    assert (sc.name, sc.duration, sc.task("L_f").values["force"]) == ("mine", 3.0, 7.0)
    assert sc.task("L_ps").values["radius"] == 0.0 and sc.gains["L_f"] == 0.0036       # inherited


def test_every_shipped_scenario_parses():
    from uvms_wbc.sim.scenario import builtin_scenarios

    names = set(builtin_scenarios())
    assert {"fixed-contact", "moving-contact", "gain-study", "transition", "transition-slow-thrusters"} <= names
    for name in names:
        sc = load_scenario(name)
        assert sc.name == name and sc.duration > 0
        if sc.needs_vision:                     # the force task enters first (the paper's L_f, or its like)
            types = {t.name: t.type for t in sc.used_tasks}
            assert [types[name] for name in sc.stack.events[0].tasks] == ["normal_force"]
    assert load_scenario("transition-slow-thrusters").plant.thruster_lag == 0.15
    assert load_scenario("gain-study").study.gain_factors == (1.0, 0.2, 5.0)


@pytest.mark.slow
def test_the_contact_change_of_sec_5_2_acts_during_the_run(tmp_path):
    sim = Simulation(load_scenario("moving-contact"), "cwbc", duration=12.6)
    sim.run(tmp_path)
    run = load_run(tmp_path)
    assert any(e["what"].startswith("contact change") and abs(e["t"] - 12.0) < 1e-9 for e in run.attrs["events"])
    t, f = run["t"], run["force_true"]
    assert f[(t > 11.0) & (t < 12.0)].max() < 12.0 < f[t > 12.0].max()       # the wall moved 2 cm nearer
    assert "contact_change" in sim.metrics and sim.metrics["force"]["t_end"] < 12.0


def test_an_unexpected_error_still_leaves_a_run_file_marked_incomplete(tmp_path, monkeypatch):
    sim = Simulation(load_scenario("transition"), "hwbc", duration=2.0)
    calls = {"n": 0}
    original = sim.wbc.step       # the 1 kHz steps run compiled: interrupt the 100 Hz stack step after 0.5 s

    def failing(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 50:
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    monkeypatch.setattr(sim.wbc, "step", failing)
    with pytest.raises(KeyboardInterrupt):
        sim.run(tmp_path)
    run = load_run(tmp_path)
    assert not run.complete and run.attrs["stop_reason"] == "interrupted"
    assert 40 <= len(run) <= 51
