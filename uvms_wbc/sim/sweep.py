"""Sweeps and Monte Carlo studies: one scenario run over the product of overridden keys, seeds and controllers
(or gain cases) on a dask.distributed cluster, each finished case on disk at once, one table at the end.

    uvms-wbc sweep transition --seeds 1-50                                   # Monte Carlo over seeds
    uvms-wbc sweep transition --set plant.force_filter_hz=0.4,5 --set tasks.L_f.row=a_n,tool --seeds 1,2
    uvms-wbc sweep transition --seeds 1-100 --scheduler tcp://scheduler-host:8786

Each combination of values is applied to the scenario's TOML text with
:func:`~uvms_wbc.sim.scenario.overrides.with_overrides`, so a misspelled key or a bad value is refused before
anything runs. The cases go to the cluster in tasks (:func:`run_chunk`): one case each when a case runs for a
second or more, several in a row when they are short (:func:`chunk_size`: dask's few milliseconds per task stay
under 1 % of a task); each case's row reaches the client as that case finishes, and the client writes it to
``cases.jsonl`` at once (:mod:`uvms_wbc.sim.sweep_store`), so the same command run again skips what is there.
A worker keeps the robot it loaded for the next cases (:mod:`uvms_wbc.sim.case_setup`). A worker that dies
mid-task loses that task's unfinished cases only: the scheduler runs the task again elsewhere.
No run folders are written: a case worth keeping is one ``uvms-wbc run --set ... --seed N`` away.

A sweep given ``quantities`` (a top-level function of a :class:`~uvms_wbc.sim.simulator.RunResult`, so that it
goes to the workers by reference) also keeps what it returns for each finished run, a dict of numbers, under
the case's ``quantities``; a case recorded without them runs again (``uvms-wbc claims`` reads its per-run
quantities this way).
"""

from __future__ import annotations

import itertools
import math
import queue
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uvms_wbc import strict_json
from uvms_wbc.control.modes import MODES
from uvms_wbc.exceptions import ParameterError, UvmsWbcError
from uvms_wbc.sim.case_setup import cached_robot
from uvms_wbc.sim.experiments import cases
from uvms_wbc.sim.scenario import Scenario, with_overrides
from uvms_wbc.sim.simulator import RunResult, Simulation
from uvms_wbc.sim.sweep_stats import format_value, stack_metrics
from uvms_wbc.sim.sweep_store import CaseStore, case_key, finished, scenario_hash

METRICS = ("rmse", "settling_time", "settling_time_smoothed", "overshoot", "rise_time", "settled_at")
ROW_METRICS = (*METRICS, "force_mean_last_2s")
"""The force numbers of one case of a stack with a force task: the contact-force metrics from the insertion of
L_f and the mean of the last 2 s (every case also has its stack's: :func:`~uvms_wbc.sim.sweep_stats.stack_metrics`)."""
Quantities = Callable[[RunResult], dict[str, float]]
"""Per-run numbers computed on a worker from a finished run's arrays and metrics (see the module doc)."""
RETRIES = 1
"""Extra tries of a case that raised an unexpected exception on its worker (see :func:`run_chunk`)."""
TASK_TARGET_S = 1.0
"""[s] the least estimated run time of one task of several cases (see :func:`chunk_size`; our choice)."""
WALL_PER_SIMULATED_S = 0.04
"""[s per simulated s] a case's estimated run time: the closed loop at 25x real time (benchmarks/RESULTS.md)."""
TASKS_PER_WORKER = 4
"""Tasks per worker at least, so that the last round of a sweep keeps every worker busy (our choice)."""
POLL_S = 0.05
"""[s] how often the client looks at its tasks between two cases' rows (a result with no event for a case)."""


@dataclass(frozen=True)
class SweepCase:
    """One run of a sweep: the overridden values, seed, label (controller or gain case), and its key."""

    overrides: dict[str, Any]
    seed: int
    label: str
    controller: str
    scenario: Scenario
    key: str

    def describe(self) -> dict[str, Any]:
        """What a row of the table says about the case itself."""
        return {**self.overrides, "seed": self.seed, "label": self.label, "controller": self.controller}


