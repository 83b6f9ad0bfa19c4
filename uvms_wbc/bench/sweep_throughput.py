"""The sweep's throughput on a local dask cluster: cases per minute with 1 and 2 worker processes, the parallel
efficiency, and the scheduling overhead per case against a case's own run time.

    python -m uvms_wbc.bench.sweep_throughput [--quick]      # this section alone, as Markdown

Each configuration starts its cluster, warms every worker up (imports, one model load: a long sweep pays
that once per worker, not per case), then times one sweep of ``cases`` Sec. 5.4 HWBC cases (seeds 1..cases,
``duration`` simulated seconds each) from the first submission to the last line in ``cases.jsonl``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from typing import Any

WORKERS = (1, 2)
FULL = {"cases": 8, "duration": 6.0}
QUICK = {"cases": 4, "duration": 3.0}
"""Cases and simulated seconds per case (our choice: each case several seconds long, as a real one is, and
enough cases that both workers stay busy for several rounds)."""


def _warm_up() -> int:
    """Run in each worker: the imports and one model load that every case after the first finds done."""
    from uvms_wbc.model import load_uvms
    from uvms_wbc.sim import simulator  # noqa: F401

    return load_uvms().nv


def measure(workers: int, cases: int, duration: float) -> dict[str, Any]:
    """One configuration: ``wall_s`` of the sweep, ``cases_per_min``, ``case_run_s`` (mean run time of a case
    inside its worker), ``overhead_per_case_s`` = ``wall_s * workers / cases - case_run_s`` (a worker's time per
    case not spent running it: scheduling, transfer, the client's writes, idle ends), ``cluster_start_s`` and
    ``warm_up_s``."""
    from uvms_wbc.sim.cluster import open_client
    from uvms_wbc.sim.scenario import load_scenario
    from uvms_wbc.sim.sweep import Progress, submit_and_collect, sweep_cases
    from uvms_wbc.sim.sweep_store import CaseStore

    todo = sweep_cases(load_scenario("transition"), seeds=list(range(1, cases + 1)), controllers=["hwbc"],
                       duration=duration)
    t0 = time.perf_counter()
    with open_client(None, workers) as client, tempfile.TemporaryDirectory() as tmp:
        up = time.perf_counter()
        client.run(_warm_up)
        store = CaseStore(tmp)
        started = time.perf_counter()
        submit_and_collect(client, todo, duration, store, Progress(cases, 0, "", show=False))
        wall = time.perf_counter() - started
        rows = list(store.load().values())
    run_s = sum(r["case_wall_s"] for r in rows) / len(rows)
    return {"workers": workers, "cases": cases, "done": sum(r["status"] == "done" for r in rows), "wall_s": wall,
            "cases_per_min": 60.0 * cases / wall, "case_run_s": run_s,
            "overhead_per_case_s": wall * workers / cases - run_s, "cluster_start_s": up - t0,
            "warm_up_s": started - up}


def run_sweep_throughput(quick: bool = False) -> dict[str, Any]:
    """Both configurations, the efficiency ``rate(2) / (2 rate(1))``, and the one-worker sweep command end to
    end (``command``: :func:`uvms_wbc.bench.sweep_timeline.measure_command`)."""
    from uvms_wbc.bench.sweep_timeline import measure_command

    size = QUICK if quick else FULL
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    configs = {str(n): measure(n, size["cases"], size["duration"]) for n in WORKERS}
    one, two = configs["1"]["cases_per_min"], configs["2"]["cases_per_min"]
    return {**size, "scenario": "transition", "controller": "hwbc", "configs": configs,
            "parallel_efficiency": two / (2.0 * one), "cores": os.cpu_count(), "load_average_start": load,
            "command": measure_command(quick)}


def format_section(result: dict[str, Any]) -> str:
    """The report's ``## Sweep throughput`` section."""
    lines = ["## Sweep throughput\n",
             f"`uvms-wbc sweep` on a local dask cluster: {result['cases']} cases of `{result['scenario']}` "
             f"({result['controller']}, {result['duration']:g} s simulated each, seeds 1-{result['cases']}), "
             "timed after each worker's warm-up (imports, one model load). Overhead per case = wall x workers / "
             "cases - a case's run time in its worker: what a worker spends per case on anything else "
             "(scheduling, transfer, the client's fsync'd line, the last round's idle worker).\n",
             "| workers | cases per minute | wall [s] | a case's run time [s] | overhead per case [s] | "
             "overhead / run time | cluster start [s] | warm-up [s] |",
             "|---|---|---|---|---|---|---|---|"]
    for c in result["configs"].values():
        lines.append(f"| {c['workers']} | {c['cases_per_min']:.1f} | {c['wall_s']:.1f} | {c['case_run_s']:.2f} | "
                     f"{c['overhead_per_case_s']:.2f} | {100 * c['overhead_per_case_s'] / c['case_run_s']:.0f} % | "
                     f"{c['cluster_start_s']:.1f} | {c['warm_up_s']:.1f} |")
    load = result.get("load_average_start")
    lines.append(f"\nParallel efficiency with 2 workers: **{100 * result['parallel_efficiency']:.0f} %** "
                 "(cases per minute with 2 workers / twice those with 1)"
                 + (f"; {result.get('cores')} cores, 1-minute load average {load:.1f} at the start: a case's own "
                    "run time with 2 workers against 1 shows what the other load took" if load is not None else "")
                 + ".\n")
    if result.get("command"):
        from uvms_wbc.bench.sweep_timeline import format_timeline

        lines += ["### One worker, end to end\n", format_timeline(result["command"])]
        lines.append("![sweep timeline](sweep_timeline.png)\n")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m uvms_wbc.bench.sweep_throughput [--quick]``: print this section of the benchmark report."""
    parser = argparse.ArgumentParser(prog="python -m uvms_wbc.bench.sweep_throughput", description=__doc__)
    parser.add_argument("--quick", action="store_true", help=f"{QUICK['cases']} cases of {QUICK['duration']:g} s")
    args = parser.parse_args(argv)
    print(format_section(run_sweep_throughput(args.quick)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
