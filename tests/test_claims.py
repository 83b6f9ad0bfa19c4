"""The paper's Sec. 5 claims as measured statements (``uvms-wbc claims``): the statistics and verdicts, the per-run
quantities on arrays whose answer is known, every statement computed on short runs of every scenario, the maps'
model files and figure, and the command line's bad input."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from uvms_wbc.claims import evaluate as ev
from uvms_wbc.claims.maps import MAPS, PAPER_TOOL, draw_map, maps_for, margin, tool_files
from uvms_wbc.claims.quantities import (
    VERSION,
    centred_mean,
    force_quantities,
    motion_quantities,
    quaternion_angle,
    trailing_mean,
)
from uvms_wbc.claims.statements import BY_NAME, CLAIMS, SCENARIOS, paired_ratio
from uvms_wbc.claims.stats import (
    FAILS,
    HOLDS,
    NO_DATA,
    SUMMARIES,
    TESTS,
    UNDECIDED,
    fraction_ci,
    mean_ci,
    median_ci,
    point_verdict,
    ratio,
    relative_difference,
    verdict,
)
from uvms_wbc.cli import main
from uvms_wbc.sim.experiments import cases
from uvms_wbc.sim.scenario import load_scenario

INF = math.inf


# ---------------------------------------------------------------- statistics and verdicts

def test_ratios_and_differences_take_a_time_that_never_came():
    assert ratio(2.0, 4.0) == 0.5 and ratio(INF, 1.0) == INF and ratio(1.0, INF) == 0.0
    assert ratio(0.0, 0.0) == 1.0 and ratio(1.0, 0.0) == INF and math.isnan(ratio(INF, INF))
    assert relative_difference(3.0, 1.0) == pytest.approx(1.0) and relative_difference(INF, 1.0) == 2.0
    assert relative_difference(1.0, INF) == -2.0 and relative_difference(0.0, 0.0) == 0.0
    assert math.isnan(relative_difference(float("nan"), 1.0))


def test_the_median_interval_holds_infinite_values_and_the_fraction_is_exact():
    med, ci = median_ci([1.0, 2.0, 3.0, INF, INF, float("nan")])
    assert med == 3.0 and ci[0] <= med <= ci[1] and ci[1] == INF          # the lower median: no inf - inf
    med, ci = median_ci([1.0, 1.1, 0.9, 1.05, 0.95] * 4)
    assert med == pytest.approx(1.0) and 0.9 <= ci[0] < 1.0 < ci[1] <= 1.1
    assert median_ci([2.0]) == (2.0, None)
    share, ci = fraction_ci([1.0] * 50)
    assert share == 1.0 and ci[0] == pytest.approx(0.025 ** (1 / 50))      # Clopper-Pearson, 50 of 50
    share, ci = fraction_ci([1.0] * 9 + [0.0])
    assert share == 0.9 and ci[0] < 0.9 < ci[1] < 1.0
    mean, ci = mean_ci([1.0, 2.0, 3.0, float("nan")])
    assert mean == 2.0 and ci[0] < 2.0 < ci[1]


@pytest.mark.parametrize("interval, test, threshold, expected", [
    ([0.5, 0.9], "<", 1.0, HOLDS), ([1.1, 2.0], "<", 1.0, FAILS), ([0.9, 1.1], "<", 1.0, UNDECIDED),
    ([1.1, 2.0], ">", 1.0, HOLDS), ([0.2, 1.0], ">", 1.0, FAILS), ([0.9, 1.1], ">", 1.0, UNDECIDED),
    ([-0.05, 0.05], "within", 0.1, HOLDS), ([0.2, 0.3], "within", 0.1, FAILS), ([-0.3, -0.2], "within", 0.1, FAILS),
    ([0.05, 0.2], "within", 0.1, UNDECIDED), ([0.93, 1.0], ">=", 0.9, HOLDS), ([0.5, 0.8], ">=", 0.9, FAILS),
    ([0.8, 1.0], ">=", 0.9, UNDECIDED), (None, "<", 1.0, NO_DATA),
])
def test_a_verdict_reads_the_whole_interval(interval, test, threshold, expected):
    assert verdict(interval, test, threshold) == expected


def test_a_single_value_is_judged_as_an_interval_of_zero_width():
    assert point_verdict(0.5, "<", 1.0) == HOLDS and point_verdict(1.0, "<", 1.0) == FAILS
    assert point_verdict(float("nan"), "<", 1.0) == NO_DATA


# ---------------------------------------------------------------- the claims as data

def test_every_claim_is_complete_and_reads_runs_its_scenario_makes():
    assert len(BY_NAME) == len(CLAIMS) >= 20
    for c in CLAIMS:
        assert c.test in TESTS and c.summary in SUMMARIES and c.words and c.statement and c.why, c.name
        assert c.name.startswith(c.section + "-"), c.name
        assert set(cases(load_scenario(c.scenario), c.labels if c.scenario != "gain-study" else None)) \
            == set(c.labels), c.name
    assert set(SCENARIOS) == {"fixed-contact", "moving-contact", "gain-study", "transition"}
    # the brief's minimum: each of the paper's qualitative statements is here
    for name in ("5.1-force-quicker", "5.1-force-stabler", "5.1-moments-similar", "5.1-quaternion-similar",
                 "5.1-vehicle-fluctuates-more", "5.1-joints-fluctuate-less", "5.2-force-fluctuates-less",
                 "5.2-both-recover", "5.3-low-gain-slow", "5.3-high-gain-oscillates", "5.3-gain-balanced",
                 "5.4-hwbc-fluctuates-more", "5.4-rmse-close", "5.4-st-close", "5.4-os-far-lower"):
        assert name in BY_NAME


def test_a_paired_sample_keeps_the_seeds_both_runs_finished():
    runs = {"cwbc": {1: {"settling_time": 2.0}, 2: {"settling_time": float("nan")}, 3: {"settling_time": 1.0}},
            "owbc": {1: {"settling_time": 1.0}, 2: {"settling_time": 1.0}}}
    assert paired_ratio("settling_time", "cwbc", "owbc")(runs) == {"": [2.0, INF]}


# ---------------------------------------------------------------- quantities on known arrays

def test_moving_means_and_quaternion_angles():
    x = np.arange(10.0)[:, None] * np.ones((1, 2))
    assert np.allclose(centred_mean(x, 3)[1:-1], x[1:-1]) and centred_mean(x, 3)[0, 0] == pytest.approx(1 / 3)
    assert np.allclose(trailing_mean(np.arange(4.0), 2), [0.0, 0.5, 1.5, 2.5])
    q = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    ref = np.array([[-1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
    assert np.allclose(quaternion_angle(q, ref), [0.0, math.pi])


def test_force_quantities_split_the_ripple_and_time_the_fluctuation():
    t = np.arange(0.0, 20.0, 0.01)
    fast = 0.3 * np.sin(2 * np.pi * 3.0 * t)                 # 3 Hz: all of it fast
    f = np.where(t < 4.0, 0.0, 10.0 + fast)
    metrics = {"force": {"t_insert": 4.0, "rise_time": 0.0}}
    q = force_quantities(t, f, 10.0, metrics)
    assert q["force_ripple"] == pytest.approx(0.3 / math.sqrt(2), rel=0.01)
    assert q["force_ripple_fast"] == pytest.approx(0.3 / math.sqrt(2), rel=0.05)
    assert q["force_ripple_slow"] < 0.05
    assert q["transition_fluctuation"] == pytest.approx(0.3 / math.sqrt(2), rel=0.02)
    assert q["final_force_error"] < 0.01 and math.isnan(q["recovery_time"])
    # a contact change at 12 s leaves the 5 s after it out of the steady windows
    step = np.where((t >= 12.0) & (t < 17.0), 5.0, 0.0)
    q = force_quantities(t, f + step, 10.0, {**metrics, "contact_change": {"time": 12.0}})
    assert q["force_ripple"] == pytest.approx(0.3 / math.sqrt(2), rel=0.02)
    assert q["force_ripple_fast"] == pytest.approx(0.3 / math.sqrt(2), rel=0.05)     # the jump is not seen
    # a steady offset is ripple about f* but no fluctuation
    q = force_quantities(t, f + 0.4, 10.0, metrics)
    assert q["force_ripple"] == pytest.approx(math.hypot(0.4, 0.3 / math.sqrt(2)), rel=0.01)
    assert q["force_fluctuation"] == pytest.approx(0.3 / math.sqrt(2), rel=0.01)


def test_velocity_fluctuations_count_what_is_faster_than_a_second():
    t = np.arange(0.0, 30.0, 0.01)
    v = np.zeros((t.size, 12))
    v[:, 0] = 0.1 * t / 30.0                                  # a slow ramp: no fluctuation
    v[:, 6] = 0.02 * np.sin(2 * np.pi * 4.0 * t)              # 4 Hz on a joint
    q = motion_quantities({"t": t, "v": v}, t_insert=10.0)
    assert q["vehicle_linear_fluctuation"] < 1e-3 and q["vehicle_angular_fluctuation"] == 0.0
    assert q["joint_fluctuation"] == pytest.approx(0.02 / math.sqrt(2), rel=0.05)
    assert q["joint_fluctuation_in_contact"] == pytest.approx(0.02 / math.sqrt(2), rel=0.05)


# ---------------------------------------------------------------- the sweep's hook

def _row_count(result) -> dict[str, float]:
    """A per-run quantity for the hook's test: the rows the run recorded."""
    return {"rows": float(result.arrays["t"].size)}


