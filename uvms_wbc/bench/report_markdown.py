"""The benchmark report as Markdown, one function per section (the text ``benchmarks/RESULTS.md`` holds).

Each ``section_*`` function takes the report dict of :func:`uvms_wbc.bench.report.run_report` and returns its
section's lines (an empty list when the report has no such part); :func:`format_markdown` joins them in order.
Times are in microseconds [us] unless a column says otherwise.
"""

from __future__ import annotations

from typing import Any

STAGE_COLUMNS = ("model", "solver", "controller", "integration", "sensor", "record", "other")
"""The closed loop's stages, in the order of the closed-loop table's columns."""

_NAMES = {
    "hwbc": "HWBC (ours)",
    "hwbc_all_qp": "HWBC, every level a QP (ours)",
    "cwbc_insert": "CWBC insertion step (ours)",
    "daqp_hierarchy": "DAQP hierarchical",
    "owbc_step": "OWBC step from q (ours)",
    "owbc_solve": "OWBC solve only (ours)",
}


def _us(x: float | None) -> str:
    """A time [us]: no decimals from 10 up, one below; ``-`` for None or NaN."""
    if x is None or x != x:
        return "-"
    return f"{x:.0f}" if x >= 10 else f"{x:.1f}"


def _x(x: float | None) -> str:
    """A ratio with two decimals; ``-`` for None or NaN."""
    return "-" if x is None or x != x else f"{x:.2f}"


def _name(key: str) -> str:
    """A method's name in the tables, from its key in the report."""
    if key in _NAMES:
        return _NAMES[key]
    if key.startswith("qpsolvers/"):
        return f"cascade via qpsolvers + {key.split('/', 1)[1]}"
    if key.startswith("casadi/"):
        return f"cascade as CasADi fn + {key.split('/', 1)[1]}"
    if key.startswith("pink/"):
        return f"Pink solve_ik + {key.split('/', 1)[1]}"
    return key


def section_header(report: dict[str, Any]) -> list[str]:
    """The title and the run's setting: machine, load average, packages, commit, date and duration [s]."""
    m = report["machine"]
    mode = "quick" if report["options"]["quick"] else "full"
    return [f"# uvms-wbc bench ({mode} run)\n",
            f"Machine: {m['cpu']}, {m['cores']} cores, {m['platform']}; Python {m['python']}. "
            f"Load average {', '.join(f'{x:.1f}' for x in (m.get('load_average_start') or []))} at the start, "
            f"{', '.join(f'{x:.1f}' for x in (m.get('load_average_end') or []))} at the end "
            "(other work shared the machine; every comparison is interleaved round by round).  ",
            "Packages: " + ", ".join(f"{k} {v}" for k, v in m["packages"].items() if v) + ".  ",
            f"Commit {m.get('commit') or '?'}, {report['date']}; the run took {report['total_s']:.0f} s "
            f"(`uvms-wbc bench{' --quick' if mode == 'quick' else ''}`).\n"]


def section_goals(report: dict[str, Any]) -> list[str]:
    """``## Goals``: one table row per goal (met, missed by how much, not measured), then each one's detail."""
    L = ["## Goals\n", "| goal | target | measured | status |", "|---|---|---|---|"]
    for g in report["goals"]:
        status = "not measured" if g["met"] is None else ("met" if g["met"] else f"**missed**: {g['shortfall']}")
        L.append(f"| {g['goal']} | {g['target']} | {_x(g['measured'])} | {status} |")
    L.append("")
    for g in report["goals"]:
        L.append(f"- {g['goal']}: {g['detail']}." + (f" Why: {g['why']}" if g["why"] else ""))
    L.append("")
    return L


def _cascade_row(name: str, st: dict[str, Any], cas: dict[str, Any]) -> str:
    """One method's row of the head-to-head table: time [us], ratio to HWBC, agreement, failures."""
    r = cas["ratios_to_hwbc"].get(name)
    ratio = "1" if name == "hwbc" else (f"{_x(r['median'])} ({_x(r['q25'])}-{_x(r['q75'])})" if r else "-")
    ag = cas["agreement"].get(name)
    agree = "reference" if name == "hwbc" else ("-" if ag is None else
                                               f"{'yes' if ag['agrees'] else '**no**'} "
                                               f"({ag['worst_level_residual_excess']:.1e}; "
                                               f"{ag['max_abs_zeta_diff']:.1e})")
    fails = cas["failures"].get(name, 0)
    return f"| {_name(name)} | {_us(st['median_us'])} | {_us(st['iqr_us'])} | {ratio} | {agree} | {fails} |"


