"""What a user waits for: whole ``uvms-wbc`` commands timed as processes, outputs and start-up included.

    python -m uvms_wbc.bench.user_runs [--quick]      # this section alone, as Markdown

- a run with all outputs: ``uvms-wbc run moving-contact --controller cwbc --duration D`` for two durations
  (60 s and 120 s, :data:`DURATIONS`); the real-time factor by the slope, ``(D2 - D1) / (wall2 - wall1)``, is
  what a longer run costs per simulated second (the loop and the outputs that grow with the run), the fixed
  cost (start-up, set-up, outputs' constant part) falls out; the ``outputs: ...`` line of each run gives its
  outputs' time and ``replay.html``'s size;
- the default ``uvms-wbc run`` (the Sec. 5.4 comparison: two 30 s runs with outputs and the comparison's
  table and figures), its wall time against the 60 s it simulates;
- start-up: ``python -c "import uvms_wbc"`` and ``uvms-wbc --help`` as processes (best of three), and the
  set-up of a run in a fresh process: the imports the run needs, then ``Simulation(...)`` (scenario, model,
  plant, controller), before the first step.

Every command runs in a fresh interpreter given this process's ``uvms_wbc`` (``python -P``, the package's
folder first on ``PYTHONPATH``), in a temporary folder.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

DURATIONS = (60.0, 120.0)
QUICK_DURATIONS = (45.0, 90.0)
"""[s] simulated by the two runs whose wall times give the slope (quick: shorter, the default run skipped).
The figure workers start while a run simulates (about 1.5 s here): a run that ends sooner waits for them, so
its fixed cost is larger than a longer run's, and a slope from it would count that difference as speed (5 s
and 30 s runs gave 28x here for a loop of 17x; 15 s and 30 s gave 396x once the loop ran 23x, both waiting).
Both runs simulate for longer than the workers take to start (45 s takes about 2 s at 23x), and the quick pair
stays 45 s apart: with one run of each, a smaller difference (15 s, 0.7 s of wall time) drowned in the outputs'
own spread and once gave a negative slope."""
SLOPE_GOAL = 20.0
DEFAULT_RUN_GOAL = 6.0

_SETUP = """
import json, time
t0 = time.perf_counter()
import uvms_wbc
t1 = time.perf_counter()
from uvms_wbc.sim.scenario import load_scenario
from uvms_wbc.sim.simulator import Simulation
t2 = time.perf_counter()
sim = Simulation(load_scenario("moving-contact"), controller="cwbc")
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "sim_imports_s": t2 - t1, "setup_s": t3 - t2}))
"""


ROOT = str(Path(__file__).resolve().parents[2])
"""The folder holding the ``uvms_wbc`` that is timed (``--root`` changes it: a before/after comparison)."""


def _env() -> dict[str, str]:
    env = dict(os.environ)
    root = ROOT
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.setdefault("MPLBACKEND", "Agg")
    return env


CPU = {"last": float("nan")}
"""CPU time [s] (user + system) of the last command and the processes it waited for (:func:`_timed`); processes
it did not wait for (the figure workers of :mod:`uvms_wbc.viz.outputs` and their fork server) are not counted."""


def _children_cpu() -> float:
    try:
        import resource
    except ImportError:  # pragma: no cover - not on Windows
        return float("nan")
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _timed(args: list[str], cwd: str) -> tuple[float, str]:
    """Wall time [s] and stdout of ``python -P ARGS`` in ``cwd`` (a failure raises with its stderr); its CPU
    time goes to ``CPU["last"]``."""
    cpu = _children_cpu()
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-P", *args], cwd=cwd, env=_env(), capture_output=True, text=True, timeout=900, check=False
    )
    wall = time.perf_counter() - start
    CPU["last"] = _children_cpu() - cpu
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} exited with {done.returncode}: {done.stderr.strip()[-400:]}")
    return wall, done.stdout


def _outputs_line(stdout: str) -> dict[str, Any]:
    """The ``outputs: N figures, replay.html X MB in T s`` lines of a run's stdout."""
    found = re.findall(r"^outputs: (.*) in ([0-9.]+) s$", stdout, re.M)
    sizes = re.findall(r"replay\.html ([0-9.]+) (MB|kB)", stdout)
    return {
        "outputs_s": [float(t) for _, t in found],
        "replay_mb": [float(v) / (1.0 if unit == "MB" else 1000.0) for v, unit in sizes],
    }