def test_a_sweep_case_keeps_what_its_quantities_function_returns():
    from uvms_wbc.sim.sweep import run_case

    sc = load_scenario("transition")
    row = run_case(sc, "hwbc", 1, 0.05, quantities=_row_count)
    assert row["status"] == "done" and row["quantities"] == {"rows": 5.0}
    assert "quantities" not in run_case(sc, "hwbc", 1, 0.05)          # without the hook: the row as before


# ---------------------------------------------------------------- every statement on short runs

SHORT = {name: {"duration": 10.5} for name in SCENARIOS}
SHORT["moving-contact"] = {"duration": 12.0, "contact_change.time": 6.0}
"""Short runs that still hold every quantity: L_f enters at ~4.1 s, the steady windows start 5 s later, the
moving contact changes at 6 s (and the force is back within 5 % before 12 s)."""


@pytest.fixture(scope="module")
def short_report(tmp_path_factory):
    """Every claim over 2 seeds of short runs, on an in-process cluster of one worker."""
    from distributed import Client, LocalCluster

    out = tmp_path_factory.mktemp("claims")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0") as cl, \
            Client(cl, set_as_default=False) as client:
        report = ev.evaluate_claims(CLAIMS, [1, 2], out, client=client, overrides=SHORT)
    return out, report


