"""``uvms-wbc bench [--quick] [--json PATH] [--md PATH] [--out DIR]``: :func:`add_bench_parser` adds it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

DEFAULT_OUT = "bench-results"


def add_bench_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``bench`` command to an ``argparse`` subparsers object (``func`` returns an exit code)."""
    p = subparsers.add_parser(
        "bench", help="benchmark report: HWBC/CWBC/OWBC vs CasADi, qpsolvers, DAQP and Pink; scaling; closed loop",
        description="Measure, side by side on the same inputs, the whole-body solvers against their peers, "
                    "their scaling in levels and variables, the closed loop's real-time factor and the peak "
                    "memory of a Sec. 5.2 run; write a JSON and a Markdown report and the scaling PNGs.")
    add_bench_options(p)
    p.set_defaults(func=cmd_bench)
    return p


def add_bench_options(p: argparse.ArgumentParser) -> None:
    """The options of ``bench`` (shared with ``benchmarks/run.py``)."""
    p.add_argument("--quick", action="store_true",
                   help="fewer rounds and sizes, 3 s of each scenario (under two minutes)")
    p.add_argument("--out", default=None, help=f"folder for the report and the PNGs (default: {DEFAULT_OUT})")
    p.add_argument("--json", default=None, help="JSON report path (default: OUT/bench.json)")
    p.add_argument("--md", default=None, help="Markdown report path (default: OUT/RESULTS.md); the PNGs go beside it")
    p.add_argument("--no-closed-loop", action="store_true", help="skip the closed loop, memory and sweep parts")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def cmd_bench(args: argparse.Namespace) -> int:
    """Run the report the options ask for; print the goals; 0 on success."""
    from uvms_wbc.bench.report import BenchOptions, print_summary, run_report, write_outputs

    out = Path(args.out) if args.out else None
    md = Path(args.md) if args.md else (out or Path(DEFAULT_OUT)) / "RESULTS.md"
    js = Path(args.json) if args.json else (out or md.parent) / "bench.json"
    opts = BenchOptions.quick_preset() if args.quick else BenchOptions.full()
    if args.no_closed_loop:
        opts.closed_loop = opts.memory = False
    report = run_report(opts, out_dir=md.parent, log=None if args.quiet else sys.stderr)
    write_outputs(report, js, md)
    print_summary(report)
    print(f"report: {md} and {js}; plots: {', '.join(report.get('plots', []))}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry point (``benchmarks/run.py``)."""
    parser = argparse.ArgumentParser(prog="benchmarks/run.py", description=cmd_bench.__doc__)
    add_bench_options(parser)
    return cmd_bench(parser.parse_args(argv))
