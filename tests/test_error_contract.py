"""One error contract: every bad input raises a named error deriving from UvmsWbcError; failures that used to
pass silently (an infeasible strict stack, an overflowing state, a short run, the real cause of a stopped run)
are reported."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import uvms_wbc
from uvms_wbc.cli import main
from uvms_wbc.config_reader import Section
from uvms_wbc.exceptions import NonFiniteError, ParameterError, UvmsWbcError
from uvms_wbc.sim import experiments
from uvms_wbc.sim.metrics import force_metrics
from uvms_wbc.sim.plant import Plant
from uvms_wbc.sim.recorder import RunFileError, load_run
from uvms_wbc.sim.scenario import load_scenario
from uvms_wbc.sim.simulator import Simulation, SimulationError
from uvms_wbc.solvers import HierarchicalSolver, Level, TransitionStack
from uvms_wbc.solvers.exceptions import InfeasibleStackWarning, SolverOptionError
from uvms_wbc.solvers.transitions import ContinuousSolver
from uvms_wbc.solvers.weighted import WeightedSolver
from uvms_wbc.viz.outputs import run_outputs


def _box(n: int = 2) -> tuple[np.ndarray, np.ndarray]:
    return -np.ones(n), np.ones(n)


@pytest.mark.parametrize("make", [
    lambda: HierarchicalSolver(2, damping=-1.0),
    lambda: HierarchicalSolver(2, max_iter=0),
    lambda: ContinuousSolver(2, open_scale=0.0),
    lambda: ContinuousSolver(2).insert([], 0, Level.equality(np.eye(1, 2), 0.0, "a"), 1.5),
    lambda: TransitionStack(["a"], n=2, on_failure="ignore"),
    lambda: TransitionStack(["a"], n=2).add("b", 0, duration=-1.0),
    lambda: TransitionStack(["a"], n=2).step(float("nan"), {"a": Level.equality(np.eye(1, 2), 0.0, "a")}),
    lambda: WeightedSolver(2, regularization=-1.0),
    lambda: WeightedSolver(2).solve([Level.equality(np.eye(1, 2), 0.0, "a")], [0.0]),
    lambda: Plant(uvms_wbc.load_uvms(), uvms_wbc.load_uvms().configuration(), np.zeros(12), "euler"),
])
def test_bad_solver_and_plant_arguments_raise_named_errors(make):
    with pytest.raises(UvmsWbcError) as info:
        make()
    assert type(info.value) is not UvmsWbcError and str(info.value)
    assert isinstance(info.value, SolverOptionError | ParameterError | NonFiniteError)


def test_an_infeasible_top_level_is_flagged_and_warned_once():
    """x0 = 5 against |x| <= 1: the least-squares relaxation gives x0 = 1, residual 4, and says so."""
    solver = HierarchicalSolver(2, bounds=_box())
    far = [Level.equality(np.eye(1, 2), 5.0, "far"), Level.equality(np.eye(1, 2, 1), 0.5, "y")]
    with pytest.warns(InfeasibleStackWarning, match="'far' cannot be met.*residual 4"):
        result = solver.solve(far)
    np.testing.assert_allclose(result.zeta, [1.0, 0.5], atol=1e-9)
    assert result.diagnostics.infeasible == ("far",)
    assert result.diagnostics.as_dict()["infeasible"] == ["far"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")                       # once per solver (per run): no second warning
        again = solver.solve(far)
        feasible = solver.solve([Level.equality(np.eye(1, 2), 0.5, "near"), far[1]])
    assert again.diagnostics.infeasible == ("far",) and feasible.diagnostics.infeasible == ()


def test_a_lower_level_giving_way_is_not_an_infeasible_stack():
    a = Level.equality(np.eye(1, 2), 0.5, "a")
    b = Level.equality(np.eye(1, 2), -0.5, "b")               # conflicts with a: priority settles it
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = HierarchicalSolver(2, bounds=_box()).solve([a, b])
    assert result.diagnostics.infeasible == () and result.diagnostics.levels[1].residual_norm == pytest.approx(1.0)


def test_dynamics_at_an_overflowing_velocity_is_a_named_error():
    robot = uvms_wbc.load_uvms()
    q = robot.configuration()
    with warnings.catch_warnings():
        warnings.simplefilter("error")                       # no RuntimeWarning on the way
        with pytest.raises(NonFiniteError, match="overflows"):
            robot.dynamics(q, 1e200 * np.ones(robot.nv))
    M, n = robot.dynamics(q, np.ones(robot.nv))
    assert np.isfinite(M).all() and np.isfinite(n).all()


def test_an_unknown_key_gets_a_suggestion():
    sec = Section({"force_filtr_hz": 5.0, "snr_db": 10.0}, "s.toml [plant]")
    sec.number("snr_db")
    sec.number("force_filter_hz", default=0.0)
    with pytest.raises(ParameterError, match=r"unknown key\(s\) 'force_filtr_hz' \(did you mean 'force_filter_hz'\?\)"):
        sec.finish()


def test_an_integer_key_refuses_a_fraction():
    with pytest.raises(ParameterError, match=r"seed: expected an integer, got 1\.5"):
        Section({"seed": 1.5}, "s.toml").integer("seed")
    assert Section({"seed": 7}, "s.toml").integer("seed") == 7


def test_run_one_reports_the_runs_own_failure(monkeypatch, tmp_path):
    """When the run stops, the figures that cannot be made must not replace the reason it stopped: the
    command line's outputs report theirs on a line of their own."""
    def stopped(self, out_dir=None, progress=False):
        raise SimulationError("t = 0.010 s: bounds exceeded: pose[3] = 1.2")

    def no_figures(run_dir, **kwargs):
        raise RunFileError(f"{run_dir}: the run has no recorded rows")

    monkeypatch.setattr(Simulation, "run", stopped)
    monkeypatch.setattr("uvms_wbc.viz.outputs.plot_run", no_figures)
    said: list[str] = []
    figures = run_outputs(plots=True, replay=False, say=said.append)   # an output that fails is one warning
    with pytest.raises(SimulationError, match="bounds exceeded"):
        experiments.run_one(load_scenario("transition"), "cwbc", tmp_path, figures=figures)
    assert len(said) == 1 and "the figures not written" in said[0] and "no recorded rows" in said[0]