def _binding_split(cas: dict[str, Any]) -> list[str]:
    """The head-to-head times [us] split by whether a row binds at HWBC's answer (none if not measured)."""
    split = cas.get("by_binding")
    if not split:
        return []
    L = ["Split by whether an inequality row or a velocity bound holds at HWBC's answer (within "
         "1e-6), each group timed on its own:\n",
         "| method | rows bind: median [us] | x HWBC | nothing binds: median [us] | x HWBC |",
         "|---|---|---|---|---|"]
    groups = [split["binding"], split["nothing_binds"]]
    for name in cas["timing"]:
        cells = []
        for g in groups:
            if not g.get("inputs"):
                cells += ["-", "-"]
                continue
            r = g["ratios_to_hwbc"].get(name)
            cells += [_us(g["timing"][name]["median_us"]),
                      "1" if name == "hwbc" else (_x(r["median"]) if r else "-")]
        L.append(f"| {_name(name)} | " + " | ".join(cells) + " |")
    info = [f"{g.get('inputs', 0)} inputs" + (f", HWBC {g['hwbc_paths']['qps_per_step_mean']:.2f} QPs per step"
                                              if g.get("inputs") else "") for g in groups]
    L.append(f"\nRows bind: {info[0]}; nothing binds: {info[1]}.\n")
    return L


def section_paper_stack(report: dict[str, Any]) -> list[str]:
    """The paper's stack: HWBC and CWBC against the cascade peers, per call [us], then split by binding rows."""
    ps = report["paper_stack"]
    inp = ps["inputs"]
    cas = ps["cascade"]
    L = ["## The paper's stack: HWBC and CWBC against the peers\n",
         f"Inputs: {inp['states']} states of the `{inp['scenario']}` closed loop (CWBC) between t = "
         f"{inp['t_first']:.2f} and {inp['t_last']:.2f} s (L_f inserted at {inp['insert_time']:.2f} s); stack "
         f"S2 = {', '.join(inp['stack_s2'])} ({inp['rows_s2']} rows, n = {inp['n']}) under the velocity bounds. "
         f"{ps['rounds']} interleaved rounds; per call, median and IQR of the per-round means; ratio = median "
         "(IQR) of the per-round ratios to HWBC. HWBC needed a QP on "
         f"{cas['hwbc_paths']['steps_with_a_qp']} of {cas['hwbc_paths']['steps']} steps "
         f"(mean {cas['hwbc_paths']['qps_per_step_mean']:.2f} QPs per step).\n",
         "| method | median [us] | IQR [us] | x HWBC's time | same answer (worst level residual excess; "
         "max abs zeta diff) | failures |",
         "|---|---|---|---|---|---|"]
    L += [_cascade_row(name, st, cas) for name, st in cas["timing"].items()]
    L.append("")
    return L + _binding_split(cas)


def section_weighted_ik(report: dict[str, Any]) -> list[str]:
    """Weighted IK: OWBC against Pink, per step [us], with OWBC's QP statuses and iterations."""
    ik = report["paper_stack"]["ik"]
    L = ["## Weighted IK: OWBC against Pink\n",
         "From the state: observation, task levels and one weighted QP (ours) vs `pink.solve_ik` with "
         "equivalent frame tasks (E's orientation, the tool tip's position for the three image moments, the "
         "vehicle's roll and pitch) and the same velocity bounds. Pink has no inequality task, so its QP has "
         "no counterpart of L_c's 8 rows.\n"]
    oq = ik.get("owbc_qp")
    if oq:
        L.append(f"OWBC's weighted QP (ProxSuite) on these inputs: statuses {oq['statuses']}, "
                 f"{oq['iterations_mean']:.0f} iterations and {oq['qps_per_step_mean']:.1f} QP runs per step "
                 "(a run stopped by max_iter is retried).\n")
    L += ["| method | median [us] | IQR [us] | x OWBC step's time | failures |", "|---|---|---|---|---|"]
    for name, st in ik["timing"].items():
        r = ik["ratios_to_owbc_step"].get(name)
        ratio = "1" if name == "owbc_step" else (f"{_x(r['median'])} ({_x(r['q25'])}-{_x(r['q75'])})" if r else "-")
        L.append(f"| {_name(name)} | {_us(st['median_us'])} | {_us(st['iqr_us'])} | {ratio} | "
                 f"{ik['failures'].get(name, 0)} |")
    L.append("")
    return L


