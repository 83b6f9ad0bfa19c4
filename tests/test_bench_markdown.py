"""The benchmark report's Markdown, section by section, on a small hand-made report (no benchmark is run)."""

from __future__ import annotations

import copy
from typing import Any

import pytest

from uvms_wbc.bench.report_markdown import (
    STAGE_COLUMNS,
    format_markdown,
    section_closed_loop,
    section_goals,
    section_header,
    section_memory,
    section_paper_stack,
    section_peers,
    section_scaling,
    section_sweep,
    section_weighted_ik,
)


def _timing(median: float, iqr: float = 1.0) -> dict[str, float]:
    return {"median_us": median, "iqr_us": iqr}


def _ratio(median: float, q25: float, q75: float) -> dict[str, float]:
    return {"median": median, "q25": q25, "q75": q75, "samples": 4}


def _point(levels: int, hwbc: float, daqp: float | None, paths: bool = True) -> dict[str, Any]:
    timing = {"hwbc": _timing(hwbc)}
    if daqp is not None:
        timing["daqp_hierarchy"] = _timing(daqp)
    p: dict[str, Any] = {"levels": levels, "timing": timing, "failures": {}}
    if paths:
        p["hwbc_paths"] = {"qps_per_step_mean": 0.5 * levels, "iterations_per_step_mean": 7.0, "errors": 0}
    return p


@pytest.fixture
def report() -> dict[str, Any]:
    fit = {"exponent": 0.9, "r2": 0.987, "intercept_us": 12.0, "slope_us": 3.25}
    return {
        "options": {"quick": True},
        "machine": {"cpu": "Test CPU", "cores": 2, "platform": "Linux-test", "python": "3.11.7",
                    "packages": {"numpy": "2.0.0", "casadi": None}, "commit": None,
                    "load_average_start": [1.5, 1.25, 1.0], "load_average_end": None},
        "date": "2024-01-02 03:04:05 UTC", "total_s": 19.6,
        "goals": [
            {"goal": "G met", "target": ">= 3x", "measured": 4.5, "met": True, "shortfall": "", "detail": "d1",
             "why": ""},
            {"goal": "G missed", "target": ">= 10x", "measured": 5.0, "met": False, "shortfall": "2x short",
             "detail": "d2", "why": "too slow"},
            {"goal": "G unmeasured", "target": "<= 2", "measured": None, "met": None, "shortfall": "",
             "detail": "d3", "why": ""},
        ],
        "paper_stack": {
            "rounds": 6,
            "inputs": {"states": 12, "scenario": "transition", "t_first": 0.5, "t_last": 5.75, "insert_time": 2.0,
                       "stack_s2": ["L_c", "L_f", "L_q"], "rows_s2": 14, "n": 13},
            "cascade": {
                "timing": {"hwbc": _timing(30.0, 2.0), "qpsolvers/daqp": _timing(600.0, 40.0),
                           "daqp_hierarchy": _timing(20.0, 1.5)},
                "ratios_to_hwbc": {"qpsolvers/daqp": _ratio(20.0, 18.0, 22.0),
                                   "daqp_hierarchy": _ratio(0.66, 0.6, 0.7)},
                "agreement": {"qpsolvers/daqp": {"agrees": True, "worst_level_residual_excess": 1e-9,
                                                 "max_abs_zeta_diff": 2e-8},
                              "daqp_hierarchy": {"agrees": False, "worst_level_residual_excess": 3e-3,
                                                 "max_abs_zeta_diff": 1e-2}},
                "failures": {"qpsolvers/daqp": 2},
                "hwbc_paths": {"steps_with_a_qp": 3, "steps": 12, "qps_per_step_mean": 0.25},
                "by_binding": {
                    "binding": {"inputs": 4, "timing": {"hwbc": _timing(40.0), "qpsolvers/daqp": _timing(700.0),
                                                        "daqp_hierarchy": _timing(25.0)},
                                "ratios_to_hwbc": {"qpsolvers/daqp": _ratio(17.5, 17.0, 18.0)},
                                "hwbc_paths": {"qps_per_step_mean": 1.5}},
                    "nothing_binds": {"inputs": 0},
                },
            },
            "ik": {"owbc_qp": {"statuses": {"solved": 12}, "iterations_mean": 9.4, "qps_per_step_mean": 1.0},
                   "timing": {"owbc_step": _timing(80.0), "pink/daqp": _timing(400.0, 30.0)},
                   "ratios_to_owbc_step": {},
                   "failures": {"pink/daqp": 1}},
        },
        "scaling_levels": {"n": 24, "rows_per_level": 4, "inputs": 2, "rounds": 3,
                           "fits": {"hwbc": fit, "daqp_hierarchy": dict(fit, exponent=float("nan"))},
                           "points": [_point(1, 10.0, 5.0), _point(2, 20.0, None)]},
        "closed_loop": {
            "duration_note": "3 s each",
            "runs": {"moving-contact": {"controller": "hwbc", "duration": 3.0, "wall_time": 0.3,
                                        "real_time_factor": 12.0, "complete": True, "peak_rss_mib": 160.4,
                                        "stage_us_per_ms": {"model": 20.0, "solver": 35.0, "other": 2.5}},
                     "transition": {"controller": "cwbc", "duration": 1.5, "wall_time": 0.5, "real_time_factor": 3.0,
                                    "complete": False, "stop_reason": "diverged", "peak_rss_mib": 150.0},
                     "gain-study": {"error": "boom", "peak_rss_mib": 99.0}},
            "memory": {"scenario": "moving-contact", "simulated_s": 29.99, "peak_rss_mib": 164.9,
                       "setup_only_peak_rss_mib": None},
        },
        "peers": {"qpsolvers/daqp": {"available": True, "version": "0.11.0", "reason": ""},
                  "tsid": {"available": False, "version": None, "reason": "no wheel here"}},
    }