def sweep_cases(scenario: Scenario, grid: Mapping[str, Sequence] | None = None, seeds: Sequence[int] | None = None,
                controllers: Sequence[str] | None = None, duration: float | None = None) -> list[SweepCase]:
    """Every case of the sweep, in order (values, then seeds, then labels). ``grid``: dotted scenario key -> the
    values to try (none: the scenario as it is); ``seeds`` default to the scenario's own; ``controllers`` to its
    ``compare`` list (a gain study runs its gain cases instead)."""
    grid = dict(grid or {})
    if any(len(values) == 0 for values in grid.values()):
        raise ParameterError("every swept key needs at least one value")
    if seeds is not None and len(set(seeds)) != len(seeds):
        raise ParameterError("--seeds: a seed appears twice")
    unknown = [c for c in controllers or () if c not in MODES]
    if unknown or (controllers is not None and not controllers):
        raise ParameterError(f"--controllers: {', '.join(map(repr, unknown)) or 'none given'}: expected a "
                             f"comma-separated list of {', '.join(MODES)}")
    digest = scenario_hash(scenario)
    out = []
    for combo in itertools.product(*grid.values()):
        overrides = dict(zip(grid, combo, strict=True))
        sc = with_overrides(scenario, overrides)
        for seed in seeds if seeds else (sc.seed,):
            for label, (case, controller) in cases(sc, tuple(controllers) if controllers else None).items():
                out.append(SweepCase(overrides, int(seed), label, controller, case,
                                     case_key(digest, overrides, int(seed), label, duration)))
    return out


def run_case(scenario: Scenario, controller: str, seed: int, duration: float | None,
             quantities: Quantities | None = None) -> dict[str, Any]:
    """One case's metrics and status (the task a worker runs; top level so that it pickles by reference).

    The robot is this process's for the scenario's ``[model]`` (:func:`~uvms_wbc.sim.case_setup.cached_robot`:
    loaded once, every per-case part built fresh, so the run is the one a fresh process makes).
    ``status`` is ``done`` for a run to its end, ``failed`` for one that stopped early or could not start
    (``stop_reason`` says why; the metrics of a stopped run cover what it ran). Other exceptions propagate to the
    client, which records them as failed too. With ``quantities``, the row also holds ``quantities(result)``
    of a run that ended (``{}`` for one that did not)."""
    t0 = time.perf_counter()
    metrics: dict = {}
    extra: dict[str, float] = {}
    try:
        sim = Simulation(scenario, controller, seed, duration, robot=cached_robot(scenario))
        try:
            result = sim.run()
            metrics = result.metrics
            status, reason = "done", ""
            if quantities is not None:
                extra = dict(quantities(result))
        finally:
            metrics = metrics or getattr(sim, "metrics", {})
    except UvmsWbcError as exc:
        status, reason = "failed", f"{type(exc).__name__}: {exc}"
    row: dict[str, Any] = {}
    if has_force_task(scenario):
        force = metrics.get("force", {})
        row.update({k: force.get(k, float("nan")) for k in METRICS})
        row["force_mean_last_2s"] = metrics.get("force_mean_last_2s", float("nan"))
    values, labels = stack_metrics(metrics)         # every stack's: tasks, levels, events, vehicle, thrusters
    row.update(values)
    row["labels"] = labels
    row["complete"] = bool(metrics.get("complete", False)) and status == "done"
    row["stop_reason"] = reason
    row["status"] = status
    row["case_wall_s"] = time.perf_counter() - t0
    if quantities is not None:
        row["quantities"] = extra
    return row


def has_force_task(scenario: Scenario) -> bool:
    """Whether the scenario's stack uses a normal-force task (then its cases carry the force metrics)."""
    return bool(scenario.tasks_of_type("normal_force"))


