"""The benchmark report: every part run in one process (the closed loop in children), goals, JSON and Markdown.

:func:`run_report` measures (paper stack head to head, scaling in levels and variables, closed loop,
memory), :func:`evaluate_goals` turns the measurements into the project's performance goals (met, or missed by how much,
with why), :func:`format_markdown` (from :mod:`.report_markdown`, one function per section) writes the text
that ``benchmarks/RESULTS.md`` holds.
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from uvms_wbc.bench.report_markdown import STAGE_COLUMNS as STAGE_COLUMNS  # re-exported, one of this module's names
from uvms_wbc.bench.report_markdown import _x, format_markdown

QUICK_SCENARIO_S = 3.0
"""Simulated seconds of each scenario in a quick run."""
LINEAR_EXPONENT_MAX = 1.2
"""Largest fitted exponent of cost against levels that still counts as linear."""


@dataclass
class BenchOptions:
    """What to measure and how much; :meth:`quick` and :meth:`full` are the two presets of the CLI."""

    quick: bool = False
    paper_states: int = 24
    paper_duration: float = 6.0
    paper_rounds: int = 60
    level_counts: list[int] = field(default_factory=lambda: [1, 2, 3, 4, 5, 6, 8, 10, 12, 14, 16, 18, 20])
    levels_n: int = 24
    arm_counts: list[int] = field(default_factory=lambda: [1, 2, 3, 4, 5, 6, 7])
    scaling_inputs: int = 10
    scaling_rounds: int = 30
    closed_loop: bool = True
    memory: bool = True
    sweep: bool = True                   # the sweep's throughput (with the closed loop only)
    user_runs: bool = True               # whole commands with outputs, start-up (with the closed loop only)
    plots: bool = True
    budget_s: float | None = None

    @classmethod
    def full(cls) -> BenchOptions:
        """The options of a full run (every case, every round)."""
        return cls()

    @classmethod
    def quick_preset(cls) -> BenchOptions:
        """The options of ``--quick``: fewer states, rounds and sizes (about 20 s)."""
        return cls(quick=True, paper_states=12, paper_rounds=12, level_counts=[1, 2, 5, 10, 20],
                   arm_counts=[1, 2, 3, 5, 7], scaling_inputs=4, scaling_rounds=6)


_PACKAGES = ("uvms_wbc", "numpy", "scipy", "pin", "proxsuite", "qpsolvers", "daqp", "quadprog", "clarabel",
             "casadi", "pin-pink", "matplotlib")


def machine_info() -> dict[str, Any]:
    """CPU model, cores, OS, Python and package versions, the repository's commit."""
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {}
    for p in _PACKAGES:
        try:
            versions[p] = importlib.metadata.version(p)
        except importlib.metadata.PackageNotFoundError:
            versions[p] = None
    commit = None
    try:
        here = Path(__file__).resolve().parent
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True, text=True,
                                timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "packages": versions, "commit": commit,
            "load_average_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}