def test_header_names_the_mode_and_leaves_out_unknowns(report):
    head = "\n".join(section_header(report))
    assert head.startswith("# uvms-wbc bench (quick run)\n")
    assert "Load average 1.5, 1.2, 1.0 at the start,  at the end" in head
    assert "Packages: numpy 2.0.0.  " in head and "casadi" not in head
    assert "Commit ?, 2024-01-02 03:04:05 UTC; the run took 20 s (`uvms-wbc bench --quick`)" in head
    report["options"]["quick"] = False
    full = "\n".join(section_header(report))
    assert "(full run)" in full and "--quick" not in full


def test_goals_table_states_met_missed_and_not_measured(report):
    lines = section_goals(report)
    assert "| G met | >= 3x | 4.50 | met |" in lines
    assert "| G missed | >= 10x | 5.00 | **missed**: 2x short |" in lines
    assert "| G unmeasured | <= 2 | - | not measured |" in lines
    assert "- G met: d1." in lines                      # no "Why:" where there is none
    assert "- G missed: d2. Why: too slow" in lines


def test_paper_stack_rows_carry_ratio_agreement_and_failures(report):
    lines = section_paper_stack(report)
    text = "\n".join(lines)
    assert "HWBC needed a QP on 3 of 12 steps (mean 0.25 QPs per step)" in text
    assert "S2 = L_c, L_f, L_q (14 rows, n = 13)" in text
    assert "| HWBC (ours) | 30 | 2.0 | 1 | reference | 0 |" in lines
    assert ("| cascade via qpsolvers + daqp | 600 | 40 | 20.00 (18.00-22.00) | yes (1.0e-09; 2.0e-08) | 2 |"
            in lines)
    assert "| DAQP hierarchical | 20 | 1.5 | 0.66 (0.60-0.70) | **no** (3.0e-03; 1.0e-02) | 0 |" in lines
    # the split by binding rows: a group without inputs shows dashes, a ratio missing from a group too
    assert "| HWBC (ours) | 40 | 1 | - | - |" in lines
    assert "| cascade via qpsolvers + daqp | 700 | 17.50 | - | - |" in lines
    assert "| DAQP hierarchical | 25 | - | - | - |" in lines
    assert lines[-1] == "\nRows bind: 4 inputs, HWBC 1.50 QPs per step; nothing binds: 0 inputs.\n"
    del report["paper_stack"]["cascade"]["by_binding"]
    assert not any("Split by" in line for line in section_paper_stack(report))


def test_weighted_ik_shows_owbc_qp_and_missing_ratios(report):
    lines = section_weighted_ik(report)
    assert lines[0] == "## Weighted IK: OWBC against Pink\n"
    assert any("statuses {'solved': 12}, 9 iterations and 1.0 QP runs per step" in line for line in lines)
    assert "| OWBC step from q (ours) | 80 | 1.0 | 1 | 0 |" in lines
    assert "| Pink solve_ik + daqp | 400 | 30 | - | 1 |" in lines
    del report["paper_stack"]["ik"]["owbc_qp"]
    assert not any("ProxSuite" in line for line in section_weighted_ik(report))


