"""Every shipped scenario through the real command line, 2 s of each: ``uvms-wbc run NAME`` with all its outputs
(run file, metrics, every stack's figures, the offline replay) and ``uvms-wbc compare NAME`` (its controllers or
gain cases side by side: the tables and the comparison figures; the replay is left to the run). The commands
run two at a time (CI's machine has two cores), once per test session."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from _cli_process import run_cli

from uvms_wbc.sim.experiments import cases
from uvms_wbc.sim.scenario import builtin_scenarios, load_scenario

pytestmark = pytest.mark.slow      # twelve command-line runs

SCENARIOS = sorted(builtin_scenarios())
DURATION = "2"
RUN_FILES = ("run.h5", "metrics.json", "task_errors.png", "level_residuals.png", "commands.png", "replay.html")


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> tuple[Path, dict]:
    """The folder of every command's outputs and each command's completed process, by (command, scenario)."""
    folder = tmp_path_factory.mktemp("shipped")
    commands = {("run", name): ("run", name, "--duration", DURATION, "--quiet", "--out", f"run-{name}")
                for name in SCENARIOS}
    commands.update({("compare", name): ("compare", name, "--duration", DURATION, "--quiet", "--no-replay",
                                         "--out", f"compare-{name}") for name in SCENARIOS})
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {key: pool.submit(run_cli, *args, cwd=folder, timeout=600) for key, args in commands.items()}
        return folder, {key: f.result() for key, f in futures.items()}


def test_the_shipped_scenarios_are_all_there():
    assert {"fixed-contact", "moving-contact", "gain-study", "transition", "transition-slow-thrusters",
            "falcon-bravo7", "falcon-bravo7-contact", "collision-rock"} <= set(SCENARIOS)


def _check_run_folder(run: Path, scenario: str) -> dict:
    for name in RUN_FILES:
        assert (run / name).is_file() and (run / name).stat().st_size > 0, (scenario, run.name, name)
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["complete"] is True and metrics["scenario"] == scenario
    assert metrics["tasks"], (scenario, "no task metrics")
    for name, task in metrics["tasks"].items():
        assert {"rms_error", "final_error", "settling_time", "tolerance", "unit"} <= set(task), (scenario, name)
    used = {t.name for t in load_scenario(scenario).used_tasks}
    assert used <= set(metrics["levels"]), (scenario, "a task of the stack without its level's metrics")
    assert all("max_residual" in level for level in metrics["levels"].values())
    return metrics


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_run_writes_every_output(outputs, scenario):
    folder, done = outputs
    p = done[("run", scenario)]
    assert p.returncode == 0, p.stderr[-2000:]
    metrics = _check_run_folder(folder / f"run-{scenario}", scenario)
    assert metrics["controller"] == load_scenario(scenario).controller
    assert f"run folder: run-{scenario}" in p.stdout


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_compare_writes_its_tables_and_every_run(outputs, scenario):
    folder, done = outputs
    p = done[("compare", scenario)]
    assert p.returncode == 0, p.stderr[-2000:]
    out = folder / f"compare-{scenario}"
    labels = list(cases(load_scenario(scenario)))
    table = json.loads((out / "table.json").read_text())
    assert list(table["rows"]) == labels and (out / "table.md").read_text().strip()
    assert (out / "task_errors_comparison.png").is_file()
    for label in labels:
        for name in RUN_FILES[:-1]:                                     # the replay is the run's to write
            assert (out / label / name).is_file(), (scenario, label, name)
        metrics = json.loads((out / label / "metrics.json").read_text())
        assert metrics["tasks"] and metrics["levels"] and metrics["complete"] is True
