"""Small frictions of the command line: controller names in any case, did-you-mean for misspelt names, a
contact change after the run's end refused, notes on the summary line, and no progress bar off a terminal."""

from __future__ import annotations

import io

import pytest

from uvms_wbc.cli import _print_metrics, build_parser
from uvms_wbc.control.modes import Mode, mode
from uvms_wbc.exceptions import ModelFileError, ParameterError
from uvms_wbc.sim.scenario import load_scenario, with_overrides
from uvms_wbc.suggestions import closest, did_you_mean


def test_controller_names_in_any_case():
    assert mode("CWBC") is Mode.CWBC and mode(" Hwbc ") is Mode.HWBC
    args = build_parser().parse_args(["run", "transition", "--controller", "CWBC"])
    assert args.controller == "cwbc"
    with pytest.raises(ParameterError, match="unknown controller 'xwbc'"):
        mode("xwbc")


def test_a_misspelt_subcommand_or_choice_gets_the_closest_name(capsys):
    with pytest.raises(SystemExit) as stop:
        build_parser().parse_args(["rn"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'rn'" in err and "(did you mean 'run'?)" in err and err.count("\n") == 1
    with pytest.raises(SystemExit):
        build_parser().parse_args(["run", "--controller", "cwcb"])
    assert "(did you mean 'cwbc'?)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        build_parser().parse_args(["zzzzzz"])
    assert "did you mean" not in capsys.readouterr().err          # nothing close: no guess


def test_suggestions_ignore_case_and_guess_nothing_far():
    assert closest("TRANSITON", ["transition", "fixed-contact"]) == ["transition"]
    assert did_you_mean("gain-stduy", ["gain-study", "moving-contact"]) == " (did you mean 'gain-study'?)"
    assert did_you_mean("qqqq", ["gain-study"]) == ""


def test_a_misspelt_scenario_name_gets_the_closest_shipped_one():
    with pytest.raises(ModelFileError, match=r"no scenario 'transiton' \(did you mean 'transition'\?\)"):
        load_scenario("transiton")


def test_a_contact_change_after_the_runs_end_is_refused():
    scenario = load_scenario("moving-contact")
    assert scenario.contact_change is not None and scenario.contact_change.time < scenario.duration
    with pytest.raises(ParameterError, match=r"contact_change.time: 99 s is after the run's end"):
        with_overrides(scenario, {"contact_change.time": 99.0})


def test_the_summary_line_carries_the_runs_notes(capsys):
    _print_metrics("transition/cwbc", {"complete": True, "force_mean_last_2s": 0.0, "real_time_factor": 20.0,
                                       "notes": ["the force task L_f never entered the stack: no force metrics"]})
    line = capsys.readouterr().out
    assert line.count("\n") == 1 and "note: the force task L_f never entered the stack" in line


def test_the_run_bar_draws_nothing_where_stderr_is_not_a_terminal(monkeypatch):
    from uvms_wbc.sim.simulator import _progress

    stream = io.StringIO()                    # not a terminal: a log file or a pipe
    monkeypatch.setattr("sys.stderr", stream)
    bar = _progress(100, "transition/cwbc")
    bar.update(50)
    bar.close()
    assert stream.getvalue() == ""