def test_scaling_levels_table_fits_and_plot(report):
    lines = section_scaling(report, "levels")
    assert lines[0] == "## Scaling in levels\n"
    assert "| levels | HWBC (ours) | DAQP hierarchical |" in lines
    assert "|---|---|---|" in lines                      # one column per method and one for the level count
    assert "| 1 | 10 | 5.0 (0.50) |" in lines
    assert "| 2 | 20 | - |" in lines
    assert "| DAQP hierarchical | - | 0.987 | 12 + 3.25 |" in lines
    assert "; ".join(["1: 0.5, 7, 0", "2: 1.0, 7, 0"]) in lines[-2]
    assert lines[-1] == "\n![cost against levels](scaling_levels.png)\n"
    assert not any(line.startswith("\nFailures") for line in lines)


def test_scaling_names_failures_and_drops_partial_paths(report):
    sc = report["scaling_levels"]
    sc["points"][1]["failures"] = {"daqp_hierarchy": "2 failures"}
    del sc["points"][0]["hwbc_paths"]
    lines = section_scaling(report, "levels")
    assert "\nFailures: DAQP hierarchical: 2 failures" in lines
    assert not any("HWBC's path per point" in line for line in lines)


def test_scaling_variables_has_arms_columns_and_absent_part_is_empty(report):
    assert section_scaling(report, "variables") == []
    sv = copy.deepcopy(report["scaling_levels"])
    for p, arms in zip(sv["points"], (1, 2), strict=True):
        p.update(arms=arms, variables=6 + 6 * arms, rows=10 * arms)
    report["scaling_variables"] = sv
    lines = section_scaling(report, "variables")
    assert "| arms | n | rows | HWBC (ours) | DAQP hierarchical |" in lines
    assert "|---|---|---|---|---|" in lines
    assert "| 2 | 18 | 20 | 20 | - |" in lines
    assert lines[-1] == "\n![cost against variables](scaling_variables.png)\n"


def test_closed_loop_rows_errors_and_stage_order(report):
    lines = section_closed_loop(report)
    head = next(line for line in lines if line.startswith("| scenario |"))
    assert " | ".join(STAGE_COLUMNS) in head
    ok = next(line for line in lines if line.startswith("| moving-contact |"))
    assert ok == "| moving-contact | hwbc | 3.0 | 0.3 | 12.0 | 20 | 35 | - | - | - | - | 2.5 | yes | 160 |"
    assert "| transition | cwbc | 1.5 | 0.5 | 3.0 |" in next(line for line in lines if "transition" in line)
    assert any(line.endswith(" | no: diverged | 150 |") for line in lines)
    assert "| gain-study | - | - | - | - | " + "| " * len(STAGE_COLUMNS) + "error: boom | 99.00 |" in lines
    assert lines[-1] == ""
    del report["closed_loop"]
    assert section_closed_loop(report) == [] and section_memory(report) == []


def test_memory_gives_both_peaks(report):
    (text,) = section_memory(report)[1:]
    assert "(moving-contact, 30 s simulated;" in text
    assert "**164.90 MiB**" in text and "(imports, models, scene): - MiB." in text


def test_sweep_only_when_measured(report):
    assert section_sweep(report) == []
    report["sweep"] = {"cases": 4, "scenario": "gain-study", "controller": "hwbc", "duration": 3.0,
                       "configs": {"1": {"workers": 1, "cases_per_min": 10.0, "wall_s": 24.0, "case_run_s": 5.0,
                                         "overhead_per_case_s": 1.0, "cluster_start_s": 2.0, "warm_up_s": 3.0}},
                       "parallel_efficiency": 0.9, "cores": 2, "load_average_start": None}
    (section,) = section_sweep(report)
    assert section.startswith("## Sweep throughput\n") and "**90 %**" in section


def test_peers_skipped_with_reason_and_disagreeing_named(report):
    lines = section_peers(report)
    assert "| qpsolvers/daqp | 0.11.0 | measured |" in lines
    assert "| tsid | - | skipped: no wheel here |" in lines
    assert lines[-2].endswith("more than 1e-4: DAQP hierarchical.")
    report["paper_stack"]["cascade"]["agreement"]["daqp_hierarchy"]["agrees"] = True
    assert not any("left out of the goals" in line for line in section_peers(report))


def test_format_markdown_orders_the_sections_and_leaves_out_absent_ones(report):
    md = format_markdown(report)
    heads = [line for line in md.splitlines() if line.startswith("#")]
    assert heads == ["# uvms-wbc bench (quick run)", "## Goals",
                     "## The paper's stack: HWBC and CWBC against the peers", "## Weighted IK: OWBC against Pink",
                     "## Scaling in levels", "## Closed loop", "## Memory", "## Peers"]
    assert md.endswith("\n\n") and not md.endswith("\n\n\n")
    assert "\n\n## Memory\n" in md          # the closed-loop table and the memory section: one blank line apart
