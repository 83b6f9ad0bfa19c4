"""What the command line writes next to a run file: the figures and the offline replay (callbacks for
:func:`uvms_wbc.sim.experiments.run_one` and :func:`~uvms_wbc.sim.experiments.compare`)."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

from uvms_wbc.viz.plots import PlotError, plot_comparison, plot_run
from uvms_wbc.viz.replay import write_replay_html


def warn(message: str) -> None:
    """One line on stderr: an output that could not be written (the run itself is complete)."""
    print(f"uvms-wbc: warning: {message}", file=sys.stderr)


def run_outputs(plots: bool = True, replay: bool = True,
                say: Callable[[str], None] = warn) -> Callable[[Path], None] | None:
    """``f(run_dir)`` writing the PNG figures and/or ``replay.html`` (``None`` if neither is wanted).

    The run file is the result: an output that fails is reported through ``say`` (one line naming the output
    and the error) and the others are still written; nothing is raised."""
    if not plots and not replay:
        return None
    steps = ([("the figures", plot_run)] if plots else []) + ([("replay.html", write_replay_html)] if replay else [])

    def write(run_dir: Path) -> None:
        for what, step in steps:
            try:
                step(run_dir)
            except Exception as exc:          # any failure of an output: the run and its other outputs stand
                say(f"{run_dir}: {what} not written ({type(exc).__name__}: {exc})")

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
