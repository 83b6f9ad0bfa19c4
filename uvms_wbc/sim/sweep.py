"""Parameter sweeps: one scenario run over the product of overridden keys, seeds and controllers (or gain
cases), in parallel processes, with one table of the contact-force metrics.

    uvms-wbc sweep transition --set plant.force_filter_hz=0.4,5 --set tasks.L_f.row=a_n,tool --seeds 1,2

Each combination of values is applied to the scenario's TOML text with
:func:`~uvms_wbc.sim.scenario.with_overrides`, so a misspelled key or a bad value is refused before anything
runs. No run folders are written: a case worth keeping is one ``uvms-wbc run --set ...`` away.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from pathlib import Path

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.sim.experiments import cases, format_number
from uvms_wbc.sim.scenario import Scenario, with_overrides
from uvms_wbc.sim.simulator import Simulation, SimulationError

METRICS = ("rmse", "settling_time", "settling_time_smoothed", "overshoot", "rise_time", "settled_at")


def sweep_runs(scenario: Scenario, grid: Mapping[str, Sequence], seeds: Sequence[int] | None = None,
               controllers: Sequence[str] | None = None) -> list[dict]:
    """Every run of the sweep, in order: ``{"overrides", "seed", "label", "controller", "scenario"}``.
    ``grid``: dotted scenario key -> the values to try; ``seeds`` default to the scenario's own."""
    if any(len(values) == 0 for values in grid.values()):
        raise ParameterError("every swept key needs at least one value")
    runs = []
    for combo in itertools.product(*grid.values()):
        overrides = dict(zip(grid, combo, strict=True))
        sc = with_overrides(scenario, overrides)
        for seed in seeds or (sc.seed,):
            for label, (case, controller) in cases(sc, tuple(controllers) if controllers else None).items():
                runs.append({"overrides": overrides, "seed": int(seed), "label": label, "controller": controller,
                             "scenario": case})
    return runs


def _run(job: tuple[Scenario, str, int, float | None]) -> dict:
    """One run's force metrics (a worker of :func:`run_sweep`; top level so that processes can take it)."""
    scenario, controller, seed, duration = job
    sim = Simulation(scenario, controller=controller, seed=seed, duration=duration)
    try:
        result = sim.run()
        metrics, stop = result.metrics, ""
    except SimulationError as exc:
        metrics, stop = sim.metrics, str(exc)
    force = metrics.get("force", {})
    row = {k: force.get(k, float("nan")) for k in METRICS}
    row["force_mean_last_2s"] = metrics.get("force_mean_last_2s", float("nan"))
    row["complete"] = bool(metrics.get("complete", False))
    row["stop_reason"] = stop
    return row


def run_sweep(scenario: Scenario, grid: Mapping[str, Sequence], *, seeds: Sequence[int] | None = None,
              controllers: Sequence[str] | None = None, duration: float | None = None, jobs: int = 1,
              progress: bool = False) -> dict:
    """Run the sweep (``jobs`` processes; 1 = in this process) and return its table:
    ``{"scenario", "keys", "rows": [{overrides..., "seed", "label", "controller", metrics...}]}``."""
    if int(jobs) < 1:
        raise ParameterError(f"jobs must be >= 1, got {jobs}")
    runs = sweep_runs(scenario, grid, seeds, controllers)
    work = [(r["scenario"], r["controller"], r["seed"], duration) for r in runs]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(work), desc=f"sweep {scenario.name}", unit="run", leave=False)
    results = []
    with ProcessPoolExecutor(max_workers=int(jobs)) if int(jobs) > 1 else nullcontext() as pool:
        for row in (pool.map if pool is not None else map)(_run, work):
            results.append(row)
            if bar is not None:
                bar.update()
    if bar is not None:
        bar.close()
    rows = [{**r["overrides"], "seed": r["seed"], "label": r["label"], "controller": r["controller"], **m}
            for r, m in zip(runs, results, strict=True)]
    return {"scenario": scenario.name, "keys": list(grid), "rows": rows}


def _cell(x) -> str:
    """Numbers as the compare table writes them; a swept string, integer or array as it is."""
    return format_number(x) if isinstance(x, float) else str(x)


def format_sweep(table: dict) -> str:
    """The sweep as a Markdown table, one row per run."""
    keys = table["keys"]
    head = [*keys, "seed", "run", "RMSE (N)", "ST (s)", "ST, 1 s mean (s)", "OS (N)", "rise to 90 % (s)",
            "settled at (s)", "mean f, last 2 s (N)", "complete"]
    lines = [f"Sweep of `{table['scenario']}`: contact-force metrics from the insertion of L_f (true force)", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in table["rows"]:
        cells = [_cell(r[k]) for k in keys] + [str(r["seed"]), r["label"]]
        cells += [_cell(r[k]) for k in (*METRICS, "force_mean_last_2s")]
        cells.append("yes" if r["complete"] else f"no: {r['stop_reason']}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_sweep(table: dict, out_dir: str | Path) -> Path:
    """``sweep.json`` and ``sweep.md`` in ``out_dir`` (created); returns the folder."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(json.dumps(table, indent=2))
    (out / "sweep.md").write_text(format_sweep(table))
    return out