def _scaling_points(sc: dict[str, Any], title: str) -> list[str]:
    """The scaling table: per point, each method's median per step [us] and its ratio to HWBC's."""
    names = list(sc["fits"])
    head = "| levels |" if title == "levels" else "| arms | n | rows |"
    L = [head + "".join(f" {_name(nm)} |" for nm in names), "|---" * (head.count("|") - 1 + len(names)) + "|"]
    for p in sc["points"]:
        hwm = p["timing"].get("hwbc", {}).get("median_us")
        cells = []
        for nm in names:
            med = p["timing"].get(nm, {}).get("median_us")
            rel = "" if nm == "hwbc" or not hwm or med is None else f" ({med / hwm:.2f})"
            cells.append(f" {_us(med)}{rel} |")
        lead = f"| {p['levels']} |" if title == "levels" else f"| {p['arms']} | {p['variables']} | {p['rows']} |"
        L.append(lead + "".join(cells))
    L.append("")
    return L


def _scaling_fits(sc: dict[str, Any]) -> list[str]:
    """The fits of cost against size, the failures, and HWBC's QPs and iterations per point."""
    L = ["| method | fitted exponent | R^2 | affine fit: fixed [us] + per unit [us] |", "|---|---|---|---|"]
    for nm, f in sc["fits"].items():
        L.append(f"| {_name(nm)} | {_x(f['exponent'])} | {f['r2']:.3f} | {_us(f['intercept_us'])} + "
                 f"{_x(f['slope_us'])} |")
    fails = {nm: why for p in sc["points"] for nm, why in p["failures"].items()}
    if fails:
        L.append("\nFailures: " + "; ".join(f"{_name(k)}: {v}" for k, v in fails.items()))
    hp = [p.get("hwbc_paths") for p in sc["points"]]
    if all(hp):
        L.append("\nHWBC's path per point (mean QPs per step, mean ProxSuite iterations per step, stacks on which "
                 "it raised): " + "; ".join(
                     f"{p.get('levels', p.get('variables'))}: {h['qps_per_step_mean']:.1f}, "
                     f"{h['iterations_per_step_mean']:.0f}, {h['errors']}" for p, h in zip(sc["points"], hp,
                                                                                         strict=True)) + ".")
    return L


def section_scaling(report: dict[str, Any], title: str) -> list[str]:
    """``## Scaling in levels`` or ``... in variables`` (``title``): the points, the fits, the plot's link."""
    sc = report.get(f"scaling_{title}")
    if not sc:
        return []
    L = [f"## Scaling in {title}\n"]
    if title == "levels":
        L.append(f"Random feasible stacks, n = {sc['n']}, {sc['rows_per_level']} rows per level (inequality and "
                 f"equality levels alternating), bounds |zeta_i| <= 1; {sc['inputs']} stacks, {sc['rounds']} "
                 "rounds. Median per step [us] (x HWBC's time).\n")
    else:
        L.append(f"The paper's vehicle with 1 to 7 arms, five levels shaped like the paper's (tool speed limit, "
                 f"E orientation, E position, roll/pitch, vehicle hold); {sc['inputs']} postures, "
                 f"{sc['rounds']} rounds. Median per step [us] (x HWBC's time).\n")
    return [*L, *_scaling_points(sc, title), *_scaling_fits(sc), f"\n![cost against {title}](scaling_{title}.png)\n"]


