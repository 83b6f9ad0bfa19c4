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

Only cases that ran to their end count (a run that stopped early is reported apart); a metric's ``n`` is the
number of its finite values (a settling time that never happened is NaN and not counted).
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
                    "metrics": {m: describe([r[m] for r in done]) for m in metrics}})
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
                pairs = [(s, labels[other][s][m], labels[base][s][m]) for s in common]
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


def _num(x: float | None, digits: int = 2) -> str:
    return "-" if x is None or x != x else f"{x:.{digits}f}"


def _interval(ci: list[float] | None, digits: int = 2) -> str:
    return "-" if ci is None else f"[{_num(ci[0], digits)}, {_num(ci[1], digits)}]"


def _values(entry: dict, keys: Sequence[str]) -> list[str]:
    return [str(entry[k]) for k in keys]


def format_summary(table: dict) -> str:
    """The summary as Markdown: one row per group and metric."""
    keys = table["keys"]
    head = [*keys, "run", "metric", "n", "mean", "95 % CI of the mean (t)", "std", "min", "max"]
    lines = ["### Over the seeds", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in table["summary"]:
        for m, d in g["metrics"].items():
            lines.append("| " + " | ".join([*_values(g, keys), g["label"], METRIC_NAMES.get(m, m),
                                            f"{d['n']} of {g['n']}", _num(d["mean"]), _interval(d["ci95"]),
                                            _num(d["std"]), _num(d["min"]), _num(d["max"])]) + " |")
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
                                        METRIC_NAMES.get(p["metric"], p["metric"]), str(p["n"]), _num(p["median"]),
                                        _interval(p["ci95"]), _num(p["min"]), _num(p["max"])]) + " |")
    for p in table["paired"]:
        if p["metric"] == "overshoot" and p["per_seed"]:
            where = "".join(f", {k} = {p[k]}" for k in keys)
            seeds = ", ".join(f"{s}: {r:.1f}" for s, r in p["per_seed"])
            lines.append(f"\n{p['numerator']} / {p['denominator']} overshoot{where}, seed: ratio: {seeds}")
    return "\n".join(lines) + "\n"
