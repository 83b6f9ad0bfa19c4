"""What the command line writes next to a run file: the figures and the offline replay (callbacks for
:func:`uvms_wbc.sim.experiments.run_one` and :func:`~uvms_wbc.sim.experiments.compare`)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from uvms_wbc.viz.plots import PlotError, plot_comparison, plot_run
from uvms_wbc.viz.replay import write_replay_html


def run_outputs(plots: bool = True, replay: bool = True) -> Callable[[Path], None] | None:
    """``f(run_dir)`` writing the PNG figures and/or ``replay.html`` (``None`` if neither is wanted)."""
    if not plots and not replay:
        return None

    def write(run_dir: Path) -> None:
        if plots:
            plot_run(run_dir)
        if replay:
            write_replay_html(run_dir)

    return write


def comparison_output(plots: bool = True) -> Callable[[dict[str, Path], Path], object] | None:
    """``f({label: run_dir}, path)`` overlaying the runs' contact force (``None`` without plots, or when the
    runs have no force)."""
    if not plots:
        return None

    def write(runs: dict[str, Path], path: Path) -> object:
        try:
            return plot_comparison(runs, path)
        except PlotError:          # runs without the force channel: no comparison figure
            return None

    return write
