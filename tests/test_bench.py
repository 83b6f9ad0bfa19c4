"""Smoke test of the benchmark report on its smallest path (no timing is asserted)."""

from __future__ import annotations

import numpy as np
import pytest

from uvms_wbc.bench import BenchOptions, format_markdown, peer_availability, run_report
from uvms_wbc.bench.multi_arm import multi_arm_urdf, write_multi_arm_urdf
from uvms_wbc.bench.peers import DaqpHierarchy, QpsolversCascade
from uvms_wbc.bench.scaling import random_bounds, random_stack
from uvms_wbc.bench.timing import fit_power_law, interleaved
from uvms_wbc.model import load_uvms
from uvms_wbc.solvers import HierarchicalSolver, Level


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    opts = BenchOptions(paper_states=3, paper_duration=0.3, paper_rounds=2, level_counts=[2], levels_n=12,
                        arm_counts=[1], scaling_inputs=2, scaling_rounds=2, closed_loop=False, memory=False)
    return run_report(opts, out_dir=tmp_path_factory.mktemp("bench"))


@pytest.mark.slow
def test_report_structure(report):
    for key in ("machine", "peers", "paper_stack", "scaling_levels", "scaling_variables", "goals", "plots"):
        assert key in report
    assert report["machine"]["cores"] >= 1 and report["machine"]["cpu"]
    cas = report["paper_stack"]["cascade"]
    assert {"hwbc", "hwbc_all_qp", "cwbc_insert"} <= set(cas["timing"])
    assert cas["timing"]["hwbc"]["median_us"] > 0.0
    assert "owbc_step" in report["paper_stack"]["ik"]["timing"]
    for g in report["goals"]:
        assert g["met"] in (True, False, None)
        assert g["met"] is not False or g["shortfall"]
    md = format_markdown(report)
    assert "## Goals" in md and "## Peers" in md


@pytest.mark.slow
def test_every_peer_measured_or_skipped_with_a_reason(report):
    measured = set(report["paper_stack"]["cascade"]["timing"]) | set(report["paper_stack"]["ik"]["timing"])
    expected = {"qpsolvers/": "qpsolvers/", "casadi/": "casadi/"}
    for name, a in report["peers"].items():
        if not a["available"]:
            assert a["reason"], f"{name} skipped without a reason"
            continue
        if any(name.startswith(p) for p in expected):
            assert name in measured, f"{name} is available but was not measured"
    if report["peers"]["daqp"]["available"]:
        assert "daqp_hierarchy" in measured
    if report["peers"]["pink"]["available"]:
        assert any(m.startswith("pink/") for m in measured)
    assert not report["peers"]["tsid"]["available"] and report["peers"]["tsid"]["reason"]
    assert not report["peers"]["placo"]["available"] and report["peers"]["placo"]["reason"]


def test_peer_availability_names_a_reason_for_each_missing_one():
    for name, a in peer_availability().items():
        assert isinstance(a["available"], bool)
        assert a["available"] or a["reason"], name


def test_textbook_cascades_agree_with_hwbc():
    rng = np.random.default_rng(3)
    n = 12
    bounds = random_bounds(n)
    stack = random_stack(n, 4, rng)
    ref = HierarchicalSolver(n, bounds).solve(stack).zeta
    z = QpsolversCascade(n, bounds, "daqp").solve(stack)
    zd = DaqpHierarchy(n, bounds).solve(stack)
    # lexicographic optimality fixes every level's residual: the three must agree both ways, level by level
    for lv in stack:
        assert lv.residual_norm(z) == pytest.approx(lv.residual_norm(ref), abs=1e-5)
        assert lv.residual_norm(zd) == pytest.approx(lv.residual_norm(ref), abs=1e-4)
    # the stack is feasible by construction (every level drawn through one point): HWBC meets every level
    assert max(lv.residual_norm(ref) for lv in stack) <= 1e-6
    # a bottom level that the 4 dof left cannot meet: its residual is the same lexicographic optimum for all
    low = Level.equality(rng.standard_normal((n, n)), rng.uniform(-0.5, 0.5, n), "low")
    full = [*stack, low]
    ref = HierarchicalSolver(n, bounds).solve(full).zeta
    r_ref = low.residual_norm(ref)
    assert r_ref > 1e-2
    assert low.residual_norm(QpsolversCascade(n, bounds, "daqp").solve(full)) == pytest.approx(r_ref, rel=1e-4)
    # DAQP's own hierarchy stops ~1 % short of the optimum on such a conflicting level (its tolerances)
    assert low.residual_norm(DaqpHierarchy(n, bounds).solve(full)) == pytest.approx(r_ref, rel=2e-2)