def sweep_metrics(scenario: Scenario, rows: Sequence[dict]) -> list[str]:
    """The metrics of a sweep's table: the force's (:data:`ROW_METRICS`) where the stack has a force task, then
    every per-stack metric a case gave (:func:`~uvms_wbc.sim.sweep_stats.stack_metrics`), in first-seen order."""
    force = list(ROW_METRICS) if has_force_task(scenario) else []
    seen = dict.fromkeys(k for r in rows for k in r.get("labels") or {})
    return force + [k for k in seen if k not in force]


def _failed_row(reason: str) -> dict[str, Any]:
    return {**dict.fromkeys(ROW_METRICS, float("nan")), "complete": False, "stop_reason": reason,
            "status": "failed", "case_wall_s": float("nan")}


class Progress:
    """Counts of done, failed and skipped cases, drawn as one tqdm bar over the cases (or not at all)."""

    def __init__(self, total: int, skipped: int, label: str, show: bool):
        self.counts = {"done": 0, "failed": 0, "skipped": skipped}
        self.bar = None
        if show:
            from tqdm import tqdm

            # disable=None: no bar where stderr is not a terminal (a log keeps every redraw as a line)
            self.bar = tqdm(total=total, initial=skipped, desc=label, unit="case", leave=True, disable=None)
            self.bar.set_postfix(self.counts)

    def add(self, status: str) -> None:
        """Count one case as ``status`` (``done``, ``failed`` or ``skipped``) and move the bar on."""
        self.counts[status] += 1
        if self.bar is not None:
            self.bar.set_postfix(self.counts, refresh=False)
            self.bar.update()

    def close(self) -> None:
        """Close the bar (it stays on screen with the final counts)."""
        if self.bar is not None:
            self.bar.close()


def run_sweep(scenario: Scenario, grid: Mapping[str, Sequence] | None = None, *,
              seeds: Sequence[int] | None = None, controllers: Sequence[str] | None = None,
              duration: float | None = None, out_dir: str | Path, client: Any = None,
              scheduler: str | None = None, jobs: int | None = None, progress: bool = False,
              retry_failed: bool = False, say: Callable[[str], None] | None = None,
              quantities: Quantities | None = None) -> dict:
    """Run every case not yet in ``out_dir/cases.jsonl``, appending each as it finishes; return the table
    (:func:`sweep_table`) and write it (:func:`write_sweep`). ``quantities``: see the module doc (a case
    recorded without them is run again).

    The cases go to ``client`` (a :class:`distributed.Client`) if given, else to the scheduler at ``scheduler``,
    else to a local cluster of ``jobs`` worker processes (default: the cores). ``say`` gets the lines worth
    printing (cases skipped, the dashboard's address). A ``KeyboardInterrupt`` cancels the cases in flight and
    propagates; what finished is on disk."""
    from uvms_wbc.sim.cluster import check_workers, dashboard_link, open_client
    from uvms_wbc.sim.warm_up import import_in_background

    out = Path(out_dir)
    store = CaseStore(out)
    runs = sweep_cases(scenario, grid, seeds, controllers, duration)
    records = store.load()
    skip = finished(records, [c.key for c in runs], retry_failed)
    if quantities is not None:
        skip = {k for k in skip if "quantities" in records[k] or records[k].get("status") != "done"}
    todo = [c for c in runs if c.key not in skip]
    say = say or (lambda _line: None)
    if skip:
        say(f"sweep: {len(skip)} of {len(runs)} cases already in {store.path}: skipped")
    if todo:
        import_in_background(("uvms_wbc.sim.sweep_stats",))      # the table's, needed once the cases are in
        with nullcontext(client) if client is not None else open_client(scheduler, jobs) as using:
            link = dashboard_link(using, local=scheduler is None) if client is None else None
            if link:
                say(f"sweep: dashboard at {link}")
            if check_workers(using, local=client is None and scheduler is None) == 0:
                say("sweep: the scheduler has no workers yet: the cases wait for `dask worker` to join")
            bar = Progress(len(runs), len(skip), f"sweep {scenario.name}", progress)
            try:
                submit_and_collect(using, todo, duration, store, bar, quantities)
            finally:
                bar.close()
        records = store.load()
    table = sweep_table(scenario, list(grid or {}), runs, records)
    table["counts"]["skipped"] = len(skip)
    write_sweep(table, out)
    return table