def section_closed_loop(report: dict[str, Any]) -> list[str]:
    """``## Closed loop``: per scenario, the real-time factor, the wall time [us] per simulated ms by stage,
    and the peak RSS [MiB]."""
    cl = report.get("closed_loop")
    if not cl:
        return []
    L = ["## Closed loop\n",
         f"Each paper scenario once ({cl['duration_note']}), its default controller, writing its run file, "
         "in a child process. Wall time per simulated millisecond by stage [us] (`solver` includes building "
         "the task levels; `controller` (with the allocation), `integration` (plant dynamics, contact, step) "
         "and `sensor` are the compiled 1 kHz loop; `record`: the rows and the bounds check).\n",
         "| scenario | controller | simulated [s] | wall [s] | x real time | " + " | ".join(STAGE_COLUMNS)
         + " | complete | peak RSS [MiB] |",
         "|---|---|---|---|---|" + "---|" * len(STAGE_COLUMNS) + "---|---|"]
    for name, r in cl["runs"].items():
        if "wall_time" not in r:
            L.append(f"| {name} | - | - | - | - | " + "| " * len(STAGE_COLUMNS) + f"error: {r.get('error', '?')} | "
                     f"{_x(r.get('peak_rss_mib'))} |")
            continue
        s = r.get("stage_us_per_ms", {})
        cells = [_us(s.get(k)) for k in STAGE_COLUMNS]
        L.append(f"| {name} | {r.get('controller')} | {r.get('duration', 0):.1f} | {r['wall_time']:.1f} | "
                 f"{r.get('real_time_factor', 0):.1f} | " + " | ".join(cells) +
                 f" | {'yes' if r.get('complete') else 'no: ' + str(r.get('stop_reason'))} | "
                 f"{r.get('peak_rss_mib', 0):.0f} |")
    L.append("")
    return L


def section_memory(report: dict[str, Any]) -> list[str]:
    """``## Memory``: the peak resident memory [MiB] of the Sec. 5.2 run and of its set-up alone."""
    cl = report.get("closed_loop")
    if not cl:
        return []
    mem = cl["memory"]
    return ["## Memory\n",
            f"Peak resident memory of the Sec. 5.2 run ({mem['scenario']}, {mem.get('simulated_s') or 0:.0f} s "
            "simulated; VmHWM of the child, polled by the parent from /proc and reported by the child at exit): "
            f"**{_x(mem.get('peak_rss_mib'))} MiB**; the same "
            f"child stopped after building the simulation (imports, models, scene): "
            f"{_x(mem.get('setup_only_peak_rss_mib'))} MiB.\n"]


def section_sweep(report: dict[str, Any]) -> list[str]:
    """``## Sweep throughput`` (:func:`uvms_wbc.bench.sweep_throughput.format_section`), as one entry."""
    if not report.get("sweep"):
        return []
    from uvms_wbc.bench.sweep_throughput import format_section

    return [format_section(report["sweep"])]


def section_peers(report: dict[str, Any]) -> list[str]:
    """``## Peers``: each peer measured or skipped (with why), and the measured ones whose answer differs."""
    L = ["## Peers\n", "| peer | version | status |", "|---|---|---|"]
    for name, a in report["peers"].items():
        status = "measured" if a["available"] else "skipped: " + a["reason"]
        L.append(f"| {name} | {a.get('version') or '-'} | {status} |")
    agreement = report["paper_stack"]["cascade"]["agreement"]
    disagree = [nm for nm, ag in agreement.items() if not ag["agrees"]]
    if disagree:
        L.append("\nMeasured but left out of the goals because their answer differs from HWBC's on some level by "
                 f"more than 1e-4: {', '.join(_name(d) for d in disagree)}.")
    L.append("")
    return L


def section_user_runs(report: dict[str, Any]) -> list[str]:
    """``## A user's commands`` (:func:`uvms_wbc.bench.user_runs.format_section`), as one entry."""
    if not report.get("user_runs"):
        return []
    from uvms_wbc.bench.user_runs import format_section

    return [format_section(report["user_runs"])]


def format_markdown(report: dict[str, Any]) -> str:
    """The report as Markdown: goals, head to head, scaling, closed loop, memory, sweep, peers."""
    sections = [section_header(report), section_goals(report), section_paper_stack(report),
                section_weighted_ik(report), section_scaling(report, "levels"), section_scaling(report, "variables"),
                section_closed_loop(report), section_memory(report), section_sweep(report), section_user_runs(report),
                section_peers(report)]
    return "\n".join(line for lines in sections for line in lines) + "\n"
