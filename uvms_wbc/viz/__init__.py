"""Seeing a recorded run: a meshcat replay (live or as one offline HTML file) and its figures (the stack's
for every run, the paper's for its vision/force set-up).

    from uvms_wbc.viz import write_replay_html, serve_replay, plot_run
    write_replay_html("runs/fixed_cwbc")        # -> runs/fixed_cwbc/replay.html
    plot_run("runs/fixed_cwbc")                 # -> PNGs in the run folder
"""

from uvms_wbc.sim.recorder import RunFileError
from uvms_wbc.viz.plots import PlotError, plot_comparison, plot_comparisons, plot_run
from uvms_wbc.viz.replay import (
    DEFAULT_FPS,
    FORCE_SCALE,
    Replay,
    ReplayServer,
    build_replay,
    replay_html,
    serve_replay,
    write_replay_html,
)
from uvms_wbc.viz.run_data import ReplayRun, frame_rows, load_replay_run
from uvms_wbc.viz.stack_state import StackState, stack_state

__all__ = [
    "DEFAULT_FPS",
    "FORCE_SCALE",
    "PlotError",
    "Replay",
    "ReplayRun",
    "ReplayServer",
    "RunFileError",
    "StackState",
    "build_replay",
    "frame_rows",
    "load_replay_run",
    "plot_comparison",
    "plot_comparisons",
    "plot_run",
    "replay_html",
    "serve_replay",
    "stack_state",
    "write_replay_html",
]
