"""The paper's experiments as runs and comparisons: one run folder per controller (or gain case) and a
Table-3-like table of the contact-force metrics.

Figures are not this module's: a caller passes ``figures(run_dir)`` (drawn after each run, also one that
stopped early) and ``comparison_figure({label: run_dir}, out_dir)`` (after a comparison, its figures into the
comparison's folder); the command line passes :mod:`uvms_wbc.viz`'s. So ``sim`` never imports ``viz``, which reads the run files ``sim`` writes.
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
    """Run every case into ``out_dir/<label>/`` and write ``table.json`` and ``table.md``."""
    out_dir = Path(out_dir)
    rows: dict[str, dict] = {}
    failures: dict[str, str] = {}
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
           "roll_pitch_range_deg": m.get("roll_pitch_range_deg")}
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
    """The comparison as a Markdown table: the paper's Table 3 columns (plus a few) when the runs press on a
    wall, else each task's error and the vehicle's roll and pitch (:func:`format_task_table`)."""
    if not any(r.get("rmse") is not None for r in table["rows"].values()):
        return format_task_table(table)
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


def format_task_table(table: dict) -> str:
    """Per run: every equality task's error at the end and its RMSE over the run (in the task's unit: m, rad,
    ...), and the range of the vehicle's roll and pitch [deg]."""
    rows = table["rows"]
    names = list(dict.fromkeys(n for r in rows.values() for n in r.get("task_error_final", {})))
    head = ["run", "controller", *[f"{n}: error at the end" for n in names], *[f"{n}: RMSE" for n in names],
            "roll range (deg)", "pitch range (deg)", "complete"]
    lines = [f"Task errors, scenario `{table['scenario']}` (norm of e = x* - x; RMSE over the recorded rows)", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, r in rows.items():
        final, err = r.get("task_error_final", {}), r.get("task_rmse", {})
        rp = r.get("roll_pitch_range_deg") or {}
        span = [f"{format_number(rp[a][0])} to {format_number(rp[a][1])}" if a in rp else "-"
                for a in ("roll", "pitch")]
        cells = [label, r["controller"], *[format_number(final.get(n), 4) for n in names],
                 *[format_number(err.get(n), 4) for n in names], *span, "yes" if r["complete"] else "no"]
        lines.append("| " + " | ".join(cells) + " |")
    for label, why in table.get("failures", {}).items():
        lines.append(f"\n{label} stopped early: {why}")
    return "\n".join(lines) + "\n"


def shorter(scenario: Scenario, duration: float) -> Scenario:
    """A copy that runs ``duration`` seconds (tests and quick looks)."""
    return scenario.with_duration(duration)
