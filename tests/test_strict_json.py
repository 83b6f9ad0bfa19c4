"""The JSON files the package writes are strict JSON: a value that does not exist is null with its reason
beside it, and reads back as the NaN the tables show as "never"."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from uvms_wbc import strict_json


def _strict_loads(text: str):
    """A parser that refuses NaN and Infinity, as JavaScript's JSON.parse does."""
    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_non_finite_numbers_become_null_with_a_reason_and_come_back():
    metrics = {"force": {"rmse": 0.5, "settling_time": float("nan"), "overshoot": np.float64("nan"),
                         "peaks": [1.0, float("inf")]},
               "count": np.int64(3), "series": np.array([1.5, 2.5])}
    text = strict_json.dumps(metrics, indent=2)
    data = _strict_loads(text)
    force = data["force"]
    assert force["settling_time"] is None and force["settling_time_null"] == strict_json.NEVER
    assert force["overshoot"] is None and force["overshoot_null"] == strict_json.NO_SAMPLES
    assert force["peaks"] == [1.0, None] and force["rmse"] == 0.5
    assert data["count"] == 3 and data["series"] == [1.5, 2.5]
    back = strict_json.loads(text)
    assert math.isnan(back["force"]["settling_time"]) and math.isnan(back["force"]["overshoot"])
    assert "settling_time_null" not in back["force"] and back["force"]["rmse"] == 0.5


def test_a_null_without_its_reason_stays_none_and_older_files_still_read():
    assert strict_json.loads('{"max_residual": {"L_f": null}}') == {"max_residual": {"L_f": None}}
    assert math.isnan(strict_json.loads('{"settling_time": NaN}')["settling_time"])


def test_what_is_not_json_at_all_is_refused():
    with pytest.raises(TypeError):
        strict_json.dumps({"x": object()})


@pytest.mark.slow
def test_a_run_that_never_inserts_its_force_task_writes_strict_metrics_and_says_so(tmp_path):
    from uvms_wbc.sim.experiments import run_one
    from uvms_wbc.sim.scenario import load_scenario

    result = run_one(load_scenario("transition"), "cwbc", tmp_path, duration=0.5)
    data = _strict_loads((tmp_path / "metrics.json").read_text())
    assert "force" not in data
    assert any("never entered the stack" in note for note in result.metrics["notes"])
    assert data["notes"] == result.metrics["notes"]