def test_every_statement_computes_on_short_runs(short_report):
    out, report = short_report
    assert [r["name"] for r in report["claims"]] == [c.name for c in CLAIMS]
    assert all(c["done"] == c["cases"] for c in report["sweeps"].values())
    for r in report["claims"]:
        assert r["verdict"] in (HOLDS, FAILS, UNDECIDED, NO_DATA), r["name"]
        assert r["n"] == 2 and r["ci95"] is not None and not math.isnan(r["value"]), r["name"]
    saved = json.loads((out / "claims.json").read_text())
    assert [r["verdict"] for r in saved["claims"]] == [r["verdict"] for r in report["claims"]]
    md = (out / "claims.md").read_text()
    assert "over 2 seeds" in md and "`5.4-os-far-lower`" in md and "\\|mean f - f*\\|" in md
    # what a 10 s run already shows: HWBC's direct switch overshoots far more, CWBC rises more slowly
    by = {r["name"]: r for r in report["claims"]}
    assert by["5.4-os-far-lower"]["verdict"] == HOLDS and by["5.4-table3-rmse-lower"]["verdict"] == FAILS
    assert by["5.3-low-gain-slow"]["verdict"] == HOLDS and by["5.3-high-gain-fast"]["verdict"] == HOLDS


def test_a_second_evaluation_reads_the_runs_on_disk(short_report, monkeypatch):
    out, report = short_report

    def no_cluster(*_args, **_kwargs):
        raise AssertionError("every run is on disk: no cluster should start")

    monkeypatch.setattr("uvms_wbc.sim.cluster.open_client", no_cluster)
    again = ev.evaluate_claims(CLAIMS, [1, 2], out, jobs=1, overrides=SHORT)
    assert [(r["value"], r["verdict"]) for r in again["claims"]] == [(r["value"], r["verdict"])
                                                                     for r in report["claims"]]
    records = [json.loads(line) for line in (out / "sweeps" / "transition" / "cases.jsonl").read_text().splitlines()]
    assert len(records) == 4 and all(r["quantities"]["version"] == VERSION for r in records)