def chunk_size(todo: Sequence[SweepCase], duration: float | None, workers: int) -> int:
    """Cases per task: enough that a task's estimated run time is at least :data:`TASK_TARGET_S` (dask's cost per
    task, a few ms, then stays under 1 % of it), few enough that each worker still gets
    :data:`TASKS_PER_WORKER` tasks (the last round stays balanced). A 30 s case is a task of its own."""
    if not todo:
        return 1
    simulated = sum(duration if duration is not None else c.scenario.duration for c in todo) / len(todo)
    by_cost = math.ceil(TASK_TARGET_S / max(WALL_PER_SIMULATED_S * simulated, 1e-6))
    by_balance = len(todo) // (max(workers, 1) * TASKS_PER_WORKER)
    return max(1, min(by_cost, by_balance))


def run_chunk(cases: Sequence[tuple[str, Scenario, str, int]], duration: float | None,
              quantities: Quantities | None, topic: str | None) -> dict[str, dict[str, Any]]:
    """Several cases in a row on one worker (the task of :func:`submit_and_collect`): ``(key, scenario,
    controller, seed)`` each, its row (:func:`run_case`) sent to the client on ``topic`` as it finishes (a
    distributed event) and all of them returned by key. A case that raises something other than a named error
    is tried :data:`RETRIES` more times, then its row says it failed and why."""
    log = None
    if topic is not None:
        from distributed import get_worker

        log = get_worker().log_event
    rows = {}
    for key, scenario, controller, seed in cases:
        for _ in range(RETRIES + 1):
            try:
                row = run_case(scenario, controller, seed, duration, quantities)
                break
            except Exception as exc:  # a bug in the case: once more, then recorded as failed
                row = _failed_row(f"{type(exc).__name__}: {exc}")
        rows[key] = row
        if log is not None:
            try:
                log(topic, {"key": key, "row": row})
            except TypeError:  # a value msgpack cannot carry (a numpy integer quantity): the result brings it
                pass
    return rows


def submit_and_collect(client: Any, todo: list[SweepCase], duration: float | None, store: CaseStore,
                       bar: Progress, quantities: Quantities | None = None) -> None:
    """The cases on ``client`` in tasks of :func:`chunk_size` cases (:func:`run_chunk`); each case's row appended
    to ``store`` the moment it arrives, from the task's event for it or else from the task's result."""
    tag = uuid.uuid4().hex[:8]
    topic = f"uvms-wbc-sweep-{tag}"
    size = chunk_size(todo, duration, sum(client.nthreads().values()))
    # A worker that dies mid-task is the scheduler's to handle: it runs the task again on another worker (up to
    # its `distributed.scheduler.allowed-failures`, 3 by default, then KilledWorker, recorded as failed); the
    # cases it had already sent are not recorded twice.
    arrived: queue.SimpleQueue = queue.SimpleQueue()
    remaining = {c.key: c for c in todo}
    futures: dict[Any, list[SweepCase]] = {}

    def record(key: str, row: dict[str, Any]) -> None:
        case = remaining.pop(key, None)
        if case is not None:
            store.append({"key": case.key, **case.describe(), **row})
            bar.add(row["status"])

    # subscribed before any task goes: the scheduler gets the two in this order, so it forwards every case's event
    client.subscribe_topic(topic, lambda event: arrived.put(event[1]))
    try:
        for i in range(0, len(todo), size):
            chunk = todo[i:i + size]
            first = chunk[0]
            name = f"{first.label}-seed{first.seed}-{first.key[:8]}" + (f"-{len(chunk)}" if len(chunk) > 1 else "")
            items = [(c.key, c.scenario, c.controller, c.seed) for c in chunk]
            futures[client.submit(run_chunk, items, duration, quantities, topic, key=f"{name}-{tag}")] = chunk
        pending = set(futures)
        while remaining:
            try:
                msg = arrived.get(timeout=POLL_S)
                record(msg["key"], msg["row"])
                continue
            except queue.Empty:
                pass
            for future in [f for f in pending if f.done()]:
                pending.discard(future)
                try:
                    rows = future.result()
                except Exception as exc:  # a worker that kept dying, or a task that could not run: its cases fail
                    rows = {c.key: _failed_row(f"{type(exc).__name__}: {exc}") for c in futures[future]}
                while not arrived.empty():  # the task's own events first, in the order its cases ran
                    msg = arrived.get()
                    record(msg["key"], msg["row"])
                for key, row in rows.items():
                    record(key, row)
                future.release()
    finally:
        client.unsubscribe_topic(topic)
        running = [f for f in futures if not f.done()]
        if running:  # interrupted: give the cluster its workers back
            client.cancel(running)