def measure_startup(cwd: str, repeats: int = 3) -> dict[str, Any]:
    """Best-of-``repeats`` process times [s] of the import and of ``--help``, and one run's set-up."""
    imp = min(_timed(["-c", "import uvms_wbc"], cwd)[0] for _ in range(repeats))
    helps = min(_timed(["-m", "uvms_wbc", "--help"], cwd)[0] for _ in range(repeats))
    setup = json.loads(_timed(["-c", _SETUP], cwd)[1].strip().splitlines()[-1])
    return {"import_process_s": imp, "help_process_s": helps, **setup}


def measure_runs(cwd: str, durations: tuple[float, float], repeats: int = 1) -> dict[str, Any]:
    """The two moving-contact CWBC runs with all outputs, each ``repeats`` times (interleaved: short, long,
    short, ...; the fastest of each kept, the least disturbed by other load), and the real-time factor by the
    slope."""
    best: dict[float, dict[str, Any]] = {}
    for _ in range(max(1, repeats)):
        for d in durations:
            wall, out = _timed(
                [
                    "-m",
                    "uvms_wbc",
                    "run",
                    "moving-contact",
                    "--controller",
                    "cwbc",
                    "--duration",
                    f"{d:g}",
                    "--out",
                    f"mc{d:g}",
                    "--quiet",
                ],
                cwd,
            )
            if d not in best or wall < best[d]["wall_s"]:
                best[d] = {"duration": d, "wall_s": wall, "cpu_s": CPU["last"], **_outputs_line(out)}
    runs = [best[d] for d in durations]
    (a, b) = runs
    longer = b["duration"] - a["duration"]
    # None where the longer run was not slower: the spread of the timings, not a speed (no slope to give)
    slope = longer / (b["wall_s"] - a["wall_s"]) if b["wall_s"] > a["wall_s"] else None
    return {
        "runs": runs,
        "slope_rtf": slope,
        "cpu_slope_rtf": longer / (b["cpu_s"] - a["cpu_s"]) if b["cpu_s"] > a["cpu_s"] else None,
        "fixed_s": a["wall_s"] - a["duration"] / slope if slope is not None else None,
        "command": "uvms-wbc run moving-contact --controller cwbc --duration D --out DIR --quiet",
    }


def _factor(x: float | None) -> str:
    """A real-time factor as the report prints it ("-" where there is none)."""
    return "-" if x is None else f"{x:.1f}x"


def measure_default_run(cwd: str) -> dict[str, Any]:
    """The default ``uvms-wbc run``: its wall time against the 60 s it simulates."""
    wall, out = _timed(["-m", "uvms_wbc", "run", "--out", "default", "--quiet"], cwd)
    return {
        "wall_s": wall,
        "cpu_s": CPU["last"],
        "simulated_s": 60.0,
        "speed": 60.0 / wall,
        **_outputs_line(out),
        "command": "uvms-wbc run --out DIR --quiet",
    }


def run_user_runs(quick: bool = False, repeats: int | None = None) -> dict[str, Any]:
    """Every measurement of this module (quick: shorter runs once each, no default run; else each run
    ``repeats`` times, default 3, the fastest kept)."""
    repeats = (1 if quick else 3) if repeats is None else repeats
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    with tempfile.TemporaryDirectory() as tmp:
        result = {
            "startup": measure_startup(tmp),
            "slope": measure_runs(tmp, QUICK_DURATIONS if quick else DURATIONS, repeats),
            "default_run": None if quick else measure_default_run(tmp),
        }
    return {
        **result,
        "repeats": repeats,
        "quick": quick,
        "cores": os.cpu_count(),
        "load_average_start": load,
        "load_average_end": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
    }