def test_an_output_that_fails_after_a_complete_run_leaves_the_others(monkeypatch, tmp_path):
    """The run file is the result: a failing figure step is a warning and the replay is still written."""
    written = []
    monkeypatch.setattr("uvms_wbc.viz.outputs.plot_run", lambda run_dir: (_ for _ in ()).throw(OSError("disk")))
    monkeypatch.setattr("uvms_wbc.viz.outputs.write_replay_html", lambda run_dir: written.append(run_dir))
    said: list[str] = []
    run_outputs(plots=True, replay=True, say=said.append, parallel=False)(tmp_path)   # the patches: this process
    assert written == [tmp_path] and len(said) == 1 and "OSError: disk" in said[0]


def test_the_figure_worker_reports_its_failure_like_this_process(tmp_path):
    """Figures drawn in the worker process (parallel to the replay): a figure step that fails there is one
    warning line too, and so is the replay that fails here; the report line says what was written."""
    said: list[str] = []
    lines: list[str] = []
    (tmp_path / "metrics.json").write_text("{}")                  # a folder without a run file
    run_outputs(plots=True, replay=True, say=said.append, report=lines.append, parallel=True)(tmp_path)
    assert len(said) == 2, said
    figures = next(s for s in said if "the figures not written" in s)       # the replay, written here, fails first
    assert "(RunFileError" in figures and "no run.h5 in the run folder" in figures
    assert "replay.html not written (RunFileError" in next(s for s in said if s is not figures)
    assert lines and lines[0].startswith("outputs: 0 figures (") and " in " in lines[0]


def test_the_metrics_of_a_run_shorter_than_the_trailing_mean():
    """0.5 s of force with the 1 s trailing mean: no broadcast error, and the metrics computed by hand."""
    t = np.arange(50) * 0.01
    force = 10.0 * (1.0 - np.exp(-t / 0.05))
    m = force_metrics(t, force, 10.0, 0.0)
    assert m["rmse"] == pytest.approx(np.sqrt(np.mean((force - 10.0) ** 2)))
    assert m["rise_time"] == pytest.approx(t[np.argmax(force >= 9.0)])       # 90 % of f*: 0.05 ln 10 s
    assert np.isnan(m["settling_time_smoothed"])            # a band held for 1 s cannot be seen in 0.5 s


def test_a_short_run_in_which_the_force_task_enters_has_metrics(tmp_path, capsys):
    out = tmp_path / "short"
    assert main(["run", "transition", "--duration", "0.5", "--set", "stack.events.0.when=a_n < 0.6", "--out", str(out),
                 "--quiet", "--no-plots", "--no-replay"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["complete"] and metrics["force"]["t_insert"] == 0.0
    assert "ST never" in capsys.readouterr().out            # the summary line's mark, as in the tables


def test_the_raw_sensor_reading_is_recorded_beside_the_filtered_one(tmp_path):
    """force_raw carries the sensor's noise (std f* / 10^(SNR/20) = 3.16 N at 10 dB); force_measured is its
    0.4 Hz low-pass, far quieter."""
    sim = Simulation(load_scenario("transition"), "cwbc", duration=3.0)
    sim.run(tmp_path)
    run = load_run(tmp_path)
    raw_noise = run["force_raw"] - run["force_true"]
    assert np.std(raw_noise) == pytest.approx(10.0 / 10 ** (10 / 20), rel=0.12)
    assert np.std(np.diff(run["force_measured"])) < 0.1 * np.std(np.diff(run["force_raw"]))
