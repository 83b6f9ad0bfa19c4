"""PNG plots of the scaling curves: median step time per method (IQR as error bars), log-log, fitted exponents."""

from __future__ import annotations

from pathlib import Path
from typing import Any

LABELS = {
    "hwbc": "HWBC (ours, ProxSuite)",
    "daqp_hierarchy": "DAQP hierarchical",
    "qpsolvers/daqp": "cascade via qpsolvers + daqp",
    "casadi/qpoases": "cascade as CasADi fn + qpOASES",
}


def plot_scaling(result: dict[str, Any], path: str | Path) -> Path:
    """Write one scaling result (:func:`~uvms_wbc.bench.scaling.levels_scaling` or ``variables_scaling``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axis = result["axis"]
    key = "levels" if axis == "levels" else "variables"
    xs = [p[key] for p in result["points"]]
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=110)
    for name, fit in result["fits"].items():
        med = [p["timing"].get(name, {}).get("median_us", float("nan")) for p in result["points"]]
        lo = [m - p["timing"].get(name, {}).get("q25_us", m) for m, p in zip(med, result["points"], strict=True)]
        hi = [p["timing"].get(name, {}).get("q75_us", m) - m for m, p in zip(med, result["points"], strict=True)]
        label = f"{LABELS.get(name, name)}: exponent {fit['exponent']:.2f}"
        ax.errorbar(xs, med, yerr=[lo, hi], marker="o", ms=4, capsize=2, label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(xs)
    ax.set_xticklabels([str(x) for x in xs])
    ax.minorticks_off()
    if axis == "levels":
        ax.set_xlabel(f"levels (n = {result['n']}, {result['rows_per_level']} rows each)")
        ax.set_title("Cost per step against the number of levels")
    else:
        ax.set_xlabel("variables (vehicle + 1 to 7 arms, 5 levels)")
        ax.set_title("Cost per step against the number of variables")
    ax.set_ylabel("median time per step [us]")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