def run_report(options: BenchOptions, out_dir: str | Path | None = None, log: Any = None) -> dict[str, Any]:
    """Measure everything ``options`` asks for; write the scaling PNGs to ``out_dir``; return the report."""
    from uvms_wbc.bench.inputs import paper_inputs
    from uvms_wbc.bench.paper_stack import run_paper_stack
    from uvms_wbc.bench.peers import peer_availability
    from uvms_wbc.bench.scaling import cascade_methods, levels_scaling, variables_scaling

    def say(msg: str) -> None:
        if log is not None:
            print(msg, file=log, flush=True)

    t_start = time.perf_counter()
    report: dict[str, Any] = {"options": asdict(options), "machine": machine_info(),
                              "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "parts_s": {}}
    avail = peer_availability()
    report["peers"] = avail

    t0 = time.perf_counter()
    say(f"paper stack: {options.paper_states} states of a {options.paper_duration:g} s closed loop ...")
    pi = paper_inputs(options.paper_states, options.paper_duration)
    report["paper_stack"] = run_paper_stack(pi, avail, options.paper_rounds, options.budget_s)
    report["parts_s"]["paper_stack"] = time.perf_counter() - t0

    factories = cascade_methods(avail)
    t0 = time.perf_counter()
    say(f"scaling in levels {options.level_counts} ...")
    report["scaling_levels"] = levels_scaling(options.level_counts, n=options.levels_n,
                                              inputs=options.scaling_inputs, rounds=options.scaling_rounds,
                                              factories=factories)
    report["parts_s"]["scaling_levels"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    say(f"scaling in variables, arms {options.arm_counts} ...")
    report["scaling_variables"] = variables_scaling(options.arm_counts, inputs=options.scaling_inputs,
                                                    rounds=options.scaling_rounds, factories=factories)
    report["parts_s"]["scaling_variables"] = time.perf_counter() - t0

    if options.closed_loop or options.memory:
        from uvms_wbc.bench.closed_loop import run_closed_loop

        t0 = time.perf_counter()
        say("closed loop: each paper scenario once, in a child process ...")
        report["closed_loop"] = run_closed_loop(options.quick, QUICK_SCENARIO_S)
        report["parts_s"]["closed_loop"] = time.perf_counter() - t0
    if options.closed_loop and options.sweep:
        from uvms_wbc.bench.sweep_throughput import run_sweep_throughput

        t0 = time.perf_counter()
        say("sweep throughput: a local dask cluster of 1, then 2 workers ...")
        report["sweep"] = run_sweep_throughput(options.quick)
        report["parts_s"]["sweep"] = time.perf_counter() - t0
    if options.closed_loop and options.user_runs:
        from uvms_wbc.bench.user_runs import run_user_runs

        t0 = time.perf_counter()
        say("a user's commands: two moving-contact runs with outputs, the default run, start-up ...")
        report["user_runs"] = run_user_runs(options.quick)
        report["parts_s"]["user_runs"] = time.perf_counter() - t0
    if options.plots and out_dir is not None:
        from uvms_wbc.bench.plots import plot_scaling

        out = Path(out_dir)
        report["plots"] = [str(plot_scaling(report["scaling_levels"], out / "scaling_levels.png")),
                           str(plot_scaling(report["scaling_variables"], out / "scaling_variables.png"))]
        if report.get("sweep", {}).get("command"):
            from uvms_wbc.bench.sweep_timeline import plot_timeline

            report["plots"].append(str(plot_timeline(report["sweep"]["command"], out / "sweep_timeline.png")))
    report["machine"]["load_average_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    report["goals"] = evaluate_goals(report)
    report["total_s"] = time.perf_counter() - t_start
    return report


# ---------------------------------------------------------------------- goals
def _best(cascade: dict[str, Any], prefix: str) -> tuple[str | None, dict[str, float] | None]:
    """The fastest agreeing peer of a family (by its paired ratio to HWBC)."""
    best = None
    for name, r in cascade["ratios_to_hwbc"].items():
        if not name.startswith(prefix) or not cascade["agreement"].get(name, {}).get("agrees"):
            continue
        if r["samples"] and (best is None or r["median"] < best[1]["median"]):
            best = (name, r)
    return best if best is not None else (None, None)


def _goal(name: str, target: str, measured: float | None, met: bool | None, shortfall: str, detail: str,
          why: str = "") -> dict[str, Any]:
    return {"goal": name, "target": target, "measured": measured, "met": met,
            "shortfall": "" if met else shortfall, "detail": detail, "why": "" if met else why}


def evaluate_goals(report: dict[str, Any]) -> list[dict[str, Any]]:
    """The project's performance goals as ratios, each met or missed by how much (and why, where missed)."""
    goals = []
    cas = report["paper_stack"]["cascade"]
    paths = cas["hwbc_paths"]
    t = cas["timing"]
    hw = t["hwbc"]["median_us"]
    cf_share = 1.0 - paths["steps_with_a_qp"] / max(1, paths["steps"])
    lv = report.get("scaling_levels", {})
    per_level = {}
    for name, fit in lv.get("fits", {}).items():
        per_level[name] = fit.get("slope_us")

    for family, factor, label in (("casadi/", 10.0, "CasADi"), ("qpsolvers/", 3.0, "the qpsolvers path")):
        peer, r = _best(cas, family)
        if r is None:
            goals.append(_goal(f"HWBC >= {factor:g}x faster than {label}", f">= {factor:g}x", None, None,
                               "not measured", f"no agreeing {family[:-1]} peer ran here (see peers)"))
            continue
        ratio = r["median"]
        met = ratio >= factor
        nq = len(report["paper_stack"]["inputs"]["stack_s2"]) + 1
        why = (f"{peer} solves {nq} QPs per step ({t[peer]['median_us'] / nq:.0f} us each, in compiled code), "
               f"while HWBC certified {100 * cf_share:.0f} % of the steps in closed form (no QP) and still "
               f"spends {hw:.0f} us: the compiled cascade's per-level work (a full LAPACK SVD of a few us per "
               "equality level, the certificates, the held-row passes where rows bind) plus the Python wrapper "
               "(stack check, diagnostics), and the steps that still need a QP.")
        goals.append(_goal(f"HWBC >= {factor:g}x faster than {label}", f">= {factor:g}x", ratio, met,
                           f"{ratio:.2f}x instead of {factor:g}x ({factor / ratio:.2f}x short)",
                           f"vs {peer} (fastest agreeing {label}): {t[peer]['median_us']:.0f} us vs HWBC {hw:.0f} us, "
                           f"paired ratio IQR {r['q25']:.2f}-{r['q75']:.2f}", why))
    if "daqp_hierarchy" in cas["ratios_to_hwbc"] and "daqp_hierarchy" in cas["agreement"]:
        r = cas["ratios_to_hwbc"]["daqp_hierarchy"]
        slow = 1.0 / r["median"] if r["median"] > 0 else float("inf")  # HWBC / DAQP
        met = slow <= 2.0
        d_lvl = per_level.get("daqp_hierarchy")
        h_lvl = per_level.get("hwbc")
        why = ("DAQP runs the whole hierarchy in one C call (one active-set factorisation updated level to level); "
               "HWBC's compiled cascade takes an SVD per equality level and checks each level's certificate, and "
               "its Python wrapper checks the stack and builds the diagnostics")
        if d_lvl is not None and h_lvl is not None:
            why += f": per added level {h_lvl:.0f} us for HWBC vs {d_lvl:.1f} us for DAQP on the random stacks."
        detail = f"DAQP {t['daqp_hierarchy']['median_us']:.0f} us vs HWBC {hw:.0f} us"
        ag = cas["agreement"]["daqp_hierarchy"]
        if not ag["agrees"]:
            # timed all the same: a worse answer is no reason to leave out the faster peer
            detail += (f"; DAQP's answer is worse than HWBC's on some level by up to "
                       f"{ag['worst_level_residual_excess']:.2g} (level residual, see agreement)")
        goals.append(_goal("HWBC within 2x of DAQP's hierarchical solver", "HWBC / DAQP <= 2", slow, met,
                           f"{slow:.2f}x DAQP's time instead of <= 2x ({slow / 2.0:.2f}x over)", detail, why))
    else:
        goals.append(_goal("HWBC within 2x of DAQP's hierarchical solver", "HWBC / DAQP <= 2", None, None,
                           "not measured", "DAQP did not run here (see peers)"))
    r = cas["ratios_to_hwbc"].get("cwbc_insert")
    if r and r["samples"]:
        met = r["median"] <= 2.5
        goals.append(_goal("CWBC transition step <= 2.5x an HWBC step", "<= 2.5x", r["median"], met,
                           f"{r['median']:.2f}x instead of <= 2.5x ({r['median'] / 2.5:.2f}x over)",
                           f"insertion of {report['paper_stack']['inputs']['stack_s2'][1]} into S1: "
                           f"{t['cwbc_insert']['median_us']:.0f} us vs HWBC on S2 {hw:.0f} us",
                           "an insertion step solves the old stack and the new one (sharing the prefix above "
                           "the inserted level), so about two cascades."))
    cl = report.get("closed_loop")
    if cl:
        run = cl["runs"].get("moving-contact", {})
        rtf = run.get("real_time_factor")
        if rtf is not None:
            per_ms = run.get("stage_us_per_ms", {})
            top = sorted(per_ms.items(), key=lambda kv: -kv[1])
            why = ("wall time per simulated ms by stage: " + ", ".join(f"{k} {v:.0f} us" for k, v in top)
                   + " (controller, integration and sensor are the compiled 1 kHz loop; model, solver and record "
                   "the 100 Hz Python side). 20x real time leaves 50 us per simulated ms for everything.")
            note = " (quick run: " + cl["duration_note"] + ")" if cl.get("quick") else ""
            goals.append(_goal("Sec. 5.2 run >= 20x faster than real time", ">= 20x", rtf, rtf >= 20.0,
                               f"{rtf:.1f}x instead of 20x ({20.0 / rtf:.2f}x short)",
                               f"moving-contact, {run.get('controller')}, {run.get('duration', 0):.0f} s simulated "
                               f"in {run.get('wall_time', 0):.1f} s{note}", why))
    if report.get("user_runs"):
        from uvms_wbc.bench.user_runs import goals as user_goals

        for g in user_goals(report["user_runs"]):
            goals.append(_goal(g["goal"], g["target"], g["measured"], g["met"],
                               "not measured" if g["measured"] is None else
                               f"{g['measured']:.1f}x instead of {g['target']}", g["detail"],
                               "see the section 'A user's commands': the fixed cost per run (start-up, set-up, "
                               "outputs' constant part) and the outputs' share of each run"))
    fit = lv.get("fits", {}).get("hwbc")
    if fit:
        b = fit["exponent"]
        goals.append(_goal("HWBC cost linear in levels", f"fitted exponent <= {LINEAR_EXPONENT_MAX}", b,
                           b <= LINEAR_EXPONENT_MAX, f"exponent {b:.2f} (> {LINEAR_EXPONENT_MAX})",
                           f"t = a L^b over L = {lv['points'][0]['levels']}..{lv['points'][-1]['levels']}, "
                           f"R^2 {fit['r2']:.3f}; affine fit {fit['intercept_us']:.0f} us + {fit['slope_us']:.0f} us "
                           "per level",
                           "each level's QP carries every inequality row of the levels above, so a level deep in "
                           "the stack costs more than one near the top (see HWBC's QP and iteration counts per point "
                           "under the levels table)."))
    return goals


def write_outputs(report: dict[str, Any], json_path: str | Path | None, md_path: str | Path | None) -> None:
    """Write the JSON (strict: a missing value is null with its reason beside it) and the Markdown (parents
    created)."""
    from uvms_wbc import strict_json

    if json_path is not None:
        p = Path(json_path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(strict_json.dumps(report, indent=1, default=str))
    if md_path is not None:
        p = Path(md_path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(format_markdown(report))


def print_summary(report: dict[str, Any], file: Any = sys.stdout) -> None:
    """The goals, one line each."""
    for g in report["goals"]:
        status = "not measured" if g["met"] is None else ("met" if g["met"] else "MISSED: " + g["shortfall"])
        print(f"{g['goal']}: {_x(g['measured'])} ({status})", file=file)
    print(f"total {report['total_s']:.0f} s", file=file)
