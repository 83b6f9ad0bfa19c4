"""Figures of any stack on any robot, from a run file: what every run draws, whatever its tasks.

=============================  ===================================================================================
file                           content
=============================  ===================================================================================
``task_errors.png``            one panel per task whose error the run records: ``||e||`` in the task's unit (log
                               scale) with its settling band, solid while the task is in the stack
``level_residuals.png``        one panel per level: its residual ``||J zeta* - clip(J zeta*)||`` (log scale), while
                               solved strictly and while blending
``commands.png``               the commanded velocity zeta*: the vehicle's linear [m/s] and angular [rad/s] in B,
                               the joints' [rad/s]
=============================  ===================================================================================

Each marks the stack's events (a vertical line each, named in the legend) and shades the blends.
:func:`plot_task_error_comparison` overlays the task errors of several runs (``task_errors_comparison.png``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from uvms_wbc.viz import plot_style as style
from uvms_wbc.viz.plot_style import PlotError, figure, line, need, styled, with_unit
from uvms_wbc.viz.run_data import ReplayRun, load_replay_run

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: the smallest value a log-scale panel shows: a residual of exactly zero (a level met to the last bit) is
#: drawn there
LOG_FLOOR = 1e-12
#: ``level_status`` codes (the record's :data:`~uvms_wbc.sim.run_record.STATUS`)
_BLENDING = 3


def _names(run: ReplayRun, attr: str, count: int) -> list:
    """A list attribute of ``count`` entries (None where the file has fewer or none)."""
    raw = run.attrs.get(attr)
    values = list(raw) if isinstance(raw, list) else []
    return (values + [None] * count)[:count]


def _task_errors(run: ReplayRun) -> tuple[np.ndarray, list[str], list[str], list[float | None]]:
    """The ``task_error`` channel (K, T), its tasks' names, units and settling bands."""
    errors = need(run, "task_error")
    if errors.ndim != 2:
        raise PlotError(f"{run.path}: channel 'task_error' has shape {errors.shape}, expected (rows, tasks)")
    if errors.shape[1] == 0:
        raise PlotError(f"{run.path}: the run records no task error (channel 'task_error' has no column)")
    count = errors.shape[1]
    names = [str(n) if n is not None else f"task {i}" for i, n in enumerate(_names(run, "task_error_names", count))]
    units = [str(u or "") for u in _names(run, "task_error_units", count)]
    bands = [float(b) if isinstance(b, int | float) else None for b in _names(run, "task_tolerances", count)]
    return errors, names, units, bands


def _in_stack(run: ReplayRun, name: str) -> np.ndarray | None:
    """(K,) whether level ``name`` is in the stack (solved or blending) at each row; None if not recorded."""
    pos, names = run.get("level_position"), run.attrs.get("level_names")
    if pos is None or pos.ndim != 2 or not isinstance(names, list) or name not in names:
        return None
    return pos[:, names.index(name)] >= 0


def _positive(values: np.ndarray) -> np.ndarray:
    """``values`` for a log axis: at least :data:`LOG_FLOOR` (NaN kept: a gap)."""
    return np.where(np.isnan(values), np.nan, np.maximum(values, LOG_FLOOR))


def _decorate(fig: Figure, axes: list[Axes], run: ReplayRun) -> None:
    """The events and blends on every panel, named once in a legend above the panels."""
    for i, ax in enumerate(axes):
        style.shade_blends(ax, run, label=i == 0)
        style.mark_events(ax, run, label=i == 0)
    axes[-1].set_xlabel("time [s]")
    named: dict[str, object] = {}
    for ax in axes:            # every label once, from whichever panel has it
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            named.setdefault(label, handle)
    if named:
        fig.legend(list(named.values()), list(named), loc="outside lower center", ncol=min(4, len(named)))


@styled
def plot_task_errors(run: ReplayRun, path: Path) -> Path:
    """One panel per recorded task: its error norm against time (log scale, in its unit), solid while it is in
    the stack and thin grey outside it, its settling band dashed."""
    errors, names, units, bands = _task_errors(run)
    fig, axes = figure(len(names), height=1.7)
    t = run.t
    for ax, j in zip(axes, range(len(names)), strict=True):
        e = _positive(errors[:, j])
        inside = _in_stack(run, names[j])
        if inside is None:
            line(ax, t, e, color="tab:blue", label="error")
        else:
            line(ax, t, e, color="0.6", linewidth=0.8, label="outside the stack" if j == 0 else None)
            line(ax, t, np.where(inside, e, np.nan), color="tab:blue", linewidth=1.5,
                 label="in the stack" if j == 0 else None)
        if bands[j] is not None:
            ax.axhline(bands[j], color="0.25", linestyle="--", linewidth=1.0,
                       label="settling band" if j == 0 else None)
        ax.set_yscale("log")
        ax.set_ylabel(with_unit(f"{names[j]} ||e||", units[j]))
    _decorate(fig, axes, run)
    fig.suptitle(style.title(run, "Task errors"))
    return style.save(fig, path)


