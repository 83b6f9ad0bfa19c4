"""Statistics of a sweep over seeds: per group of cases (the overridden values and the run label), each metric's
mean, standard deviation, 95 % interval, minimum and maximum; and paired ratios where the seeds match.

Methods (our choices; the paper reports single runs):

- ``std`` is the sample standard deviation (ddof = 1);
- ``ci95`` of a metric is Student's t interval for its mean, ``mean +- t(0.975, n - 1) s / sqrt(n)``: the
  seeds are independent draws of the noise and of the model error's signs, and the interval is for the
  *mean* over such draws (not a range that 95 % of single runs fall in; ``min`` and ``max`` show that spread);
- a paired ratio (e.g. HWBC's overshoot over CWBC's, one value per seed run by both) is summarised by its
  median, with a bootstrap percentile interval for the median (``scipy.stats.bootstrap``, 9999 resamples of
  the seeds, fixed random state so a table reproduces): a ratio is skewed and a ratio's mean is dominated by
  its smallest denominators, so the median and a distribution-free interval suit it better than t.

The metrics are the contact force's where the stack has a force task, and for every stack the per-task,
per-level and per-event numbers of :func:`stack_metrics`. Only cases that ran to their end count (a run that
stopped early is reported apart); a metric's ``n`` is the number of its finite values (a settling time that
never happened is NaN and not counted).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import stats

CONFIDENCE = 0.95
BOOTSTRAP_RESAMPLES = 9999
BOOTSTRAP_SEED = 0


def stack_metrics(metrics: dict) -> tuple[dict[str, float], dict[str, str]]:
    """The numbers a run's ``metrics.json`` (:func:`uvms_wbc.sim.run_metrics.run_metrics`) gives for every
    stack, flattened to one case's row, and each one's label with its unit:

    - ``tasks.<name>.rms_error``, ``.final_error`` (the task's error unit), ``.settling_time`` [s];
    - ``levels.<name>.max_residual`` (the level's units);
    - ``events.<i>.max_command_jump`` (m/s and rad/s, inf-norm), the i-th logged event;
    - ``vehicle.roll_range_deg``, ``vehicle.pitch_range_deg``: max - min over the run [deg];
    - ``thrusters.saturated_fraction``: the fraction of rows with a thruster at its limit.

    A value the run has not (None: never happened, or no rows) is NaN."""
    values: dict[str, float] = {}
    labels: dict[str, str] = {}

    def put(key: str, value: object, label: str) -> None:
        values[key] = float(value) if isinstance(value, int | float) and not isinstance(value, bool) else math.nan
        labels[key] = label

    for name, t in (metrics.get("tasks") or {}).items():
        unit = f" ({t['unit']})" if t.get("unit") else ""
        put(f"tasks.{name}.rms_error", t.get("rms_error"), f"{name}: RMS error{unit}")
        put(f"tasks.{name}.final_error", t.get("final_error"), f"{name}: final error{unit}")
        band = t.get("tolerance")
        within = f", band {band:g}{' ' + t['unit'] if t.get('unit') else ''}" if isinstance(band, float) else ""
        put(f"tasks.{name}.settling_time", t.get("settling_time"), f"{name}: ST (s{within})")
    for name, level in (metrics.get("levels") or {}).items():
        put(f"levels.{name}.max_residual", level.get("max_residual"), f"level {name}: largest residual")
    for i, event in enumerate(metrics.get("events") or ()):
        if "max_command_jump" in event:
            put(f"events.{i}.max_command_jump", event["max_command_jump"],
                f"event {i} ({event.get('what', '?')}): largest command jump (m/s, rad/s)")
    vehicle = metrics.get("vehicle") or {}
    for axis in ("roll", "pitch"):
        span = vehicle.get(f"{axis}_range_deg")
        width = span[1] - span[0] if isinstance(span, list) and len(span) == 2 and None not in span else None
        put(f"vehicle.{axis}_range_deg", width, f"vehicle {axis} range, max - min (deg)")
    if "thrusters" in metrics:
        put("thrusters.saturated_fraction", metrics["thrusters"].get("saturated_fraction"),
            "fraction of rows with a thruster at its limit")
    return values, labels


def metric_label(table: dict, metric: str) -> str:
    """How tables and figures name a metric: the label its rows gave, else the force metrics' names."""
    return (table.get("labels") or {}).get(metric) or METRIC_NAMES.get(metric, metric)


def t_interval(values: Sequence[float], confidence: float = CONFIDENCE) -> list[float] | None:
    """Student's t interval for the mean of ``values`` ([low, high]); None for fewer than two values."""
    x = np.asarray(values, float)
    if x.size < 2:
        return None
    half = stats.t.ppf(0.5 + confidence / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
    return [float(x.mean() - half), float(x.mean() + half)]


def median_interval(values: Sequence[float], confidence: float = CONFIDENCE) -> list[float] | None:
    """Bootstrap percentile interval for the median of ``values``; None for fewer than two values."""
    x = np.asarray(values, float)
    if x.size < 2:
        return None
    if np.all(x == x[0]):
        return [float(x[0]), float(x[0])]
    res = stats.bootstrap((x,), np.median, confidence_level=confidence, n_resamples=BOOTSTRAP_RESAMPLES,
                          method="percentile", random_state=np.random.default_rng(BOOTSTRAP_SEED))
    return [float(res.confidence_interval.low), float(res.confidence_interval.high)]


def describe(values: Sequence[float]) -> dict[str, Any]:
    """``n``, ``mean``, ``std``, ``ci95``, ``min``, ``max`` of the finite ``values`` (None where undefined)."""
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], float)
    if x.size == 0:
        return {"n": 0, "mean": None, "std": None, "ci95": None, "min": None, "max": None}
    return {"n": int(x.size), "mean": float(x.mean()), "std": float(x.std(ddof=1)) if x.size > 1 else None,
            "ci95": t_interval(x), "min": float(x.min()), "max": float(x.max())}


def _groups(rows: Sequence[dict], keys: Sequence[str]) -> dict[tuple, list[dict]]:
    """Rows by (overridden values..., label), in the order they first appear."""
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        out.setdefault((*(_hashable(r[k]) for k in keys), r["label"]), []).append(r)
    return out


def _hashable(x: Any) -> Any:
    return tuple(_hashable(v) for v in x) if isinstance(x, list) else x


def summarize(rows: Sequence[dict], keys: Sequence[str], metrics: Sequence[str]) -> list[dict]:
    """One entry per group: the overridden values, ``label``, ``controller``, ``n`` (cases done), ``failed``,
    ``seeds`` and, per metric, :func:`describe` of its values over the done cases."""
    out = []
    for group in _groups(rows, keys).values():
        done = [r for r in group if r["status"] == "done"]
        first = group[0]
        out.append({**{k: first[k] for k in keys}, "label": first["label"], "controller": first["controller"],
                    "n": len(done), "failed": len(group) - len(done), "seeds": [r["seed"] for r in done],
                    "metrics": {m: describe([r.get(m) for r in done]) for m in metrics}})
    return out


def paired_ratios(rows: Sequence[dict], keys: Sequence[str], metrics: Sequence[str]) -> list[dict]:
    """Per set of overridden values, each run label over the sweep's first (e.g. ``hwbc / cwbc``), metric by metric,
    on the seeds both ran to the end with finite values and a non-zero denominator: ``n``, ``median``,
    ``ci95`` (:func:`median_interval`), ``min``, ``max`` and ``per_seed`` ([seed, ratio] pairs)."""
    by_values: dict[tuple, dict[str, dict[int, dict]]] = {}
    for (*values, label), group in _groups(rows, keys).items():
        by_values.setdefault(tuple(values), {})[label] = {r["seed"]: r for r in group if r["status"] == "done"}
    order = list(dict.fromkeys(r["label"] for r in rows))
    out = []
    for values, labels in by_values.items():
        names = [name for name in order if name in labels]
        base = names[0]
        for other in names[1:]:
            common = sorted(set(labels[base]) & set(labels[other]))
            for m in metrics:
                pairs = [(s, labels[other][s].get(m), labels[base][s].get(m)) for s in common]
                per_seed = [[s, a / b] for s, a, b in pairs if _finite(a) and _finite(b) and b != 0]
                ratios = [r for _, r in per_seed]
                out.append({**dict(zip(keys, values, strict=True)), "numerator": other, "denominator": base,
                            "metric": m, "n": len(ratios),
                            "median": float(np.median(ratios)) if ratios else None,
                            "ci95": median_interval(ratios), "min": min(ratios, default=None),
                            "max": max(ratios, default=None), "per_seed": per_seed})
    return out


def _finite(x: Any) -> bool:
    return x is not None and math.isfinite(x)


METRIC_NAMES = {"rmse": "RMSE (N)", "settling_time": "ST (s)", "settling_time_smoothed": "ST, 1 s mean (s)",
                "overshoot": "OS (N)", "rise_time": "rise to 90 % (s)", "settled_at": "settled at (s)",
                "force_mean_last_2s": "mean f, last 2 s (N)"}


def format_value(x: float | None, digits: int = 2) -> str:
    """A table's number: ``-`` for None or NaN, else ``digits`` decimals; a small value (a task's error in m, a
    residual) in ``digits + 1`` significant digits."""
    if x is None or x != x:
        return "-"
    return f"{x:.{digits}f}" if x == 0 or abs(x) >= 10.0 ** -digits else f"{x:.{digits + 1}g}"


def _interval(ci: list[float] | None, digits: int = 2) -> str:
    return "-" if ci is None else f"[{format_value(ci[0], digits)}, {format_value(ci[1], digits)}]"


def _values(entry: dict, keys: Sequence[str]) -> list[str]:
    return [str(entry[k]) for k in keys]


def format_summary(table: dict) -> str:
    """The summary as Markdown: one row per group and metric."""
    keys = table["keys"]
    head = [*keys, "run", "metric", "n", "mean", "95 % CI of the mean (t)", "std", "min", "max"]
    lines = ["### Over the seeds", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in table["summary"]:
        for m, d in g["metrics"].items():
            cells = [*_values(g, keys), g["label"], metric_label(table, m), f"{d['n']} of {g['n']}",
                     format_value(d["mean"]), _interval(d["ci95"]), format_value(d["std"]), format_value(d["min"]),
                     format_value(d["max"])]
            lines.append("| " + " | ".join(cells) + " |")
    failed = [g for g in table["summary"] if g["failed"]]
    for g in failed:
        lines.append(f"\n{g['label']} {' '.join(_values(g, keys))}: {g['failed']} case(s) failed (see below)")
    return "\n".join(lines) + "\n"


def format_paired(table: dict) -> str | None:
    """The paired ratios as Markdown, with the overshoot ratio seed by seed; None if there are none."""
    if not table["paired"]:
        return None
    keys = table["keys"]
    head = [*keys, "ratio", "metric", "seeds", "median", "95 % CI of the median (bootstrap)", "min", "max"]
    lines = ["### Paired by seed", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for p in table["paired"]:
        lines.append("| " + " | ".join([*_values(p, keys), f"{p['numerator']} / {p['denominator']}",
                                        metric_label(table, p["metric"]), str(p["n"]), format_value(p["median"]),
                                        _interval(p["ci95"]), format_value(p["min"]), format_value(p["max"])]) + " |")
    for p in table["paired"]:
        if p["metric"] == "overshoot" and p["per_seed"]:
            where = "".join(f", {k} = {p[k]}" for k in keys)
            seeds = ", ".join(f"{s}: {r:.1f}" for s, r in p["per_seed"])
            lines.append(f"\n{p['numerator']} / {p['denominator']} overshoot{where}, seed: ratio: {seeds}")
    return "\n".join(lines) + "\n"