def test_quantities_of_older_definitions_are_refused():
    row = {"status": "done", "label": "cwbc", "seed": 1, "quantities": {"version": VERSION - 1, "rmse": 1.0}}
    with pytest.raises(ev.StaleQuantities, match="version"):
        ev.runs_from_rows([row])


# ---------------------------------------------------------------- maps

def test_the_paper_tool_gives_the_shipped_urdf(tmp_path):
    from uvms_wbc.model import model_dir

    urdf, _ = tool_files(PAPER_TOOL, tmp_path)
    assert urdf.read_text() == (model_dir() / "uvms.urdf").read_text()
    longer, longer_params = tool_files(0.3716, tmp_path)
    assert 'xyz="0 0 0.3716"' in longer.read_text() and "tool_length = 0.3716" in longer_params.read_text()


def test_every_map_decides_failing_claims_and_draws(tmp_path):
    assert all(name in BY_NAME for m in MAPS for name in m.claims)
    assert [m.name for m, _ in maps_for([BY_NAME["5.4-st-close"]])] == ["transition-rmse"]
    spec = MAPS[0]
    claim = BY_NAME[spec.claims[0]]
    grid = [[{"value": v, "verdict": point_verdict(v, claim.test, claim.threshold)}
             for v in np.linspace(0.5, 2.0, len(spec.y.values))] for _ in spec.x.values]
    grid[0][0] = {"value": INF, "verdict": FAILS}
    path = draw_map(spec, claim, grid, tmp_path / "map.png", 10)
    assert path.stat().st_size > 10_000
    assert margin(claim, 0.5) == pytest.approx(math.log10(2)) and margin(claim, INF) == -INF
    assert margin(BY_NAME["5.4-rmse-close"], -0.5) == pytest.approx(-0.25)


def test_every_cell_runs_with_all_of_its_overrides(tmp_path):
    """Both axes of a cell reach its runs (a scenario re-read for the second would drop the first's keys)."""
    from uvms_wbc.claims.maps import cell_sweeps
    from uvms_wbc.sim.sweep import sweep_cases

    joints = next(m for m in MAPS if m.name == "joints-5.1")
    seen = set()
    for labels, ignored, _oi, oj, sc, grid in cell_sweeps(joints, tmp_path):
        for case in sweep_cases(sc, grid, [1], list(labels)):
            spread = joints.y.values[oj if ignored != "y" else 0]
            assert case.scenario.weights["L_f"] == pytest.approx(spread ** 3)
            assert case.scenario.weights["L_ps"] == pytest.approx(spread)
            cost = case.scenario.stack.velocity_cost
            seen.add((case.controller, float(cost[0]), spread))
    assert len(seen) == 5 + 5 * 4                        # CWBC ignores OWBC's weights: once per cost
    force = next(m for m in MAPS if m.name == "force-speed")
    for _labels, _ignored, oi, _oj, sc, grid in cell_sweeps(force, tmp_path):
        tool = force.x.values[oi]
        for case in sweep_cases(sc, grid, [1], ["cwbc"]):
            assert case.scenario.stack.events[0].when.threshold == pytest.approx(tool - 0.0006)
            assert case.scenario.model.urdf.name == f"uvms_tool_{tool:.4f}.urdf"


