"""PNG figures of a recorded run: :func:`plot_run` (one run) and :func:`plot_comparisons` (several).

Every run gets the figures of its stack (:mod:`uvms_wbc.viz.stack_plots`: ``task_errors.png``,
``level_residuals.png``, ``commands.png``); a run of the paper's vision/force set-up (a camera) also gets the
paper's six (:mod:`uvms_wbc.viz.paper_plots`, Figs. 4-16). A comparison gets ``task_errors_comparison.png``,
and ``force_comparison.png`` (paper Figs. 14, 15) when its runs press on a wall.

Matplotlib is used through :class:`matplotlib.figure.Figure` on the Agg canvas (no pyplot state, no display),
set up once per process, and every line is drawn from decimated data (:mod:`uvms_wbc.viz.plot_style`).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Collection
from pathlib import Path

from uvms_wbc.viz import paper_plots, stack_plots
from uvms_wbc.viz.paper_plots import (
    COMPARABLE,
    FORCE_LEVEL,
    ee_velocity_normal,
    insertion_times,
    plot_comparison,
)
from uvms_wbc.viz.plot_style import PlotError, full_resolution
from uvms_wbc.viz.run_data import ReplayRun, load_replay_run
from uvms_wbc.viz.stack_plots import plot_task_error_comparison

__all__ = ["COMPARABLE", "FIGURES", "FORCE_LEVEL", "PAPER_FIGURES", "STACK_FIGURES", "PlotError",
           "ee_velocity_normal", "insertion_times", "plot_comparison", "plot_comparisons", "plot_run",
           "plot_task_error_comparison"]

STACK_FIGURES = tuple(stack_plots.FIGURES)
"""Every run's figures."""
PAPER_FIGURES = paper_plots.PAPER_FIGURES
"""The paper's figures: only for a run of its vision/force set-up."""
FIGURES: dict[str, Callable[[ReplayRun, Path], Path]] = {**stack_plots.FIGURES, **paper_plots.FIGURES}
"""Every figure of one run by file name, in the order they are drawn."""
TASK_COMPARISON = "task_errors_comparison.png"
FORCE_COMPARISON = "force_comparison.png"


def plot_run(run_dir: str | Path, out_dir: str | Path | None = None, full: bool = False,
             only: Collection[str] | None = None) -> list[Path]:
    """Write the figures of one run into ``out_dir`` (default: the run folder) and return their paths: the
    stack's figures, and the paper's where its vision/force set-up ran (the module doc). A figure whose
    channels the run lacks is skipped with a warning naming the channel; a missing, partial or corrupt run
    raises :class:`~uvms_wbc.sim.recorder.RunFileError`. ``full``: every sample drawn (no decimation);
    ``only``: just these of :data:`FIGURES` (by file name)."""
    if full:
        with full_resolution():
            return plot_run(run_dir, out_dir, only=only)
    run = load_replay_run(run_dir)
    out = Path(out_dir) if out_dir is not None else run.path.parent
    out.mkdir(parents=True, exist_ok=True)
    written = []
    vision = "camera" in run.attrs
    for name, draw in FIGURES.items():
        if (name in PAPER_FIGURES and not vision) or (only is not None and name not in only):
            continue
        try:
            written.append(draw(run, out / name))
        except PlotError as exc:
            warnings.warn(f"{name} not drawn: {exc}", RuntimeWarning, stacklevel=2)
    return written


def plot_comparisons(run_dirs: dict[str, str | Path], out_dir: str | Path) -> list[Path]:
    """A comparison's figures of its runs (``{label: run folder}``) into ``out_dir``: the task errors
    overlaid (``task_errors_comparison.png``) and, when the runs have the contact force, the force overlaid
    (``force_comparison.png``). A figure the runs cannot give is skipped with a warning (the task errors) or
    silently (the force, for runs without a wall)."""
    out = Path(out_dir)
    written = []
    try:
        written.append(plot_task_error_comparison(run_dirs, out / TASK_COMPARISON))
    except PlotError as exc:
        warnings.warn(f"{TASK_COMPARISON} not drawn: {exc}", RuntimeWarning, stacklevel=2)
    runs = {label: load_replay_run(d) for label, d in run_dirs.items()}
    if all(run.has("force_true") for run in runs.values()):
        written.append(plot_comparison(run_dirs, out / FORCE_COMPARISON))
    return written
