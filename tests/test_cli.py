"""The command line's entry points."""

import re

import numpy as np
import pytest

from uvms_wbc.cli import main


def test_info_prints_the_model_and_a_dissipating_free_decay(capsys):
    assert main(["info", "--duration", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "nq = 13, velocity nv = 12" in out
    assert "thrust map rank 6" in out
    totals = [float(m.group(1)) for m in re.finditer(r"^\s+\d+\.\d\d\s+\S+\s+\S+\s+(-?\d+\.\d+)$", out, re.M)]
    assert len(totals) == 4                     # t = 0, 0.1, 0.2, 0.3
    assert np.all(np.diff(totals) < 0.0)        # damping only removes energy


def test_info_reports_a_bad_model_file_cleanly(capsys, tmp_path):
    assert main(["info", "--urdf", str(tmp_path / "missing.urdf")]) == 2
    assert "URDF not found" in capsys.readouterr().err


@pytest.mark.slow
def test_run_writes_a_run_folder_and_prints_its_metrics(capsys, tmp_path):
    out = tmp_path / "run"
    assert main(["run", "transition", "--controller", "hwbc", "--duration", "4.5", "--out", str(out),
                 "--no-replay", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "transition/hwbc: complete" in text and ", OS " in text
    for name in ("run.h5", "metrics.json", "normal_moment_force.png", "tangential_moments.png"):
        assert (out / name).is_file(), name


@pytest.mark.slow
def test_compare_writes_one_folder_per_controller_and_a_table(capsys, tmp_path):
    assert main(["compare", "fixed-contact", "--controllers", "cwbc,owbc", "--duration", "4.5",
                 "--out", str(tmp_path), "--no-replay", "--no-plots", "--quiet"]) == 0
    table = (tmp_path / "table.md").read_text()
    assert "| cwbc | cwbc |" in table and "| owbc | owbc |" in table
    assert (tmp_path / "cwbc" / "run.h5").is_file() and (tmp_path / "owbc" / "run.h5").is_file()
    assert "RMSE (N)" in capsys.readouterr().out


def test_run_without_a_scenario_is_the_sec_5_4_comparison(monkeypatch):
    import uvms_wbc.cli as cli

    seen = {}

    def fake_compare(args):
        seen["scenario"] = args.scenario
        return 0

    monkeypatch.setattr(cli, "_cmd_compare", fake_compare)
    assert main(["run", "--duration", "1"]) == 0
    assert seen["scenario"] == "transition"


def test_a_run_that_stops_early_exits_non_zero(capsys, tmp_path):
    scenario = tmp_path / "away.toml"
    scenario.write_text('extends = "transition"\nname = "away"\n[[tasks]]\nname = "L_q"\n'
                        'quaternion = [0.7071, 0.0, -0.7071, 0.0]\nmax_rate = 5.0\n[stack]\n'
                        'initial = ["L_q", "L_c", "L_pn", "L_ps", "L_pr"]\n')
    assert main(["run", str(scenario), "--duration", "5", "--out", str(tmp_path / "o"), "--no-replay",
                 "--no-plots", "--quiet"]) == 1
    assert "stopped early" in capsys.readouterr().err
    assert (tmp_path / "o" / "run.h5").is_file()


def test_the_public_api_names_exist():
    import uvms_wbc

    for name in ("load_uvms", "Scene", "Level", "solve_weighted", "solve_hierarchy", "HierarchicalSolver",
                 "solve_insert", "solve_remove", "solve_swap", "TransitionStack"):
        assert callable(getattr(uvms_wbc, name)), name
    robot = uvms_wbc.load_uvms()
    assert (robot.nq, robot.nv) == (13, 12)