def goals(result: dict[str, Any]) -> list[dict[str, Any]]:
    """The two user-facing goals: ``{goal, target, measured, met, detail}``."""
    slope = result["slope"]
    runs = slope["runs"]
    out = [
        {
            "goal": f"a run with all outputs >= {SLOPE_GOAL:g}x real time by the slope",
            "target": f">= {SLOPE_GOAL:g}x",
            "measured": slope["slope_rtf"],
            "met": None if slope["slope_rtf"] is None else slope["slope_rtf"] >= SLOPE_GOAL,   # None: not measured
            "detail": f"{runs[0]['duration']:g} s in {runs[0]['wall_s']:.2f} s, {runs[1]['duration']:g} s in "
            f"{runs[1]['wall_s']:.2f} s; " + (f"fixed cost {slope['fixed_s']:.2f} s" if slope["fixed_s"] is not None
                                               else "the longer run was not slower: no slope (the timings' spread)"),
        }
    ]
    default = result.get("default_run")
    if default:
        out.append(
            {
                "goal": f"default uvms-wbc run >= {DEFAULT_RUN_GOAL:g}x faster than the 60 s it simulates",
                "target": f">= {DEFAULT_RUN_GOAL:g}x",
                "measured": default["speed"],
                "met": default["speed"] >= DEFAULT_RUN_GOAL,
                "detail": f"{default['wall_s']:.2f} s wall, start-up included",
            }
        )
    return out


def format_section(result: dict[str, Any]) -> str:
    """The report's ``## A user's commands`` section."""
    s, slope = result["startup"], result["slope"]
    lines = [
        "## A user's commands\n",
        "Whole commands timed as fresh processes (outputs and start-up included; "
        f"{result['cores']} cores, 1-minute load average {result['load_average_start']:.1f} at the start, "
        f"{result['load_average_end']:.1f} at the end).\n",
        f"`{slope['command']}` (each duration {result.get('repeats', 1)} times, interleaved, the fastest kept):\n",
        "| simulated [s] | wall [s] | CPU [s] | real-time factor | outputs [s] | replay.html [MB] |",
        "|---|---|---|---|---|---|",
    ]
    for r in slope["runs"]:
        outs = ", ".join(f"{t:.2f}" for t in r["outputs_s"]) or "-"
        size = ", ".join(f"{m:.1f}" for m in r["replay_mb"]) or "-"
        cpu = r.get("cpu_s", float("nan"))
        lines.append(
            f"| {r['duration']:g} | {r['wall_s']:.2f} | {cpu:.2f} | {r['duration'] / r['wall_s']:.1f} | {outs} | "
            f"{size} |"
        )
    lines.append(
        f"\nReal-time factor by the slope: **{_factor(slope['slope_rtf'])}** ("
        + (f"fixed cost {slope['fixed_s']:.2f} s per run" if slope["fixed_s"] is not None
           else "none: the longer run was not slower")
        + "); by CPU time (user + system of the processes the command waited "
        "for: the figure workers and their fork server are not among them, so where they ran this is an upper "
        f"bound): {_factor(slope.get('cpu_slope_rtf'))}.\n"
    )
    d = result.get("default_run")
    if d:
        lines.append(
            f"`{d['command']}` (two 30 s runs with outputs, the comparison's table and figures): "
            f"**{d['wall_s']:.2f} s**, {d['speed']:.1f}x the 60 s simulated ({d.get('cpu_s', float('nan')):.2f} s "
            "CPU); outputs per run " + ", ".join(f"{t:.2f} s" for t in d["outputs_s"]) + ".\n"
        )
    lines.append(
        f'Start-up: `python -c "import uvms_wbc"` {s["import_process_s"]:.2f} s, `uvms-wbc --help` '
        f"{s['help_process_s']:.2f} s (processes, best of three); in a fresh process `import uvms_wbc` "
        f"{s['import_s']:.2f} s, the simulator's imports {s['sim_imports_s']:.2f} s, "
        f"`Simulation(moving-contact, cwbc)` {s['setup_s']:.2f} s.\n"
    )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m uvms_wbc.bench.user_runs [--quick] [--json PATH]``: print this section of the report."""
    parser = argparse.ArgumentParser(
        prog="python -m uvms_wbc.bench.user_runs",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--quick", action="store_true", help="2 s and 6 s runs, no default run")
    parser.add_argument("--repeats", type=int, default=None, help="runs of each duration, the fastest kept (3)")
    parser.add_argument("--json", default=None, help="also write the measurements to this JSON file")
    parser.add_argument("--root", default=None, help="time the uvms_wbc package in this folder (default: this one)")
    args = parser.parse_args(argv)
    if args.root:
        global ROOT
        ROOT = str(Path(args.root).resolve())
    result = run_user_runs(args.quick, args.repeats)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))
    print(format_section(result))
    for g in goals(result):
        print(f"{g['goal']}: {g['measured']:.1f}x ({'met' if g['met'] else 'MISSED'}; {g['detail']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