# ---------------------------------------------------------------- the command line

@pytest.mark.parametrize("args, says", [
    (["--claims", "5.1-force-quiker"], "unknown claim '5.1-force-quiker' (did you mean '5.1-force-quicker'?)"),
    (["--claims", "5.1,"], "--claims '5.1,': an empty name"),
    (["--seeds", ""], "--seeds ''"),
    (["--seeds", "3-1"], "--seeds '3-1'"),
    (["--maps", "--map-seeds", "x"], "--map-seeds 'x'"),
    (["--jobs", "0"], "--jobs '0'"),
])
def test_bad_claims_input_is_one_line_and_exit_2(tmp_path, capsys, args, says):
    assert main(["claims", *args, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert says in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_the_list_names_each_claim_with_its_statement(capsys):
    assert main(["claims", "--list", "--claims", "5.4"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(" ")[0] for line in lines] == [c.name for c in CLAIMS if c.section == "5.4"]


def test_maps_run_for_the_chosen_claims_only(tmp_path, capsys, monkeypatch):
    calls = []

    def fake_evaluate(claims, seeds, out, **_kwargs):
        return {"claims": [], "sweeps": {}, "wall_s": 0.0}

    def fake_map(spec, seeds, out, *, claims, **_kwargs):
        calls.append((spec.name, tuple(claims), tuple(seeds)))
        return [{"name": c, "map": spec.name, "figure": f"{c}.png", "cells": 25, "holds": 1, "fails": 24,
                 "undecided": 0} for c in claims]

    monkeypatch.setattr("uvms_wbc.claims.evaluate.evaluate_claims", fake_evaluate)
    monkeypatch.setattr("uvms_wbc.claims.maps.run_map", fake_map)
    args = ["claims", "--claims", "5.4-st-close,5.1-force-quicker", "--maps", "--map-seeds", "1-3", "--quiet",
            "--out", str(tmp_path)]
    assert main(args) == 0
    assert calls == [("force-speed", ("5.1-force-quicker",), (1, 2, 3)), ("transition-rmse", ("5.4-st-close",),
                                                                           (1, 2, 3))]
    assert "map 5.4-st-close: 5.4-st-close.png (1 of 25 cells hold, 24 fail, 0 undecided)" in capsys.readouterr().out


# ---------------------------------------------------------------- full length (slow)

@pytest.mark.slow
def test_the_claims_at_full_length_on_two_seeds(tmp_path):
    """The page's verdicts that two full-length seeds already decide."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0") as cl, \
            Client(cl, set_as_default=False) as client:
        report = ev.evaluate_claims(CLAIMS, [1, 2], tmp_path, client=client)
    by = {r["name"]: r for r in report["claims"]}
    assert by["5.1-force-quicker"]["value"] > 1.5            # OWBC settles first (README: 0.54 vs 1.07 s)
    assert by["5.1-force-stabler"]["value"] < 0.2            # CWBC overshoots far less (0.31 vs 5.14 N)
    assert by["5.4-os-far-lower"]["value"] > 8.0             # README over 50 seeds: median 11.1x
    assert by["5.4-table3-rmse-lower"]["value"] > 1.5        # HWBC's RMSE the lower (0.59x)
    assert by["5.2-both-recover"]["value"] == 1.0


def _table_rows(md: str) -> dict[str, list[str]]:
    """The claims table of a Markdown text: claim name -> (paper, statement, holds if) cells."""
    rows = {}
    for line in md.splitlines():
        if line.startswith("| `"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
            rows[cells[0].strip("`")] = [cells[1], cells[2], cells[4]]
    return rows


def test_the_docs_page_states_every_claim_as_the_code_does(short_report):
    """docs/claims.md holds the table the code writes: the same claims, words, statements and thresholds
    (the values and verdicts are the 50-seed ones, which the short runs cannot give)."""
    out, _ = short_report
    code = _table_rows((out / "claims.md").read_text())
    page = _table_rows((Path(__file__).parents[1] / "docs" / "claims.md").read_text())
    assert list(page) == list(code)
    for name in code:
        assert page[name] == code[name], name
