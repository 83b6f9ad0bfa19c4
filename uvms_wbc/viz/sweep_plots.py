"""Box plots of a sweep (:func:`plot_sweep`): one PNG per metric, ``sweep_<metric>.png``, one box per group of
cases (the overridden values and the run label) over the seeds that ran to their end, every case drawn as a dot;
the metrics are the sweep table's: the force's where the stack has a force task, and every stack's per-task,
per-level and per-event numbers.

Matplotlib through :class:`matplotlib.figure.Figure` (the Agg canvas): no pyplot state, no display.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from uvms_wbc.sim.sweep_stats import metric_label
from uvms_wbc.viz.plot_style import PNG_COMPRESSION

DPI = 120


def _group_label(entry: dict, keys: list[str]) -> str:
    values = ", ".join(f"{k.rsplit('.', 1)[-1]}={entry[k]}" for k in keys)
    return f"{entry['label']}\n{values}" if values else entry["label"]


def sweep_metrics(table: dict) -> list[str]:
    """The metrics :func:`plot_sweep` draws, one figure each, in their order."""
    groups = table["summary"]
    return list(groups[0]["metrics"]) if groups else []


def plot_sweep(table: dict, out_dir: str | Path, only: list[str] | None = None) -> list[Path]:
    """Write ``sweep_<metric>.png`` for every metric of the summary (``only``: those of them; one with no
    finite value in any case says so on its figure); return the paths. ``out_dir`` is made if needed."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    keys = table["keys"]
    groups = table["summary"]
    done = [r for r in table["rows"] if r["status"] == "done"]
    paths = []
    for metric in sweep_metrics(table):
        if only is not None and metric not in only:
            continue
        data, labels = [], []
        for g in groups:
            rows = [r for r in done if r["label"] == g["label"] and all(r[k] == g[k] for k in keys)]
            data.append([r[metric] for r in rows if r[metric] is not None and math.isfinite(r[metric])])
            labels.append(f"{_group_label(g, keys)}\n(n = {len(data[-1])})")
        fig = Figure(figsize=(max(5.5, 1.3 * len(data) + 1.5), 4.0), dpi=DPI)
        ax = fig.add_subplot()
        ax.boxplot([d if d else [np.nan] for d in data], showmeans=True)
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=8)
        rng = np.random.default_rng(0)            # horizontal jitter of the dots only
        for i, d in enumerate(data, 1):
            ax.plot(i + rng.uniform(-0.12, 0.12, len(d)), d, ".", color="0.35", alpha=0.6, markersize=4)
        if not any(data):            # drawn all the same: the figure says that no case has the value
            ax.text(0.5, 0.5, "no case has a finite value\n(never happened in these runs)", ha="center",
                    va="center", transform=ax.transAxes, fontsize=9, color="0.3")
        name = metric_label(table, metric)
        ax.set_ylabel(name if len(name) <= 40 else name.rsplit(": ", 1)[-1], fontsize=8)
        ax.set_title(f"{table['scenario']}: {name}\nover the seeds "
                     "(box: quartiles, whiskers: 1.5 IQR, triangle: mean, dots: cases)", fontsize=8)
        ax.grid(True, axis="y", alpha=0.3)
        fig.tight_layout()
        path = out / f"sweep_{metric}.png"
        fig.savefig(path, pil_kwargs={"compress_level": PNG_COMPRESSION})
        paths.append(path)
    return paths
