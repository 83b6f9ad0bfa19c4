"""Box plots of a sweep (:func:`plot_sweep`): one PNG per metric, ``sweep_<metric>.png``, one box per group of
cases (the overridden values and the run label) over the seeds that ran to their end, every case drawn as a dot.

Matplotlib through :class:`matplotlib.figure.Figure` (the Agg canvas): no pyplot state, no display.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from uvms_wbc.sim.sweep_stats import METRIC_NAMES

DPI = 120


def _group_label(entry: dict, keys: list[str]) -> str:
    values = ", ".join(f"{k.rsplit('.', 1)[-1]}={entry[k]}" for k in keys)
    return f"{entry['label']}\n{values}" if values else entry["label"]


def plot_sweep(table: dict, out_dir: str | Path) -> list[Path]:
    """Write ``sweep_<metric>.png`` for every metric of the summary with a finite value; return the paths."""
    out = Path(out_dir)
    keys = table["keys"]
    groups = table["summary"]
    done = [r for r in table["rows"] if r["status"] == "done"]
    paths = []
    for metric in groups[0]["metrics"] if groups else ():
        data, labels = [], []
        for g in groups:
            rows = [r for r in done if r["label"] == g["label"] and all(r[k] == g[k] for k in keys)]
            data.append([r[metric] for r in rows if r[metric] is not None and math.isfinite(r[metric])])
            labels.append(f"{_group_label(g, keys)}\n(n = {len(data[-1])})")
        if not any(data):
            continue
        fig = Figure(figsize=(max(4.5, 1.3 * len(data) + 1.5), 4.0), dpi=DPI)
        ax = fig.add_subplot()
        ax.boxplot([d if d else [np.nan] for d in data], showmeans=True)
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=8)
        rng = np.random.default_rng(0)            # horizontal jitter of the dots only
        for i, d in enumerate(data, 1):
            ax.plot(i + rng.uniform(-0.12, 0.12, len(d)), d, ".", color="0.35", alpha=0.6, markersize=4)
        ax.set_ylabel(METRIC_NAMES.get(metric, metric))
        ax.set_title(f"{table['scenario']}: {METRIC_NAMES.get(metric, metric)} over the seeds\n"
                     "(box: quartiles, whiskers: 1.5 IQR, triangle: mean, dots: cases)", fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
        fig.tight_layout()
        path = out / f"sweep_{metric}.png"
        fig.savefig(path)
        paths.append(path)
    return paths
