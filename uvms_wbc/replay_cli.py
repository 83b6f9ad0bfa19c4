"""``uvms-wbc replay`` and ``uvms-wbc plot``: argparse sub-commands for :mod:`uvms_wbc.cli`.

    uvms-wbc replay RUN_DIR                  # live meshcat viewer on 127.0.0.1 until Ctrl-C
    uvms-wbc replay RUN_DIR --no-serve       # write RUN_DIR/replay.html and exit
    uvms-wbc replay RUN_DIR --html out.html  # write out.html and exit (add --serve to serve it live too)
    uvms-wbc plot RUN_DIR                    # the PNG figures into RUN_DIR

The heavy imports (meshcat, Pinocchio's visualizer, matplotlib) happen when a command runs, not when the
parser is built.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uvms_wbc import cli_args
from uvms_wbc.sim.recorder import RunFileError

MAX_FPS = 100.0     # = uvms_wbc.viz.replay.MAX_FPS (not imported: meshcat loads only when a command runs)
DEFAULT_FPS = 30.0  # = uvms_wbc.viz.replay.DEFAULT_FPS


def _cmd_replay(args: argparse.Namespace) -> int:
    from uvms_wbc.viz.replay import serve_replay, write_replay_html

    fps = args.fps if args.fps is not None else MAX_FPS if args.full else DEFAULT_FPS
    try:
        if args.html is not None or args.no_serve:
            folder = args.run_dir if args.run_dir.is_dir() else args.run_dir.parent
            target = args.html if args.html is not None else folder / "replay.html"
            existed = target.is_file()
            out = write_replay_html(args.run_dir, args.html, fps=fps, exact=args.full)
            size = out.stat().st_size / 1e6
            print(f"{'replaced' if existed else 'wrote'} {out} ({size:.1f} MB; open it in a browser, it needs no "
                  "server)")
        if args.serve or (args.html is None and not args.no_serve):
            serve_replay(args.run_dir, open_browser=args.open, fps=fps, block=True)
    except RunFileError as exc:
        print(f"uvms-wbc replay: error: {exc}", file=sys.stderr)
        return 2
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from uvms_wbc.viz.plots import plot_run

    try:
        paths = plot_run(args.run_dir, out_dir=args.out, full=args.full)
    except RunFileError as exc:
        print(f"uvms-wbc plot: error: {exc}", file=sys.stderr)
        return 2
    for p in paths:
        print(f"wrote {p}")
    return 0


def add_replay_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``replay RUN_DIR [--html FILE] [--fps N] [--full] [--no-serve | --serve] [--open]`` to ``subparsers``; its
    ``func(args)`` returns the exit code (0, or 2 for a missing, partial or corrupt run folder)."""
    p = subparsers.add_parser("replay", help="replay a recorded run in meshcat (live, or as one HTML file)",
                              description="Replay a recorded run in meshcat: a live viewer on 127.0.0.1 "
                                          "(until Ctrl-C) and/or a self-contained HTML file.",
                              epilog="examples:\n  uvms-wbc replay runs/transition/cwbc            # live, on "
                                     "127.0.0.1 only\n  uvms-wbc replay runs/transition/cwbc --no-serve # "
                                     "writes runs/transition/cwbc/replay.html\n  uvms-wbc replay RUN_DIR --html "
                                     "run.html --fps 60        # writes run.html and exits")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="run folder (holding run.h5)")
    p.add_argument("--html", type=cli_args.out_file, default=None, metavar="FILE",
                   help="write the offline replay to FILE and exit (unless --serve)")
    p.add_argument("--fps", type=cli_args.bounded(0.0, MAX_FPS, "frames per second"), default=None, metavar="N",
                   help=f"animation frames per second of sim time, at most {MAX_FPS:g} (the record rate; "
                        f"default {DEFAULT_FPS:g}, or {MAX_FPS:g} with --full)")
    p.add_argument("--full", action="store_true",
                   help="full resolution: every recorded row (unless --fps) and the poses unrounded (default: "
                        "positions to 0.1 mm, quaternions and scales to 1e-5)")
    serving = p.add_mutually_exclusive_group()
    serving.add_argument("--no-serve", action="store_true",
                         help="write RUN_DIR/replay.html (or --html FILE) and exit, start no server")
    serving.add_argument("--serve", action="store_true", help="with --html: serve the live viewer too")
    p.add_argument("--open", action="store_true", help="open the live viewer in the default browser")
    p.set_defaults(func=_cmd_replay)
    return p


def add_plot_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``plot RUN_DIR [--out DIR] [--full]`` (the paper-style PNGs of one run) to ``subparsers``."""
    p = subparsers.add_parser("plot", help="PNG plots of a recorded run (features, quaternion, force, velocities)",
                              epilog="example:\n  uvms-wbc plot runs/transition/cwbc --out figures/")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="run folder (holding run.h5)")
    p.add_argument("--out", type=cli_args.out_folder, default=None, metavar="DIR",
                   help="where to write (default: RUN_DIR)")
    p.add_argument("--full", action="store_true",
                   help="draw every recorded sample (default: at most two per pixel column, each column's "
                        "minimum and maximum kept)")
    p.set_defaults(func=_cmd_plot)
    return p
