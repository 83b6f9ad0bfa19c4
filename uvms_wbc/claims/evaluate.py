"""The claims over seeds: the sweeps they read (run, or read back from their ``cases.jsonl``), each claim's value
with its 95 % interval and verdict, and the report (``claims.md``, ``claims.json``).

    results = evaluate_claims(CLAIMS, seeds=range(1, 51), out_dir="runs/claims", jobs=2)

Each scenario a claim needs is swept once over the seeds (``OUT/sweeps/<scenario>/cases.jsonl``), every run
keeping its quantities (:func:`uvms_wbc.claims.quantities.run_quantities`); the same call again skips the runs
on disk, as ``uvms-wbc sweep`` does.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from uvms_wbc import strict_json
from uvms_wbc.claims.quantities import VERSION, run_quantities
from uvms_wbc.claims.statements import Claim, Runs
from uvms_wbc.claims.stats import FAILS, HOLDS, NO_DATA, SUMMARIES, UNDECIDED, verdict
from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.sim.scenario import Scenario, load_scenario, with_overrides
from uvms_wbc.sim.sweep import run_sweep, sweep_cases
from uvms_wbc.sim.sweep_store import CaseStore, finished

SWEEPS = "sweeps"
"""The subfolder of a claims folder that holds one sweep folder per scenario."""
_ORDER = {FAILS: 0, UNDECIDED: 1, NO_DATA: 2, HOLDS: 3}


class StaleQuantities(UvmsWbcError):
    """Runs on disk whose quantities follow older definitions (:data:`uvms_wbc.claims.quantities.VERSION`)."""


def runs_from_rows(rows: Iterable[Mapping[str, Any]]) -> dict[str, dict[int, dict[str, float]]]:
    """A sweep's rows as a claim's input: label -> seed -> quantities, for the runs that ended with them. Raises
    :class:`StaleQuantities` for quantities of another :data:`~uvms_wbc.claims.quantities.VERSION`."""
    out: dict[str, dict[int, dict[str, float]]] = {}
    for r in rows:
        if r.get("status") == "done" and r.get("quantities"):
            q = dict(r["quantities"])
            if q.get("version") != VERSION:
                raise StaleQuantities(f"a run on disk (seed {r['seed']}, {r['label']}) has quantities of version "
                                      f"{q.get('version')}, these claims read version {VERSION}: use another --out "
                                      "or remove its sweeps/ folder")
            out.setdefault(r["label"], {})[int(r["seed"])] = q
    return out


def pending(scenario: Scenario, grid: Mapping[str, Sequence] | None, seeds: Sequence[int],
            controllers: Sequence[str] | None, out_dir: Path, duration: float | None = None) -> int:
    """How many cases of this sweep are not yet on disk with their quantities (what :func:`run_sweep` would run)."""
    runs = sweep_cases(scenario, grid, seeds, controllers, duration)
    records = CaseStore(out_dir).load()
    done = finished(records, [c.key for c in runs])
    return sum(c.key not in done or (records[c.key].get("status") == "done" and "quantities" not in records[c.key])
               for c in runs)


class LazyClient:
    """A dask client made the first time a sweep needs one (none if every case is on disk): ``client`` if given,
    else one of the scheduler at ``scheduler``, else of a local cluster of ``jobs`` workers; what it made is
    closed with the ``with`` block."""

    def __init__(self, jobs: int | None = None, scheduler: str | None = None, client: Any = None):
        self.jobs, self.scheduler = jobs, scheduler
        self._stack = ExitStack()
        self._client = client

    def __enter__(self) -> LazyClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def get(self) -> Any:
        """The client, started now if it is not yet."""
        if self._client is None:
            from uvms_wbc.sim.cluster import open_client

            self._client = self._stack.enter_context(open_client(self.scheduler, self.jobs))
        return self._client


def sweep_runs(scenario: Scenario, labels: Sequence[str], seeds: Sequence[int], out_dir: Path, client: LazyClient,
               grid: Mapping[str, Sequence] | None = None, duration: float | None = None, progress: bool = False,
               say: Callable[[str], None] | None = None) -> dict:
    """Sweep ``scenario`` over ``seeds`` (and ``grid``) with the quantities kept, into ``out_dir``; returns the
    sweep's table (:func:`uvms_wbc.sim.sweep.run_sweep`). ``labels``: the controllers (a gain study runs its
    cases); ``duration`` [s]: the simulated time (None: the scenario's)."""
    controllers = None if scenario.study is not None else list(labels)
    todo = pending(scenario, grid, seeds, controllers, out_dir, duration)
    return run_sweep(scenario, grid, seeds=list(seeds), controllers=controllers, duration=duration,
                     out_dir=out_dir, client=client.get() if todo else None, progress=progress, say=say,
                     quantities=run_quantities)


def _summarise(summary: str, values: Sequence[float]) -> dict[str, Any]:
    value, ci = SUMMARIES[summary](values)
    n = sum(not math.isnan(v) for v in values)
    return {"value": value, "ci95": ci, "n": n}


def evaluate(claim: Claim, runs: Runs) -> dict[str, Any]:
    """One claim on the runs of its scenario: the value and interval it is judged on, its verdict, each group's
    (a claim on "both" runs judges each; the worst is reported), and the extra numbers."""
    groups = []
    for group, values in claim.samples(runs).items():
        entry = {"group": group, **_summarise(claim.summary, values)}
        entry["verdict"] = verdict(entry["ci95"], claim.test, claim.threshold)
        groups.append(entry)
    worst = min(groups, key=lambda g: (_ORDER[g["verdict"]], _margin(g, claim))) if groups else None
    also = []
    for extra in claim.also:
        samples = extra.samples(runs)
        for group, values in samples.items():
            also.append({"label": extra.label + (f" ({group})" if len(samples) > 1 else ""), "unit": extra.unit,
                         "summary": extra.summary, **_summarise(extra.summary, values)})
    return {"name": claim.name, "section": claim.section, "scenario": claim.scenario, "words": claim.words,
            "statement": claim.statement, "summary": claim.summary, "test": claim.test,
            "threshold": claim.threshold, "why": claim.why, "unit": claim.unit,
            "value": worst["value"] if worst else float("nan"), "ci95": worst["ci95"] if worst else None,
            "n": worst["n"] if worst else 0, "group": worst["group"] if worst else "",
            "verdict": worst["verdict"] if worst else NO_DATA, "groups": groups, "also": also}


def _margin(group: dict, claim: Claim) -> float:
    """How far a group's value is on the claim's side of the threshold (smaller: nearer to failing)."""
    v = group["value"]
    if v is None or math.isnan(v):
        return -math.inf
    if claim.test == "within":
        return claim.threshold - abs(v)
    return claim.threshold - v if claim.test == "<" else v - claim.threshold


def evaluate_claims(claims: Sequence[Claim], seeds: Sequence[int], out_dir: str | Path, *, jobs: int | None = None,
                    scheduler: str | None = None, client: Any = None, duration: float | None = None,
                    overrides: Mapping[str, Mapping[str, Any]] | None = None, progress: bool = False,
                    say: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Sweep every scenario ``claims`` need over ``seeds`` (skipping the runs on disk), judge each claim, and
    write ``claims.md`` and ``claims.json`` in ``out_dir``; return what ``claims.json`` holds. The cases run on
    ``client``, or the scheduler at ``scheduler``, or a local cluster of ``jobs`` workers; ``duration`` [s] and
    ``overrides`` (scenario -> dotted key -> value) change the runs (short runs for tests)."""
    out = Path(out_dir)
    t0 = time.perf_counter()
    scenarios = {c.scenario: c.labels for c in claims}
    runs: dict[str, Runs] = {}
    counts: dict[str, dict] = {}
    with LazyClient(jobs, scheduler, client) as client:
        for name, labels in scenarios.items():
            scenario = with_overrides(load_scenario(name), dict((overrides or {}).get(name, {})))
            table = sweep_runs(scenario, labels, seeds, out / SWEEPS / name, client, duration=duration,
                               progress=progress, say=say)
            runs[name] = runs_from_rows(table["rows"])
            counts[name] = dict(table["counts"])
    results = [evaluate(c, runs[c.scenario]) for c in claims]
    report = {"seeds": list(seeds), "sweeps": counts, "wall_s": time.perf_counter() - t0, "claims": results}
    write_claims(report, out)
    return report


# ---------------------------------------------------------------------------------------------- the report

def format_value(x: float | None, unit: str = "") -> str:
    """A value as the tables write it: 3 significant digits (``inf`` for a ratio over a time that never came)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    text = f"{x:.3g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.2e}"
    return f"{text} {unit}".strip()


def format_interval(ci: list[float] | None, unit: str = "") -> str:
    """``[low, high]`` or ``-``."""
    if ci is None:
        return "-"
    return f"[{format_value(ci[0])}, {format_value(ci[1])}]" + (f" {unit}" if unit else "")


def _test_text(r: Mapping[str, Any]) -> str:
    thr = format_value(r["threshold"], r["unit"])
    return f"within +-{thr}" if r["test"] == "within" else f"{r['test']} {thr}"


def format_claim_line(r: Mapping[str, Any]) -> str:
    """One claim as the command line prints it: name, verdict, value [interval] against the threshold, and the
    statement."""
    where = f" ({r['group']}, the nearer the threshold)" if r["group"] else ""
    return (f"{r['name']}: {r['verdict'].upper()}: {format_value(r['value'], r['unit'])} "
            f"{format_interval(r['ci95'])}{where}, claim {_test_text(r)}, n = {r['n']}\n"
            f"    {r['statement']}")


def format_claims(report: Mapping[str, Any]) -> str:
    """``claims.md``: the table of claims, then each claim with its threshold's reason and the extra numbers."""
    seeds = report["seeds"]
    res = report["claims"]
    tally = {v: sum(r["verdict"] == v for r in res) for v in (HOLDS, FAILS, UNDECIDED, NO_DATA)}
    lines = [f"Claims of the paper's Sec. 5 over {len(seeds)} seeds ({_seed_text(seeds)}): "
             + ", ".join(f"{n} {v}" for v, n in tally.items() if n) + ".", "",
             "| claim | the paper | statement | value [95 % CI] | holds if | verdict |", "|---|---|---|---|---|---|"]
    for r in res:
        where = f" ({r['group']}, the nearer the threshold)" if r["group"] else ""
        cells = [f"`{r['name']}`", r["words"], r["statement"],
                 f"{format_value(r['value'], r['unit'])} {format_interval(r['ci95'])}{where}, n = {r['n']}",
                 _test_text(r), f"**{r['verdict']}**"]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    lines += ["", "### Thresholds and the other numbers", ""]
    for r in res:
        lines.append(f"- `{r['name']}` ({r['summary']} over the seeds): {r['why']}.")
        if len(r["groups"]) > 1:
            lines.append("  Each: " + "; ".join(
                f"{g['group']} {format_value(g['value'], r['unit'])} {format_interval(g['ci95'])} ({g['verdict']})"
                for g in r["groups"]) + ".")
        for a in r["also"]:
            lines.append(f"  {a['label']}: {format_value(a['value'], a['unit'])} {format_interval(a['ci95'])} "
                         f"({a['summary']}, n = {a['n']}).")
    counts = report.get("sweeps", {})
    if counts:
        lines += ["", "Runs: " + "; ".join(f"`{name}` {c['done']} done, {c['failed']} failed"
                                          + (f", {c['missing']} missing" if c.get("missing") else "")
                                          for name, c in counts.items()) + "."]
    return "\n".join(lines) + "\n"


def _cell(text: str) -> str:
    """A Markdown table cell: its own vertical bars escaped (|f - f*| is not a column)."""
    return text.replace("|", "\\|")


def _seed_text(seeds: Sequence[int]) -> str:
    s = sorted(seeds)
    if s and s == list(range(s[0], s[-1] + 1)) and len(s) > 2:
        return f"seeds {s[0]}-{s[-1]}"
    return "seeds " + ", ".join(map(str, s))


def write_claims(report: Mapping[str, Any], out_dir: str | Path) -> Path:
    """``claims.json`` and ``claims.md`` in ``out_dir`` (created); returns the folder."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "claims.json").write_text(strict_json.dumps(dict(report), indent=2))
    (out / "claims.md").write_text(format_claims(report))
    return out
