"""The paper's experiments, and any scenario's, as runs and comparisons: one run folder per controller (or gain
case) and a table: the paper's Table-3-like table of the contact-force metrics where its force task runs,
and for every stack the tasks' errors, the levels' residuals, the command jumps at the events and the vehicle's
attitude and thrusters.

Figures are not this module's: a caller passes ``figures(run_dir)`` (drawn after each run, also one that
stopped early) and ``comparison_figure({label: run_dir}, out_dir)`` (after a comparison, its figures into the
comparison's folder); the command line passes :mod:`uvms_wbc.viz`'s. So ``sim`` never imports ``viz``, which
reads the run files ``sim`` writes.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from uvms_wbc import strict_json
from uvms_wbc.sim.scenario import Scenario
from uvms_wbc.sim.simulator import RunResult, Simulation, SimulationError

TABLE_COLUMNS = ("RMSE (N)", "ST (s)", "OS (N)")


RunFigures = Callable[[Path], object]
ComparisonFigure = Callable[[dict[str, Path], Path], object]


def run_one(scenario: Scenario, controller: str, out_dir: Path | None, *, seed: int | None = None,
            duration: float | None = None, progress: bool = False,
            figures: RunFigures | None = None) -> RunResult:
    """Run, then ``figures(out_dir)`` (plots, replay) next to the run file, also when the run stops early."""
    sim = Simulation(scenario, controller=controller, seed=seed, duration=duration)
    try:
        result = sim.run(out_dir, progress=progress)
    except SimulationError as exc:
        if out_dir is not None and figures is not None:   # the figures of what was recorded, if they can be
            try:                                          # made: the run's own failure is what is reported
                figures(out_dir)
            except Exception as extra:
                exc.add_note(f"(no figures or replay either: {extra})")
        raise
    if out_dir is not None and figures is not None:
        figures(out_dir)
    return result


def cases(scenario: Scenario, controllers: tuple[str, ...] | None = None) -> dict[str, tuple[Scenario, str]]:
    """The runs a comparison makes, by label: one per controller, or one per force-gain factor for a gain
    study (``case1`` = lambda_f, ``case2`` = lambda_f / 5, ...)."""
    if scenario.study is not None:
        return {f"case{i + 1}": (scenario.with_gain(scenario.study.task, f), scenario.controller)
                for i, f in enumerate(scenario.study.gain_factors)}
    return {c: (scenario, c) for c in (controllers or scenario.compare)}


def compare(scenario: Scenario, out_dir: Path, *, controllers: tuple[str, ...] | None = None,
            seed: int | None = None, duration: float | None = None, progress: bool = False,
            figures: RunFigures | None = None, comparison_figure: ComparisonFigure | None = None) -> dict:
    """Run every case into ``out_dir/<label>/`` and write ``table.json`` and ``table.md`` (and, with
    ``comparison_figure``, the comparison's figures into ``out_dir``). A ``figures`` writer with a ``finish()``
    (deferred outputs, :class:`uvms_wbc.viz.outputs.RunOutputs`) may still be drawing one run's figures while
    the next run is simulated; it is finished before this returns, also when a run raises."""
    out_dir = Path(out_dir)
    rows: dict[str, dict] = {}
    failures: dict[str, str] = {}
    try:
        for label, (sc, controller) in cases(scenario, controllers).items():
            try:
                result = run_one(sc, controller, out_dir / label, seed=seed, duration=duration, progress=progress,
                                 figures=figures)
                rows[label] = _row(label, controller, sc, result.metrics)
            except SimulationError as exc:
                failures[label] = str(exc)
                metrics_path = out_dir / label / "metrics.json"
                metrics = strict_json.loads(metrics_path.read_text()) if metrics_path.is_file() else {}
                rows[label] = _row(label, controller, sc, metrics)
        table = {"scenario": scenario.name, "rows": rows, "failures": failures}
        (out_dir / "table.json").write_text(strict_json.dumps(table, indent=2))
        (out_dir / "table.md").write_text(format_table(table))
        if comparison_figure is not None and rows:
            comparison_figure({label: out_dir / label for label in rows}, out_dir)
    finally:
        finish = getattr(figures, "finish", None)     # figures still being drawn (deferred outputs): wait for them
        if finish is not None:
            finish()
    return table


def _row(label: str, controller: str, sc: Scenario, m: dict) -> dict:
    f = m.get("force", {})
    row = {"label": label, "controller": controller, "lambda_f": sc.gains.get("L_f"),
           "rmse": f.get("rmse"), "settling_time": f.get("settling_time"), "overshoot": f.get("overshoot"),
           "transition_overshoot": f.get("transition_overshoot"),
           "transition_peak_rate": f.get("transition_peak_rate"),
           "settling_time_smoothed": f.get("settling_time_smoothed"),
           "rise_time": f.get("rise_time"), "settled_at": f.get("settled_at"),
           "t_insert": f.get("t_insert"), "force_mean_last_2s": m.get("force_mean_last_2s"),
           "complete": m.get("complete", False), "real_time_factor": m.get("real_time_factor"),
           "task_error_final": m.get("task_error_final", {}), "task_rmse": m.get("task_rmse", {}),
           "roll_pitch_range_deg": m.get("roll_pitch_range_deg"),
           "tasks": m.get("tasks", {}), "levels": m.get("levels", {}),
           "events": [{k: e[k] for k in ("t", "what", "max_command_jump") if k in e} for e in m.get("events", ())],
           "vehicle": m.get("vehicle"), "thrusters": m.get("thrusters")}
    if "contact_change" in m:
        row["contact_recovery_time"] = m["contact_change"].get("recovery_time")
        row["contact_recovery_time_smoothed"] = m["contact_change"].get("recovery_time_smoothed")
    return row


NEVER = "never"
"""The mark of a time that never came in the run (never settled, never rose to 90 %): tables, summary line, README."""


def format_number(x, digits=2) -> str:
    """A table cell: ``-`` for a missing or NaN value, else ``digits`` decimals."""
    return "-" if x is None or x != x else f"{x:.{digits}f}"


def format_time(x, digits=2) -> str:
    """A settling or rise time: :data:`NEVER` for NaN (it never happened in the run), ``-`` if missing."""
    return "-" if x is None else NEVER if x != x else f"{x:.{digits}f}"


def format_table(table: dict) -> str:
    """The comparison as Markdown: the paper's Table 3 columns (plus a few) when the runs press on a wall
    (:func:`format_force_table`), then every stack's tables (:func:`format_task_table`)."""
    if not any(r.get("rmse") is not None for r in table["rows"].values()):
        return format_task_table(table)
    return format_force_table(table) + "\n" + format_task_table(table, failures=False)


def format_force_table(table: dict) -> str:
    """The paper's Table 3 columns (plus a few) of a comparison whose runs press on a wall."""
    lines = [f"Contact force from the insertion of L_f, scenario `{table['scenario']}` (metrics on the true force, "
             "up to a contact change if there is one)", "",
             "| run | controller | lambda_f | RMSE (N) | ST (s) | ST, 1 s mean (s) | OS (N) | OS, first 5 s (N) "
             "| peak df/dt, first 5 s (N/s) | L_f in at (s) | rise to 90 % (s) | settled at (s) "
             "| mean f, last 2 s (N) | back in 5 % after contact change: strict / 1 s mean (s) | complete |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, r in table["rows"].items():
        num, when = format_number, format_time
        cells = [label, r["controller"], num(r["lambda_f"], 4), num(r["rmse"]), when(r["settling_time"]),
                 when(r.get("settling_time_smoothed")), num(r["overshoot"]), num(r.get("transition_overshoot")),
                 num(r.get("transition_peak_rate"), 1), num(r.get("t_insert")), when(r.get("rise_time")),
                 when(r.get("settled_at")), num(r["force_mean_last_2s"]),
                 f"{when(r.get('contact_recovery_time'))} / {when(r.get('contact_recovery_time_smoothed'))}",
                 "yes" if r["complete"] else "no"]
        lines.append("| " + " | ".join(cells) + " |")
    for label, why in table.get("failures", {}).items():
        lines.append(f"\n{label} stopped early: {why}")
    return "\n".join(lines) + "\n"


def _unit(unit: str | None) -> str:
    return f" [{unit}]" if unit else ""


def format_task_table(table: dict, failures: bool = True) -> str:
    """Every stack's tables: each task's error (at the end, RMS over the rows it is in the stack, settling
    time into its band from its last entry; in the task's unit: m, rad, ...), each level's largest residual
    while solved strictly, each event's largest command jump, and per run the range of the vehicle's roll and
    pitch [deg] and how often a thruster is at its limit."""
    rows = table["rows"]
    num, when = format_number, format_time
    names = list(dict.fromkeys(n for r in rows.values() for n in (r.get("tasks") or r.get("task_error_final", {}))))
    lines = [f"Task errors, scenario `{table['scenario']}` (norm of e = x* - x in the task's unit; RMS over the rows "
             "the task is in the stack; ST: from its last entry into the stack until the error stays within the "
             "band, held 1 s)", "",
             "| task | run | controller | error at the end | RMS in the stack | ST (s) | band "
             "| in the stack from (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for name in names:
        for label, r in rows.items():
            t = (r.get("tasks") or {}).get(name)
            if t is None:          # a row of an older table: the error at the end alone
                final = r.get("task_error_final", {}).get(name)
                cells = [name, label, r["controller"], num(final, 4), "-", "-", "-", "-"]
            else:
                cells = [f"{name}{_unit(t.get('unit'))}", label, r["controller"], num(t.get("final_error"), 4),
                         num(t.get("rms_error"), 4), when(t.get("settling_time")), num(t.get("tolerance"), 4),
                         num(t.get("entered_at"))]
            lines.append("| " + " | ".join(cells) + " |")
    levels = list(dict.fromkeys(n for r in rows.values() for n in (r.get("levels") or {})))
    if levels:
        lines += ["", "Largest residual of each level while the stack solves it strictly (not while it blends), in "
                  "the level's units", "", "| level | " + " | ".join(rows) + " |", "|---|" + "---|" * len(rows)]
        for name in levels:
            cells = [_sci((r.get("levels") or {}).get(name, {}).get("max_residual")) for r in rows.values()]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    events = max((len(r.get("events") or ()) for r in rows.values()), default=0)
    if events:
        lines += ["", "Largest step of the commanded velocity zeta* between consecutive control steps (inf-norm, "
                  "m/s or rad/s), from each event to the end of its transition + 0.1 s", "",
                  "| event | " + " | ".join(rows) + " |", "|---|" + "---|" * len(rows)]
        for i in range(events):
            cells, what = [], ""
            for r in rows.values():
                e = (r.get("events") or [])[i] if i < len(r.get("events") or []) else None
                what = what or (e or {}).get("what", "")
                cells.append("-" if e is None else f"{_sci(e.get('max_command_jump'))} at {num(e.get('t'))} s")
            lines.append(f"| {what} | " + " | ".join(cells) + " |")
    lines += ["", "| run | controller | roll range (deg) | pitch range (deg) | thruster at a limit (% of rows) "
              "| complete |", "|---|---|---|---|---|---|"]
    for label, r in rows.items():
        rp = r.get("roll_pitch_range_deg") or {}
        span = [f"{num(rp[a][0])} to {num(rp[a][1])}" if a in rp else "-" for a in ("roll", "pitch")]
        sat = (r.get("thrusters") or {}).get("saturated_fraction")
        lines.append("| " + " | ".join([label, r["controller"], *span, num(None if sat is None else 100 * sat, 1),
                                        "yes" if r["complete"] else "no"]) + " |")
    for label, why in table.get("failures", {}).items() if failures else ():
        lines.append(f"\n{label} stopped early: {why}")
    return "\n".join(lines) + "\n"


def _sci(x) -> str:
    """A residual or a jump: ``-`` when missing or NaN, else three significant digits."""
    return "-" if x is None or x != x else f"{x:.3g}"


def shorter(scenario: Scenario, duration: float) -> Scenario:
    """A copy that runs ``duration`` seconds (tests and quick looks)."""
    return scenario.with_duration(duration)