@styled
def plot_level_residuals(run: ReplayRun, path: Path) -> Path:
    """One panel per level: its residual at zeta* (log scale; zero drawn at :data:`LOG_FLOOR`), blue while the
    stack solves it strictly, orange while it blends; nothing while it is out of the stack."""
    residual = need(run, "level_residual")
    if residual.ndim != 2 or residual.shape[1] == 0:
        raise PlotError(f"{run.path}: channel 'level_residual' has shape {residual.shape}, expected (rows, levels)")
    count = residual.shape[1]
    names = run.names("level_names", count, "level ")
    units = [str(u or "") for u in _names(run, "level_units", count)]
    status = run.get("level_status")
    blending = status == _BLENDING if status is not None and status.shape == residual.shape else None
    fig, axes = figure(count, height=1.25)
    t = run.t
    for i, ax in enumerate(axes):
        r = _positive(residual[:, i])
        strict = r if blending is None else np.where(blending[:, i], np.nan, r)
        line(ax, t, strict, color="tab:blue", label="solved strictly" if i == 0 else None)
        if blending is not None and blending[:, i].any():
            # the blend's own rows, joined to the rows next to them so that a short blend still shows
            near = blending[:, i] | np.roll(blending[:, i], 1) | np.roll(blending[:, i], -1)
            line(ax, t, np.where(near, r, np.nan), color="tab:orange", linewidth=1.6, label="blending")
        ax.set_yscale("log")
        ax.set_ylabel(with_unit(names[i], units[i]), rotation=0, ha="right", va="center")
    _decorate(fig, axes, run)
    fig.suptitle(style.title(run, f"Level residuals at zeta* (zero drawn at {LOG_FLOOR:g})"))
    return style.save(fig, path)


@styled
def plot_commands(run: ReplayRun, path: Path) -> Path:
    """The commanded velocity zeta*: B's linear (u, v, w) [m/s] and angular (p, q, r) [rad/s] velocity in B,
    and the joint rates [rad/s]."""
    zeta = need(run, "zeta_ref", 6)
    rows = 3 if zeta.shape[1] > 6 else 2
    fig, axes = figure(rows, height=2.0)
    t = run.t
    for i, name in enumerate(("u", "v", "w")):
        line(axes[0], t, zeta[:, i], label=name)
    for i, name in enumerate(("p", "q", "r")):
        line(axes[1], t, zeta[:, 3 + i], label=name)
    axes[0].set_ylabel("vehicle, linear in B [m/s]")
    axes[1].set_ylabel("vehicle, angular in B [rad/s]")
    if rows == 3:
        for j in range(6, zeta.shape[1]):
            line(axes[2], t, zeta[:, j], label=f"joint {j - 5}")
        axes[2].set_ylabel("joints [rad/s]")
    for ax in axes:
        ax.legend(loc="upper right", ncol=min(6, len(ax.get_lines())), fontsize=7)
    _decorate(fig, axes, run)
    fig.suptitle(style.title(run, "Commanded velocity zeta*"))
    return style.save(fig, path)


FIGURES: dict[str, Callable[[ReplayRun, Path], Path]] = {
    "task_errors.png": plot_task_errors,
    "level_residuals.png": plot_level_residuals,
    "commands.png": plot_commands,
}


# ---------------------------------------------------------------------- several runs
@styled
def plot_task_error_comparison(run_dirs: dict[str, str | Path], out_path: str | Path) -> Path:
    """The task errors of several runs (``{label: run folder}``), one panel per task (log scale, in its unit),
    the runs overlaid in :data:`~uvms_wbc.viz.plot_style.RUN_STYLES` (the first widest and lowest, each next
    one narrower and above it), named by their controller in upper case; each run's events are thin vertical
    lines in its colour, and the first run's settling band is dashed."""
    if not run_dirs:
        raise ValueError("plot_task_error_comparison needs at least one run")
    runs = {label: load_replay_run(d) for label, d in run_dirs.items()}
    tasks: list[str] = []
    data = {}
    for label, run in runs.items():
        data[label] = _task_errors(run)
        tasks += [n for n in data[label][1] if n not in tasks]
    fig, axes = figure(len(tasks), height=1.7)
    for i, (label, run) in enumerate(runs.items()):
        errors, names, units, bands = data[label]
        look = style.RUN_STYLES[i % len(style.RUN_STYLES)]
        suffix = "" if run.complete else f" (stopped at {float(run.t[-1]):.1f} s)"
        name = style.run_label(label, run)
        for k, task in enumerate(tasks):
            if task not in names:
                continue
            j = names.index(task)
            ax = axes[k]
            line(ax, run.t, _positive(errors[:, j]), zorder=2 + i, label=f"{name}{suffix}" if k == 0 else None,
                 **look)
            for t, _ in style.events(run):
                ax.axvline(t, color=look["color"], linestyle=":", linewidth=0.9, alpha=0.8)
            if i == 0:
                if bands[j] is not None:
                    ax.axhline(bands[j], color="0.25", linestyle="--", linewidth=1.0,
                               label="settling band" if k == 0 else None)
                ax.set_ylabel(with_unit(f"{task} ||e||", units[j]))
                ax.set_yscale("log")
    axes[-1].set_xlabel("time [s] (dotted: each run's events)")
    handles, labels = axes[0].get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda i: labels[i] == "settling band")      # the runs first
    fig.legend([handles[i] for i in order], [labels[i] for i in order], loc="outside lower center",
               ncol=min(4, len(handles)))
    first = next(iter(runs.values()))
    names = ", ".join(style.run_label(label, run) for label, run in runs.items())
    fig.suptitle(f"Task errors: {names} — {style.scenario_name(first)}")
    return style.save(fig, Path(out_path))
