"""The ``[[tasks]] tolerance`` key: a task's settling band from the scenario file to its ``settling_time`` in the
run's metrics (and the run file), checked against the band recomputed from the recorded end-effector position;
bad values refused, as one line and exit 2 on the command line."""

from __future__ import annotations

import numpy as np
import pytest
from _cli_process import ROOT, run_cli

import uvms_wbc
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.sim.scenario import parse_scenario, with_overrides

DATA = ROOT / "tests" / "data"
TARGET = np.array([1.3, 0.25, 5.0])       # the reach task's target in box_arm_reach.toml [m]


def _scenario(tolerance: str | None):
    text = (DATA / "box_arm_reach.toml").read_text().replace("duration = 8.0", "duration = 6.0")
    if tolerance is not None:
        text = text.replace("max_rate = 0.2\n", f"max_rate = 0.2\ntolerance = {tolerance}\n")
    return parse_scenario(text, DATA / "reach-band.toml")


def _settling(t: np.ndarray, error: np.ndarray, band: float, entry: float, hold: float = 1.0) -> float:
    """From ``entry`` [s], the first row after which ``error`` stays within ``band`` to the end, held ``hold`` s."""
    after = np.flatnonzero(t >= entry - 1e-9)
    for k in after:
        if np.all(error[k:] <= band):
            return float(t[k] - entry) if t[-1] - t[k] >= hold else float("nan")
    return float("nan")


def test_the_scenarios_band_sets_the_settling_time_the_others_keep_their_types():
    sc = _scenario("0.02")
    assert sc.tolerances == {"reach": 0.02} and sc.task("reach").tolerance == 0.02
    result = uvms_wbc.Simulation(sc, controller="hwbc").run()
    t, p = result.arrays["t"], result.arrays["p_ee"]
    error = np.linalg.norm(TARGET - p, axis=1)            # the reach error, from the recorded position of E
    reach = result.metrics["tasks"]["reach"]
    assert reach["tolerance"] == 0.02 and reach["entered_at"] == pytest.approx(1.0)
    expected = _settling(t, error, 0.02, 1.0)
    assert np.isfinite(expected) and reach["settling_time"] == pytest.approx(expected, abs=1e-9)
    assert result.metrics["tasks"]["posture"]["tolerance"] == 1e-2        # the posture type's default
    # a band 20 times tighter settles later (or not within the run), by the same rule
    tight = with_overrides(sc, {"tasks.reach.tolerance": 1e-3})
    assert tight.tolerances == {"reach": 1e-3}
    strict = uvms_wbc.Simulation(tight, controller="hwbc").run().metrics["tasks"]["reach"]
    later = _settling(t, error, 1e-3, 1.0)
    assert strict["tolerance"] == 1e-3
    assert (np.isnan(later) and np.isnan(strict["settling_time"])) or strict["settling_time"] == pytest.approx(
        later, abs=1e-9)
    assert np.isnan(later) or later > expected


@pytest.mark.parametrize(("value", "message"), [
    ("0", "must be in (0, 10000], got 0"), ("-1e-3", "must be in (0, 10000], got -0.001"),
    ("inf", "must be finite"), ("nan", "must be finite"), ('"1 mm"', "expected a number"),
    ("2e4", "must be in (0, 10000]"),
])
def test_a_band_that_is_not_a_positive_finite_number_is_refused(value, message):
    with pytest.raises(ParameterError, match=r"tasks\[3\] \('reach'\)\.tolerance: " + message.replace("(", r"\(")
                       .replace(")", r"\)").replace("[", r"\[").replace("]", r"\]")):
        _scenario(value)


def test_an_inequality_task_takes_no_band():
    text = (DATA / "box_arm_reach.toml").read_text().replace('type = "joint_limits"',
                                                             'type = "joint_limits"\ntolerance = 0.1')
    with pytest.raises(ParameterError, match=r"limits'\)\.tolerance: a 'joint_limits' task has no error to settle"):
        parse_scenario(text, DATA / "x.toml")


@pytest.mark.slow
def test_a_bad_band_on_the_command_line_is_one_line_and_exit_2(tmp_path):
    p = run_cli("run", "falcon-bravo7", "--set", "tasks.reach.tolerance=-1", "--duration", "0.5", "--quiet",
                cwd=tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "--set tasks.reach.tolerance: must be in (0, 10000], got -1" in p.stderr
    assert not (tmp_path / "runs").exists()
