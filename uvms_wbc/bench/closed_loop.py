"""The closed loop: real-time factor and time split by stage of each paper scenario, and peak memory.

Each scenario runs once, in a child process (``python -m uvms_wbc.bench.closed_loop SCENARIO``), as
``uvms-wbc run SCENARIO`` would run it (its default controller, seed and duration, writing its run file
``run.h5`` to a temporary folder), without the plots and the replay. The child prints the run's metrics as
JSON with its own final peak RSS; the parent also polls it from ``/proc`` (:mod:`.memory`). A child started with
``--setup-only`` builds the same simulation and stops before the loop: the memory of imports and models.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from typing import Any

from uvms_wbc.bench.memory import own_peak_rss_bytes, run_measured

SCENARIOS = ("fixed-contact", "moving-contact", "gain-study", "transition")
STAGES = ("model", "solver", "controller", "integration", "sensor", "record")
"""The simulator's timers (:attr:`uvms_wbc.sim.simulator.Simulation.timing`): observation, task levels and
whole-body solve (100 Hz, Python); velocity controller with allocation, plant dynamics with contact and step,
force sensor (1 kHz, compiled); the rows and the bounds check (100 Hz, Python). ``other``: the rest of the loop."""
"""The paper's scenarios (Secs. 5.1 to 5.4); ``moving-contact`` is Sec. 5.2."""
SEC_5_2 = "moving-contact"


def run_scenario(name: str, duration: float | None = None, *, setup_only: bool = False,
                 timeout_s: float = 900.0) -> dict[str, Any]:
    """Run scenario ``name`` in a child; return its metrics with ``peak_rss_mib`` and ``child_wall_s``."""
    args = ["-m", "uvms_wbc.bench.closed_loop", name]
    if duration is not None:
        args += ["--duration", repr(float(duration))]
    if setup_only:
        args.append("--setup-only")
    child = run_measured(args, timeout_s=timeout_s)
    out: dict[str, Any] = {"scenario": name, "peak_rss_mib": child.peak_rss_mib, "child_wall_s": child.wall_s,
                           "returncode": child.returncode}
    lines = [ln for ln in child.stdout.splitlines() if ln.startswith("{")]
    if child.returncode != 0 or not lines:
        out["error"] = (child.stderr.strip().splitlines() or ["no output"])[-1]
        return out
    out.update(json.loads(lines[-1]))
    own = out.pop("own_peak_rss_bytes", 0) or 0
    out["peak_rss_mib"] = max(child.peak_rss_bytes, own) / 2**20
    return out


def stage_split(metrics: dict[str, Any]) -> dict[str, float]:
    """Share of the loop's wall time per stage (the simulator's timers, plus ``other`` for the rest)."""
    wall = float(metrics.get("wall_time") or 0.0)
    timing = {k: float(v) for k, v in (metrics.get("timing") or {}).items() if float(v) > 0.0}
    if wall <= 0.0:
        return {}
    split = {k: v / wall for k, v in timing.items()}
    split["other"] = max(0.0, 1.0 - sum(split.values()))
    return split


def stage_us_per_ms(metrics: dict[str, Any]) -> dict[str, float]:
    """Wall time per simulated millisecond [us] by stage (``other``: the loop's time outside the timers)."""
    simulated_ms = 1e3 * float(metrics.get("duration") or 0.0)
    wall = float(metrics.get("wall_time") or 0.0)
    if simulated_ms <= 0.0 or wall <= 0.0:
        return {}
    timing = {k: float(v) for k, v in (metrics.get("timing") or {}).items()}
    out = {k: 1e6 * v / simulated_ms for k, v in timing.items()}
    out["other"] = max(0.0, 1e6 * (wall - sum(timing.values())) / simulated_ms)
    return out


def run_closed_loop(quick: bool, quick_duration: float = 3.0) -> dict[str, Any]:
    """Every paper scenario once (``quick``: ``quick_duration`` s each), and the setup-only memory baseline."""
    runs = {}
    for name in SCENARIOS:
        m = run_scenario(name, quick_duration if quick else None)
        if "wall_time" in m:
            m["stage_split"] = stage_split(m)
            m["stage_us_per_ms"] = stage_us_per_ms(m)
        runs[name] = m
    baseline = run_scenario(SEC_5_2, setup_only=True)
    return {"quick": quick, "duration_note": f"{quick_duration:g} s of each scenario (quick run)" if quick
            else "each scenario's full duration", "runs": runs,
            "memory": {"scenario": SEC_5_2, "peak_rss_mib": runs[SEC_5_2].get("peak_rss_mib"),
                       "setup_only_peak_rss_mib": baseline.get("peak_rss_mib"),
                       "simulated_s": runs[SEC_5_2].get("duration")}}


def _child(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m uvms_wbc.bench.closed_loop")
    p.add_argument("scenario")
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--setup-only", action="store_true")
    a = p.parse_args(argv)
    from uvms_wbc.sim.scenario import load_scenario
    from uvms_wbc.sim.simulator import Simulation, SimulationError

    sc = load_scenario(a.scenario)
    sim = Simulation(sc, duration=a.duration)
    if a.setup_only:
        print(json.dumps({"setup_only": True, "own_peak_rss_bytes": own_peak_rss_bytes()}))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        try:
            sim.run(out_dir=tmp)
        except SimulationError:
            pass  # the metrics say it stopped, and why
    m = dict(sim.metrics)
    m.pop("events", None)
    m["own_peak_rss_bytes"] = own_peak_rss_bytes()
    print(json.dumps(m, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(_child())
