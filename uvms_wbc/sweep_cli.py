"""``uvms-wbc sweep``: :func:`add_sweep_parser` adds it to the command line's subparsers.

    uvms-wbc sweep transition --seeds 1-50                       # Monte Carlo on a local cluster (all cores)
    uvms-wbc sweep transition --seeds 1-50 --scheduler tcp://scheduler-host:8786
    uvms-wbc sweep transition --set plant.force_filter_hz=0.4,5 --seeds 1,2 --jobs 2

Bad input (seeds, ``--jobs``, the scheduler's address, a scenario key) is one line on stderr and exit 2;
an interrupt (Ctrl-C) keeps what finished and exits 130; running the same command again resumes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from uvms_wbc import cli_args
from uvms_wbc.exceptions import ParameterError

INTERRUPTED = 130


def parse_seeds(text: str) -> list[int]:
    """``"1,5,9-12"`` -> ``[1, 5, 9, 10, 11, 12]``: comma-separated seeds (whole numbers >= 0) and inclusive
    ranges ``a-b`` with ``a <= b``; a seed given twice is refused."""
    seeds: list[int] = []
    for part in text.split(","):
        item = part.strip()
        low, dash, high = item.partition("-")
        try:
            if not item or (dash and not (low.strip() and high.strip())):
                raise ValueError
            a = int(low)
            b = int(high) if dash else a
        except ValueError:
            raise ParameterError(f"--seeds {text!r}: {item!r} is not a seed or a range (expected e.g. 1-100 "
                                 "or 1,5,9-12)") from None
        if a < 0 or b < a:
            raise ParameterError(f"--seeds {text!r}: {item!r}: seeds are whole numbers >= 0, ranges run low-high")
        seeds.extend(range(a, b + 1))
    repeated = sorted({s for s in seeds if seeds.count(s) > 1})
    if repeated:
        raise ParameterError(f"--seeds {text!r}: seed {repeated[0]} appears twice")
    return seeds


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run the sweep the options describe, print its summary; 0 if every case ran to its end, 1 if some
    failed, 130 if interrupted."""
    from uvms_wbc.sim.cluster import parse_jobs
    from uvms_wbc.sim.scenario import parse_assignment
    from uvms_wbc.sim.sweep import format_sweep, run_sweep
    from uvms_wbc.sim.warm_up import import_in_background

    seeds = parse_seeds(args.seeds) if args.seeds is not None else None
    jobs = parse_jobs(args.jobs)
    if args.scheduler is not None and args.jobs is not None:
        raise ParameterError("--jobs is for the local cluster; with --scheduler the cluster's workers run the cases")
    duration = args.duration
    grid = dict(parse_assignment(text) for text in args.set)
    scenario = cli_args.scenario_with_plugins(args.scenario, args.plugin)
    if duration is not None:                   # against this scenario's record rate, as run and compare do
        scenario.check_duration(duration, "--duration")
    controllers = [c.strip().lower() for c in args.controllers.split(",")] if args.controllers else None
    out = Path(args.out) if args.out else Path("runs") / f"sweep-{scenario.name}"
    import_in_background(("uvms_wbc.viz.sweep_plots",))          # while the cases run: the box plots' imports
    from uvms_wbc.viz.figure_workers import cores, figure_workers
    from uvms_wbc.viz.outputs import sweep_figures

    if cores() >= 2:
        figure_workers()                      # and the workers that draw them, started while the cases run
    try:
        table = run_sweep(scenario, grid, seeds=seeds, controllers=controllers, duration=duration, out_dir=out,
                          scheduler=args.scheduler, jobs=jobs, progress=not args.quiet,
                          retry_failed=args.retry_failed, say=lambda line: print(line, flush=True))
    except KeyboardInterrupt:
        print(f"\nuvms-wbc sweep: interrupted; the finished cases are in {out / 'cases.jsonl'}: run the same "
              "command again to resume", file=sys.stderr)
        return INTERRUPTED
    plots = []
    if table["rows"]:
        plots = sweep_figures(table, out)
    md = format_sweep(table)
    print(md[: md.index("### Every case")] if "### Every case" in md else md)
    c = table["counts"]
    print(f"{c['done']} done, {c['failed']} failed, {c['skipped']} skipped (already in cases.jsonl); "
          f"sweep.md, sweep.json, {len(plots)} box plots (sweep_<metric>.png, one per metric) and cases.jsonl "
          f"in {out}")
    return 0 if c["failed"] == 0 else 1


def add_sweep_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``sweep`` command to an ``argparse`` subparsers object (``func`` returns an exit code)."""
    p = subparsers.add_parser(
        "sweep", help="a scenario over seeds (Monte Carlo) and a grid of overridden keys and controllers, on a "
                      "dask cluster: summary with 95 %% intervals, paired ratios, box plots",
        description="Run a scenario over the product of overridden values, seeds and controllers (or gain "
                    "cases) on dask.distributed: a local cluster of --jobs worker processes, or an existing "
                    "one (--scheduler). Each finished case is appended to OUT/cases.jsonl at once; the same "
                    "command again skips the cases there.")
    p.add_argument("scenario", help="a shipped scenario or a scenario TOML file")
    p.add_argument("--set", action="append", default=[], metavar="KEY=V1[,V2...]",
                   help="a scenario key and the values to try (repeatable: the cases are the product; optional)")
    p.add_argument("--seeds", default=None, metavar="LIST",
                   help="seeds and ranges, e.g. 1-100 or 1,5,9-12 (default: the scenario's seed)")
    p.add_argument("--controllers", default=None,
                   help="comma-separated (default: the scenario's compare list)")
    p.add_argument("--duration", type=cli_args.duration, default=None,
                   help="simulated time [s] (default: the scenario's)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running dask scheduler, e.g. tcp://scheduler-host:8786 (default: a local cluster)")
    p.add_argument("--jobs", default=None, metavar="N",
                   help="worker processes of the local cluster (default: the number of cores)")
    p.add_argument("--out", type=cli_args.out_folder, default=None,
                   help="output folder (default: runs/sweep-<scenario>)")
    cli_args.add_plugin_option(p)
    p.add_argument("--retry-failed", action="store_true", help="run the cases recorded as failed again")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)
    return p
