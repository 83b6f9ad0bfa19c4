"""``uvms-wbc claims``: :func:`add_claims_parser` adds it to the command line's subparsers.

    uvms-wbc claims --seeds 1-50 --jobs 2                     # every claim of Sec. 5 over 50 seeds
    uvms-wbc claims --claims 5.1-force-quicker,5.4 --seeds 1-10  # some claims (a section number: all of its)
    uvms-wbc claims --claims 5.1-force-quicker --maps --map-seeds 1-10   # and where it holds or fails
    uvms-wbc claims --list                                    # the claims and their statements

Bad input (an unknown claim, a seed list, ``--jobs``) is one line on stderr and exit 2; an interrupt keeps the
runs that finished (``OUT/sweeps/<scenario>/cases.jsonl``) and exits 130; the same command again resumes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from uvms_wbc import cli_args
from uvms_wbc.exceptions import ParameterError

INTERRUPTED = 130
DEFAULT_SEEDS = "1-50"
DEFAULT_MAP_SEEDS = "1-10"


def select_claims(text: str | None) -> list:
    """The claims ``--claims`` names: comma-separated claim names or section numbers (``5.1``: all of its);
    none: every claim. An unknown name raises :class:`ParameterError` with the closest name."""
    from uvms_wbc.claims.statements import BY_NAME, CLAIMS
    from uvms_wbc.suggestions import did_you_mean

    if text is None:
        return list(CLAIMS)
    sections = {c.section for c in CLAIMS}
    chosen: list[str] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            raise ParameterError(f"--claims {text!r}: an empty name (expected comma-separated claim names, or a "
                                 "section such as 5.1)")
        if part in BY_NAME:
            chosen.append(part)
        elif part in sections:
            chosen += [c.name for c in CLAIMS if c.section == part]
        else:
            raise ParameterError(f"--claims: unknown claim {part!r}{did_you_mean(part, [*BY_NAME, *sections])} "
                                 "(uvms-wbc claims --list names them)")
    return [BY_NAME[n] for n in dict.fromkeys(chosen)]


def _seeds(text: str, option: str) -> list[int]:
    from uvms_wbc.sweep_cli import parse_seeds

    try:
        seeds = parse_seeds(text)
    except ParameterError as exc:
        raise ParameterError(str(exc).replace("--seeds", option, 1)) from None
    if not seeds:
        raise ParameterError(f"{option}: no seeds")
    return seeds


def cmd_claims(args: argparse.Namespace) -> int:
    """Evaluate the chosen claims over the seeds (and, with ``--maps``, draw their maps); print each claim's value,
    interval and verdict. 0 if every run ended, 1 if some failed, 130 if interrupted."""
    from uvms_wbc.claims.evaluate import evaluate_claims, format_claim_line
    from uvms_wbc.sim.cluster import parse_jobs

    claims = select_claims(args.claims)
    if args.list:
        for c in claims:
            print(f"{c.name} (Sec. {c.section}, {c.scenario}): {c.statement}")
        return 0
    seeds = _seeds(args.seeds, "--seeds")
    map_seeds = _seeds(args.map_seeds, "--map-seeds") if args.maps else []
    if args.scheduler is not None and args.jobs is not None:
        raise ParameterError("--jobs is for the local cluster; with --scheduler the cluster's workers run the cases")
    jobs = parse_jobs(args.jobs) if args.scheduler is None else None
    out = Path(args.out) if args.out else Path("runs") / "claims"

    def say(line: str) -> None:
        if not args.quiet:
            print(line, flush=True)

    try:
        report = evaluate_claims(claims, seeds, out, jobs=jobs, scheduler=args.scheduler, progress=not args.quiet,
                                 say=say)
        maps: list[Any] = []
        if args.maps:
            from uvms_wbc.claims.maps import maps_for, run_map

            for spec, names in maps_for(claims):
                maps += run_map(spec, map_seeds, out, claims=names, jobs=jobs, scheduler=args.scheduler,
                                progress=not args.quiet, say=say)
    except KeyboardInterrupt:
        print(f"\nuvms-wbc claims: interrupted; the finished runs are in {out} (sweeps/, maps/): run the same "
              "command again to resume", file=sys.stderr)
        return INTERRUPTED
    for r in report["claims"]:
        print(format_claim_line(r))
    for m in maps:
        print(f"map {m['name']}: {m['figure']} ({m['holds']} of {m['cells']} cells hold, "
              f"{m['fails']} fail, {m['undecided']} undecided"
              + (f"; {m['failed_runs']} runs of the map stopped early" if m.get("failed_runs") else "") + ")")
    failed = sum(c["failed"] for c in report["sweeps"].values())
    runs = sum(c["done"] + c["failed"] for c in report["sweeps"].values())
    print(f"{runs} runs ({failed} failed) in {report['wall_s']:.0f} s; claims.md and claims.json in {out}")
    return 0 if failed == 0 else 1


def add_claims_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``claims`` command to an ``argparse`` subparsers object (``func`` returns an exit code)."""
    p = subparsers.add_parser(
        "claims", help="the paper's Sec. 5 claims as measured statements over seeds: value, 95 %% interval, "
                       "holds / fails; and maps of where a failing claim holds",
        description="Sweep the scenarios the claims read over the seeds (on a local dask cluster of --jobs "
                    "workers, or --scheduler), keeping each run's quantities, and judge each claim: its value "
                    "over the seeds with a 95 % interval against its threshold. Runs already in "
                    "OUT/sweeps/<scenario>/cases.jsonl are read, not run again. Writes OUT/claims.md and "
                    "OUT/claims.json; with --maps, the maps of the chosen claims (OUT/maps/).")
    p.add_argument("--claims", default=None, metavar="NAME,...",
                   help="claim names or section numbers, comma-separated (default: every claim; --list names them)")
    p.add_argument("--seeds", default=DEFAULT_SEEDS, metavar="LIST",
                   help=f"seeds and ranges, e.g. 1-50 or 1,5,9-12 (default: {DEFAULT_SEEDS})")
    p.add_argument("--maps", action="store_true",
                   help="also sweep the two parameters that decide each chosen claim that has a map, and draw it")
    p.add_argument("--map-seeds", default=DEFAULT_MAP_SEEDS, metavar="LIST",
                   help=f"the seeds of every cell of a map (default: {DEFAULT_MAP_SEEDS})")
    p.add_argument("--jobs", default=None, metavar="N",
                   help="worker processes of the local cluster (default: the number of cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running dask scheduler, e.g. tcp://scheduler-host:8786 (default: a local cluster)")
    p.add_argument("--out", type=cli_args.out_folder, default=None, help="output folder (default: runs/claims)")
    p.add_argument("--list", action="store_true", help="list the chosen claims and their statements, run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bars or sweep notes")
    p.set_defaults(func=cmd_claims)
    return p
