"""Scenario overrides (`--set`) and parameter sweeps (`uvms-wbc sweep`)."""

import json
from dataclasses import replace

import numpy as np
import pytest

from uvms_wbc.cli import main
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.sim.recorder import load_run
from uvms_wbc.sim.scenario import load_scenario, parse_assignment, with_overrides
from uvms_wbc.sim.simulator import Simulation
from uvms_wbc.sim.sweep import format_sweep, run_sweep

SHORT = 4.6      # [s] L_f enters at ~4.1 s: the force metrics exist


def test_assignments_read_values_as_toml_does():
    assert parse_assignment("plant.force_filter_hz=0.4,5") == ("plant.force_filter_hz", [0.4, 5])
    assert parse_assignment("tasks.force_row=a_n,'tool'") == ("tasks.force_row", ["a_n", "tool"])
    assert parse_assignment("plant.disturbance=[10.0, 0.6],[0.0,0.6]") == ("plant.disturbance",
                                                                           [[10.0, 0.6], [0.0, 0.6]])
    assert parse_assignment("references.feedforward = true") == ("references.feedforward", [True])
    for bad in ("plant.force_filter_hz", "=3", "plant.disturbance=[1, 2", "x=1,,2"):
        with pytest.raises(ParameterError, match="--set"):
            parse_assignment(bad)


def test_overrides_go_through_the_scenario_checks():
    base = load_scenario("transition")
    sc = with_overrides(base, {"plant.force_filter_hz": 2.0, "tasks.gains.L_f": 0.001})
    assert (sc.force_filter_hz, sc.gains["L_f"], sc.gains["L_q"]) == (2.0, 0.001, base.gains["L_q"])
    assert sc.overrides == (("plant.force_filter_hz", 2.0), ("tasks.gains.L_f", 0.001))
    assert with_overrides(base, {}) is base
    with pytest.raises(ParameterError, match=r"unknown key.*force_filter"):
        with_overrides(base, {"plant.force_filter": 2.0})
    with pytest.raises(ParameterError, match="force_row: must be one of"):
        with_overrides(base, {"tasks.force_row": "tip"})
    with pytest.raises(ParameterError, match="'duration' is a value"):
        with_overrides(base, {"duration.x": 1.0})


@pytest.mark.slow
def test_a_sweep_runs_the_product_and_matches_direct_runs():
    sc = load_scenario("transition")
    table = run_sweep(sc, {"plant.force_filter_hz": [0.4, 5.0]}, seeds=[1], controllers=["hwbc"], duration=SHORT)
    rows = table["rows"]
    assert [(r["plant.force_filter_hz"], r["seed"], r["controller"]) for r in rows] == [(0.4, 1, "hwbc"),
                                                                                         (5.0, 1, "hwbc")]
    direct = Simulation(replace(sc, force_filter_hz=5.0), controller="hwbc", seed=1, duration=SHORT).run().metrics
    assert rows[1]["rmse"] == direct["force"]["rmse"] and rows[1]["overshoot"] == direct["force"]["overshoot"]
    assert rows[0]["overshoot"] > rows[1]["overshoot"] + 1.0      # the slow filter makes the direct switch overshoot
    assert all(r["complete"] for r in rows)
    assert "| 0.40 | 1 | hwbc |" in format_sweep(table)


@pytest.mark.slow
def test_the_sweep_command_in_parallel_writes_its_table(tmp_path, capsys):
    code = main(["sweep", "gain-study", "--set", "plant.snr_db=10,20", "--duration", str(SHORT), "--jobs", "2",
                 "--out", str(tmp_path), "--quiet"])
    assert code == 0
    table = json.loads((tmp_path / "sweep.json").read_text())
    assert [(r["plant.snr_db"], r["label"]) for r in table["rows"]] == [
        (10, "case1"), (10, "case2"), (10, "case3"), (20, "case1"), (20, "case2"), (20, "case3")]
    assert (tmp_path / "sweep.md").read_text() in capsys.readouterr().out
    assert main(["sweep", "transition", "--out", str(tmp_path)]) == 2             # no --set: named error


def test_run_with_set_records_the_overrides(tmp_path):
    code = main(["run", "transition", "--set", "plant.force_filter_hz=2", "--set", "tasks.force_row=a_n",
                 "--duration", "0.2", "--out", str(tmp_path), "--no-plots", "--no-replay", "--quiet"])
    assert code == 0
    run = load_run(tmp_path)
    assert run.attrs["overrides"] == {"plant.force_filter_hz": 2, "tasks.force_row": "a_n"}
    assert json.loads((tmp_path / "metrics.json").read_text())["overrides"]["tasks.force_row"] == "a_n"
    assert np.all(np.isfinite(run["force_measured"]))
    assert main(["run", "transition", "--set", "plant.force_filter_hz=1,2", "--out", str(tmp_path)]) == 2