def sweep_table(scenario: Scenario, keys: list[str], runs: Sequence[SweepCase], records: Mapping[str, dict]) -> dict:
    """``{"scenario", "keys", "rows", "summary", "paired", "counts"}`` for the cases of ``runs`` found in
    ``records``, rows in the sweep's order; ``missing`` counts the cases not recorded (an interrupted sweep)."""
    from uvms_wbc.sim.sweep_stats import paired_ratios, summarize

    rows = []
    for case in runs:
        record = records.get(case.key)
        if record is not None:
            rows.append({**case.describe(), **{k: v for k, v in record.items()
                                               if k not in ("key", "labels", *case.describe())},
                         "labels": record.get("labels") or {}})
    done = sum(r["status"] == "done" for r in rows)
    counts = {"cases": len(runs), "done": done, "failed": len(rows) - done, "missing": len(runs) - len(rows)}
    metrics = sweep_metrics(scenario, rows)
    labels = {k: v for r in reversed(rows) for k, v in r.pop("labels").items()}
    return {"scenario": scenario.name, "keys": keys, "rows": rows, "counts": counts, "metrics": metrics,
            "labels": labels, "force": has_force_task(scenario),
            "summary": summarize(rows, keys, metrics), "paired": paired_ratios(rows, keys, metrics)}


def _cell(x) -> str:
    """Numbers as the compare table writes them; a swept string, integer or array as it is."""
    return format_value(x) if isinstance(x, float) else str(x)


def format_cases(table: dict) -> str:
    """The sweep's cases as a Markdown table, one row per case."""
    from uvms_wbc.sim.sweep_stats import metric_label

    keys = table["keys"]
    metrics = table.get("metrics", ROW_METRICS)
    head = [*keys, "seed", "run", *(metric_label(table, m) for m in metrics), "complete"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in table["rows"]:
        cells = [_cell(r[k]) for k in keys] + [str(r["seed"]), r["label"]]
        cells += [_cell(r.get(m, float("nan"))) for m in metrics]
        cells.append("yes" if r["complete"] else f"no: {r['stop_reason']}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def format_sweep(table: dict) -> str:
    """``sweep.md``: the summary over seeds, the paired ratios, then every case."""
    from uvms_wbc.sim.sweep_stats import format_paired, format_summary

    c = table["counts"]
    what = ("contact-force metrics from the insertion of L_f (true force), then every stack's"
            if table.get("force", True) else "every stack's metrics")
    head = (f"Sweep of `{table['scenario']}`: {what} (tasks' errors and settling times, levels' residuals, "
            f"events' command jumps, vehicle attitude, thrusters); {c['cases']} cases: {c['done']} done, "
            f"{c['failed']} failed"
            + (f", {c['missing']} not run yet" if c["missing"] else "") + ".")
    parts = [head, "", format_summary(table), format_paired(table), "### Every case", "", format_cases(table)]
    return "\n".join(p for p in parts if p is not None)


def write_sweep(table: dict, out_dir: str | Path) -> Path:
    """``sweep.json`` and ``sweep.md`` in ``out_dir`` (created); returns the folder. The box plots are
    :func:`uvms_wbc.viz.sweep_plots.plot_sweep` (``uvms-wbc sweep`` draws them)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(strict_json.dumps(table, indent=2))
    (out / "sweep.md").write_text(format_sweep(table))
    return out
