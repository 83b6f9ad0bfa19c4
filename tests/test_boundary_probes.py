"""Hostile but realistic arguments at the boundaries a user reaches: each gives the package's named error (or a
finite, checked answer), never an abort, a foreign exception or NaN returned without a word."""

from __future__ import annotations

import numpy as np
import pytest
from _cli_process import run_cli

import uvms_wbc
from uvms_wbc import _core, _sim
from uvms_wbc.exceptions import NonFiniteError, ParameterError, ShapeError, UvmsWbcError
from uvms_wbc.sim.plant import Plant
from uvms_wbc.solvers import HierarchicalSolver, Level
from uvms_wbc.solvers.exceptions import StackError


@pytest.mark.parametrize("levels", [["a", "b"], "abc", [np.zeros(3)], [None], [1.0]])
def test_level_residuals_of_entries_that_are_not_levels_are_named(levels):
    # these ended the interpreter (std::terminate on a Python error thrown inside the binding)
    with pytest.raises(ShapeError, match=r"level_residuals: level 0"):
        _sim.level_residuals(levels, np.zeros(3))


def test_level_residual_norm_names_bad_levels_and_a_non_finite_zeta():
    level = Level(np.eye(2), np.zeros(2), np.ones(2))
    with pytest.raises(ShapeError, match="level_residual_norm"):
        _core.level_residual_norm("abc", np.zeros(2))
    with pytest.raises(ShapeError, match="level_residual_norm"):
        _core.level_residual_norm(level, np.zeros(3))
    with pytest.raises(NonFiniteError, match="zeta must be finite"):
        _core.level_residual_norm(level, np.array([np.nan, 0.0]))
    assert _core.level_residual_norm(level, np.array([2.0, 0.5])) == pytest.approx(1.0)   # only row 0 is out, by 1


def test_the_compiled_cascade_checks_its_size_bounds_and_entries():
    opts = _core.CascadeOptions()
    with pytest.raises(ShapeError, match="must have n = 3 entries, got 2 and 3"):
        _core.Cascade(3, np.zeros(2), np.ones(3), True, opts)
    with pytest.raises(NonFiniteError, match="NaN"):
        _core.Cascade(2, np.array([np.nan, 0.0]), np.ones(2), True, opts)
    with pytest.raises(ParameterError, match="Cascade: n"):
        _core.Cascade(0, np.zeros(0), np.zeros(0), False, opts)
    c = _core.Cascade(2, -np.ones(2), np.ones(2), True, opts)
    with pytest.raises(ShapeError, match="stack entry 1 is not a Level"):
        c.advance(c.begin(), [Level(np.eye(2), 0.5, 0.5), "x"], "main", True)
    with pytest.raises(StackError, match="stack entry 0"):                       # the public path names it too
        HierarchicalSolver(2).solve([np.eye(2)])


def test_robot_integration_and_energies_refuse_what_overflows(robot):
    q = robot.configuration(position=[0.0, 0.0, 2.0])
    v = np.zeros(robot.nv)
    with pytest.raises(ParameterError, match=r"UVMS\.integrate: dt"):
        robot.integrate(q, v, "x")
    with pytest.raises(NonFiniteError, match=r"UVMS\.integrate: dt"):
        robot.integrate(q, v, np.nan)
    with pytest.raises(NonFiniteError, match=r"UVMS\.integrate"):
        robot.integrate(q, np.full(robot.nv, 1e308), 1e10)
    np.testing.assert_allclose(robot.integrate(q, np.r_[1.0, np.zeros(robot.nv - 1)], 0.5)[:3], [0.5, 0.0, 2.0])
    with pytest.raises(NonFiniteError, match="kinetic_energy"):
        robot.kinetic_energy(q, np.full(robot.nv, 1e200))
    with pytest.raises(NonFiniteError, match="potential_energy"):
        robot.potential_energy(robot.configuration(position=[0.0, 0.0, 1e308]))


def test_thrusters_give_a_finite_error_for_huge_requests_and_refuse_overflowing_thrusts(robot):
    t = robot.thrusters
    a = t.allocate([1e200] * 6)
    assert np.isfinite(a.error) and a.error == pytest.approx(np.hypot.reduce(a.wrench - a.requested))
    with pytest.raises(NonFiniteError, match=r"ThrusterSet\.wrench"):
        t.wrench([1e308] * t.count)


def test_a_plant_step_with_an_external_that_is_not_a_function_is_named(robot):
    plant = Plant(robot, robot.configuration(position=[0.0, 0.0, 2.0]), np.zeros(robot.nv))
    with pytest.raises(ParameterError, match="external must be None or a function"):
        plant.step(np.zeros(robot.nv), 5, 1e-3)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"seed": 2**70}, "Simulation: seed"), ({"seed": 1.5}, "Simulation: seed"), ({"seed": -1}, "Simulation: seed"),
    ({"seed": "x"}, "Simulation: seed"), ({"duration": 1e15}, "memory"), ({"duration": "x"}, "Simulation: duration"),
    ({"duration": np.nan}, "Simulation: duration"), ({"duration": -1.0}, "Simulation: duration"),
    ({"duration": 1e-9}, "shorter than one recorded row"),
])
def test_a_simulation_checks_its_seed_and_duration_as_the_command_line_does(kwargs, match):
    with pytest.raises(UvmsWbcError, match=match):
        uvms_wbc.Simulation(uvms_wbc.load_scenario("falcon-bravo7"), **kwargs)


def test_a_run_shorter_than_one_recorded_row_is_refused_on_the_command_line(tmp_path):
    p = run_cli("run", "falcon-bravo7", "--duration", "1e-9", "--out", "x", cwd=tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    assert "shorter than one recorded row" in p.stderr


@pytest.mark.parametrize("bad", [None, 5, b"name"])
def test_scenarios_named_by_something_else_than_text_are_refused(bad):
    with pytest.raises(ParameterError, match="load_scenario"):
        uvms_wbc.load_scenario(bad)
    with pytest.raises(ParameterError, match="parse_scenario"):
        uvms_wbc.sim.scenario.parse_scenario(bad)