def test_multi_arm_vehicle_loads(tmp_path):
    robot = load_uvms(write_multi_arm_urdf(2, tmp_path / "two_arms.urdf"))
    assert robot.nv == 18
    assert robot.model.existFrame("arm2_E") and robot.model.existFrame("E")
    assert multi_arm_urdf(1).count("<joint ") == load_uvms().urdf_text.count("<joint ")


def test_interleaved_timing_and_fit():
    calls: list[str] = []

    def bad(x):
        raise RuntimeError("boom")

    t = interleaved({"a": lambda x: calls.append("a"), "b": lambda x: calls.append("b"), "bad": bad}, [1, 2], 3)
    assert len(t.samples["a"]) == len(t.samples["b"]) == 3
    assert "bad" in t.failures and "boom" in t.failures["bad"]
    fit = fit_power_law([1, 2, 4, 8], [3.0, 6.0, 12.0, 24.0])
    assert fit["exponent"] == pytest.approx(1.0)


def test_closed_loop_stage_times_per_simulated_ms_add_up_to_the_wall_time():
    from uvms_wbc.bench.closed_loop import stage_split, stage_us_per_ms

    metrics = {"duration": 2.0, "wall_time": 0.5, "timing": {"solver": 0.2, "integration": 0.1, "controller": 0.05}}
    per_ms = stage_us_per_ms(metrics)
    assert per_ms["solver"] == pytest.approx(100.0)          # 0.2 s over 2000 simulated ms
    assert sum(per_ms.values()) == pytest.approx(1e6 * 0.5 / 2000.0)
    assert stage_split(metrics)["other"] == pytest.approx(0.3)
    assert stage_us_per_ms({"duration": 0.0, "wall_time": 1.0}) == {}


@pytest.mark.slow
def test_closed_loop_table_and_goal_show_the_stage_times(report):
    from uvms_wbc.bench.closed_loop import stage_us_per_ms
    from uvms_wbc.bench.report import evaluate_goals

    run = {"scenario": "moving-contact", "controller": "cwbc", "duration": 2.0, "wall_time": 0.25, "complete": True,
           "real_time_factor": 8.0, "peak_rss_mib": 300.0,
           "timing": {"solver": 0.1, "integration": 0.04, "controller": 0.01, "record": 0.05}}
    run["stage_us_per_ms"] = stage_us_per_ms(run)
    with_loop = dict(report, closed_loop={"quick": False, "duration_note": "full", "runs": {"moving-contact": run},
                                          "memory": {"scenario": "moving-contact", "peak_rss_mib": 300.0}})
    md = format_markdown(with_loop)
    assert "| moving-contact | cwbc | 2.0 | 0.2 | 8.0 | - | 50 | 5.0 | 20 | - | 25 | 25 | yes | 300 |" in md
    goal = next(g for g in evaluate_goals(with_loop) if g["goal"].startswith("Sec. 5.2"))
    assert goal["met"] is False and "solver 50 us" in goal["why"]


@pytest.mark.slow
def test_a_less_accurate_daqp_is_timed_all_the_same_and_the_goal_says_so(report):
    """DAQP's hierarchical answer can be worse than ours on a level: the goal still compares the times (leaving
    the faster peer out would flatter us) and names the worse answer; without DAQP the goal is not measured."""
    import copy

    from uvms_wbc.bench.report import evaluate_goals

    cas = report["paper_stack"]["cascade"]
    if "daqp_hierarchy" not in cas["agreement"]:
        pytest.skip("daqp is not installed here")
    worse = copy.deepcopy(report)
    ag = worse["paper_stack"]["cascade"]["agreement"]["daqp_hierarchy"]
    ag.update(agrees=False, worst_level_residual_excess=0.045)
    goal = next(g for g in evaluate_goals(worse) if g["goal"].startswith("HWBC within 2x of DAQP"))
    ratio = cas["ratios_to_hwbc"]["daqp_hierarchy"]["median"]
    assert goal["measured"] == pytest.approx(1.0 / ratio)
    assert goal["met"] is (1.0 / ratio <= 2.0)
    assert "worse than HWBC's on some level by up to 0.045" in goal["detail"]
    del worse["paper_stack"]["cascade"]["agreement"]["daqp_hierarchy"]
    goal = next(g for g in evaluate_goals(worse) if g["goal"].startswith("HWBC within 2x of DAQP"))
    assert goal["measured"] is None and goal["met"] is None
