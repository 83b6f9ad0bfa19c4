"""What the command line writes next to a run file: the figures and the offline replay (callbacks for
:func:`uvms_wbc.sim.experiments.run_one` and :func:`~uvms_wbc.sim.experiments.compare`)."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

from uvms_wbc.viz.plots import plot_comparisons, plot_run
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


def comparison_output(plots: bool = True, say: Callable[[str], None] = warn
                      ) -> Callable[[dict[str, Path], Path], object] | None:
    """``f({label: run_dir}, out_dir)`` writing the comparison's figures into ``out_dir`` (``None`` without
    plots): the task errors overlaid for every scenario, the contact force where the runs press on a wall
    (:func:`~uvms_wbc.viz.plots.plot_comparisons`). A figure that fails is reported through ``say``."""
    if not plots:
        return None

    def write(runs: dict[str, Path], out_dir: Path) -> object:
        try:
            return plot_comparisons(runs, out_dir)
        except Exception as exc:          # the runs and their table stand
            say(f"{out_dir}: the comparison figures not written ({type(exc).__name__}: {exc})")
            return None

    return write
