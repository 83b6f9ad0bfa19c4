"""A sweep command end to end with one worker, as a user runs it, and where its wall time goes.

    python -m uvms_wbc.bench.sweep_timeline [--quick] [--png PATH]

The child is ``uvms-wbc sweep transition --seeds 1-4 --controllers cwbc,hwbc --jobs 1`` (8 cases of 30 s; quick:
seeds 1-2, 3 s each) started from this process's package. It notes the moments it reaches (interpreter up, the
local cluster asked for and up, each case's row written, the cases done, the exit) on the wall clock the parent
reads too, so the sum of the phases is the parent's wall time from start to exit: interpreter start-up, imports
and the case list, the cluster's start, the cases (each a case's own run time in the worker, from
``cases.jsonl``, plus the time between its row and the one before that the worker spent on anything else), the
end (cluster closed, table, box plots).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

SEEDS = {False: "1-4", True: "1-2"}
DURATION = {False: None, True: 3.0}
"""Seeds and simulated seconds per case (None: the scenario's 30 s), full and quick."""
CONTROLLERS = "cwbc,hwbc"
MARK = "@@sweep-timeline "

_CHILD = r"""
import contextlib, json, sys, time
def mark(event, **extra):
    print(MARK + json.dumps({"event": event, "t": time.time(), **extra}), flush=True)
mark("python")
from uvms_wbc.cli import main
from uvms_wbc.sim import cluster, sweep_store
opened = cluster.open_client
@contextlib.contextmanager
def timed(*args, **kwargs):
    mark("cluster_start")
    with opened(*args, **kwargs) as client:
        mark("cluster_up")
        yield client
        mark("cases_done")
cluster.open_client = timed
appended = sweep_store.CaseStore.append
def append(self, record):
    appended(self, record)
    mark("case", run_s=record["case_wall_s"], label=record["label"], seed=record["seed"])
sweep_store.CaseStore.append = append
code = main(sys.argv[1:])
mark("exit", code=code)
"""


def command(out: str | Path, quick: bool = False) -> list[str]:
    """The sweep command's arguments (after ``uvms-wbc``)."""
    args = [
        "sweep",
        "transition",
        "--seeds",
        SEEDS[quick],
        "--controllers",
        CONTROLLERS,
        "--jobs",
        "1",
        "--quiet",
        "--out",
        str(out),
    ]
    return args + (["--duration", str(DURATION[quick])] if DURATION[quick] else [])


def measure_command(quick: bool = False) -> dict[str, Any]:
    """Run the command in a child; return ``wall_s``, ``simulated_s``, ``sim_s_per_wall_s``, ``phases`` (name ->
    seconds, in order, summing to ``wall_s``), ``cases`` (each: label, seed, ``run_s`` in the worker, ``gap_s``
    before its row besides its run) and ``command`` (as typed)."""
    import uvms_wbc

    root = str(Path(uvms_wbc.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]), "MPLBACKEND": "Agg"}
    with tempfile.TemporaryDirectory() as tmp:
        args = command(Path(tmp) / "sweep", quick)
        start = time.time()
        child = subprocess.run(
            [sys.executable, "-c", f"MARK = {MARK!r}\n" + _CHILD, *args],
            env=env,
            capture_output=True,
            text=True,
            timeout=1800,
        )
        end = time.time()
    if child.returncode != 0:
        raise RuntimeError(f"the sweep command failed ({child.returncode}): {child.stderr[-2000:]}")
    marks = [json.loads(line[len(MARK) :]) for line in child.stdout.splitlines() if line.startswith(MARK)]
    at = {m["event"]: m["t"] for m in marks if m["event"] != "case"}
    cases, last = [], at["cluster_up"]
    for m in (m for m in marks if m["event"] == "case"):
        cases.append({"label": m["label"], "seed": m["seed"], "run_s": m["run_s"], "gap_s": m["t"] - last - m["run_s"]})
        last = m["t"]
    run = sum(c["run_s"] for c in cases)
    phases = {
        "interpreter start": at["python"] - start,
        "imports, case list": at["cluster_start"] - at["python"],
        "cluster start": at["cluster_up"] - at["cluster_start"],
        "cases: run in the worker": run,
        "cases: the rest": at["cases_done"] - at["cluster_up"] - run,
        "end: cluster closed, table, box plots": at["exit"] - at["cases_done"],
        "exit": end - at["exit"],
    }
    duration = DURATION[quick] or 30.0
    return {
        "command": "uvms-wbc " + " ".join(a for a in args if not a.startswith(tmp)).replace(" --out", ""),
        "wall_s": end - start,
        "simulated_s": duration * len(cases),
        "sim_s_per_wall_s": duration * len(cases) / (end - start),
        "phases": phases,
        "cases": cases,
    }


def format_timeline(result: dict[str, Any]) -> str:
    """The phases as a Markdown table and one line of the headline number."""
    wall = result["wall_s"]
    lines = [
        f"`{result['command']}` end to end (one worker, cluster start-up and box plots included): "
        f"{result['simulated_s']:g} simulated s in {wall:.1f} s: **{result['sim_s_per_wall_s']:.1f} "
        "simulated s per wall s**.\n",
        "| phase | wall [s] | share |",
        "|---|---|---|",
    ]
    lines += [f"| {name} | {s:.2f} | {100 * s / wall:.0f} % |" for name, s in result["phases"].items()]
    first = result["cases"][0] if result["cases"] else None
    if first is not None:
        rest = [c["gap_s"] for c in result["cases"][1:]]
        lines.append(
            f"\nThe first case's row came {first['gap_s']:.2f} s after its run time (the worker's first "
            f"task: unpickling, the rest of its imports); each later one "
            f"{1000 * sum(rest) / max(len(rest), 1):.0f} ms (scheduling, transfer, the client's line)."
        )
    return "\n".join(lines) + "\n"


def plot_timeline(result: dict[str, Any], path: str | Path) -> Path:
    """One bar from the command's start to its exit, a segment per phase and per case (PNG at ``path``)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 2.4), layout="constrained")
    ax = fig.add_subplot()
    t, colors = 0.0, {"cwbc": "tab:blue", "hwbc": "tab:orange"}
    for name, s in result["phases"].items():
        if name.startswith("cases"):
            continue
        if name == "end: cluster closed, table, box plots":
            for c in result["cases"]:
                ax.barh(0, c["gap_s"], left=t, color="0.8", edgecolor="none")
                t += max(c["gap_s"], 0.0)
                ax.barh(0, c["run_s"], left=t, color=colors.get(c["label"], "tab:green"), edgecolor="white")
                ax.text(t + c["run_s"] / 2, 0, f"{c['label']}\n{c['seed']}", ha="center", va="center", fontsize=7)
                t += c["run_s"]
        ax.barh(0, s, left=t, color="0.55", edgecolor="white")
        if s > 0.04 * result["wall_s"]:
            ax.text(t + s / 2, 0, name.split(":")[0], ha="center", va="center", fontsize=7, color="white")
        t += s
    ax.set_yticks([])
    ax.set_xlabel("wall time from the command's start [s]")
    ax.set_title(f"{result['command']}: {result['sim_s_per_wall_s']:.1f} simulated s per wall s", fontsize=9)
    fig.savefig(path, dpi=120)
    return Path(path)


def main(argv: list[str] | None = None) -> int:
    """``python -m uvms_wbc.bench.sweep_timeline [--quick] [--png PATH]``: print the phases (and draw them)."""
    parser = argparse.ArgumentParser(prog="python -m uvms_wbc.bench.sweep_timeline", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="seeds 1-2, 3 s each")
    parser.add_argument("--png", default=None, help="also draw the timeline there")
    args = parser.parse_args(argv)
    result = measure_command(args.quick)
    print(format_timeline(result))
    if args.png:
        plot_timeline(result, args.png)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
