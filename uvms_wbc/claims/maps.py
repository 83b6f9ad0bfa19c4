"""Where a claim holds and where it fails: the claim over a grid of the two parameters that decide it
(:data:`MAPS`), each cell a sweep over seeds, drawn as a map (:func:`draw_map`).

    uvms-wbc claims --claims 5.1-force-quicker --maps --map-seeds 1-10

A :class:`MapSpec` names the scenario, the two axes (each value sets a scenario key, or several keys and, for
the tool length, a model generated with that tool), the claims it decides, and the runs that do not depend on
an axis (run once per value of the other: HWBC has no transition time, CWBC no OWBC weights). Every cell's
runs go to ``OUT/maps/<map>/<x index>-<y index>/cases.jsonl`` (skipped when there already); the map's numbers to
``OUT/maps/<map>.json``, one figure per claim to ``OUT/maps/<claim>.png``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uvms_wbc import strict_json
from uvms_wbc.claims.evaluate import LazyClient, evaluate, format_value, runs_from_rows, sweep_runs
from uvms_wbc.claims.statements import BY_NAME, Claim
from uvms_wbc.claims.stats import FAILS, HOLDS, UNDECIDED
from uvms_wbc.sim.scenario import Scenario, load_scenario, with_model

PAPER_TOOL = 0.3616
"""[m] the tool length of models/uvms.toml (contact starts at a_n = 0.3616 m)."""
A_N_STAR = 0.3516
"""[m] a_n* of L_pn: the camera's distance to the wall that L_pn asks for."""
INSERT_BEFORE = 0.0006
"""[m] L_f enters when a_n falls this far below the tool length (the scenario's 0.361 for the paper's tool)."""


def tool_files(length: float, folder: Path) -> tuple[Path, Path]:
    """The paper's UVMS with a tool of ``length`` [m]: a parameter file (models/uvms.toml with that
    ``tool_length``) and the URDF built from it, written in ``folder`` (kept if already there)."""
    from uvms_wbc.model import load_parameters, model_dir, urdf_from_parameters

    folder.mkdir(parents=True, exist_ok=True)
    params = folder / f"uvms_tool_{length:.4f}.toml"
    urdf = folder / f"uvms_tool_{length:.4f}.urdf"
    if not (params.is_file() and urdf.is_file()):
        text = (model_dir() / "uvms.toml").read_text()
        text, n = re.subn(r"^tool_length\s*=\s*[^\s#]+", f"tool_length = {length!r}", text, flags=re.M)
        if n != 1:
            raise RuntimeError("models/uvms.toml has no single tool_length line to change")
        params.write_text(text)
        urdf.write_text(urdf_from_parameters(load_parameters(params)))
    return urdf, params


Setting = tuple[dict[str, Any], tuple[Path, Path] | None]
"""What an axis value does to a scenario: dotted scenario keys -> values, and a model (URDF, parameter file) or
None."""


def tool_length(value: float, folder: Path) -> Setting:
    """A tool of ``value`` [m] (a model built for it), and L_f entering just after its first contact, as with the
    paper's tool (``a_n < tool length - 0.6 mm``: the scenario's 0.361 m for 0.3616 m)."""
    return ({"stack.events.0.when": f"a_n < {value - INSERT_BEFORE:.4f}"}, tool_files(value, folder / "models"))


def owbc_spread(value: float, _folder: Path) -> Setting:
    """OWBC's weights with ``value`` in place of the scenario's decade between levels: L_c value^4, L_f value^3,
    L_q value^2, L_ps value, L_pn and L_pr 1."""
    powers = {"L_c": 4, "L_f": 3, "L_q": 2, "L_ps": 1, "L_pn": 0, "L_pr": 0}
    return {f"tasks.{name}.weight": float(value) ** p for name, p in powers.items()}, None


@dataclass(frozen=True)
class Axis:
    """One parameter of a map: its name (with unit), the values tried, the value of our reproduction of the
    paper's set-up, and what a value sets: one dotted scenario ``key`` to ``value_of(value)`` (the values of such
    an axis are one sweep's grid), or several keys and a model (``setting``: one sweep per value).

    Every override of a cell goes into one sweep's grid (single values for a ``setting`` axis), so that the
    scenario is read once with all of them (:func:`~uvms_wbc.sim.scenario.with_overrides` re-reads the text)."""

    name: str
    values: tuple[float, ...]
    paper: float
    key: str | None = None
    value_of: Callable[[float], Any] | None = None
    setting: Callable[[float, Path], Setting] | None = None
    note: str = ""

    def key_value(self, value: float) -> Any:
        """What a key axis sets its key to for ``value``."""
        return self.value_of(value) if self.value_of is not None else value

    def settings(self, value: float, folder: Path) -> Setting:
        """The overrides and model for ``value`` (a key axis: its key alone, no model)."""
        if self.setting is not None:
            return self.setting(value, folder)
        return {self.key: self.key_value(value)}, None

    def label(self, value: float) -> str:
        """A tick label."""
        return f"{value:g}"


@dataclass(frozen=True)
class MapSpec:
    """A grid of two parameters for the claims it decides (see the module doc); ``why``: why these two."""

    name: str
    scenario: str
    claims: tuple[str, ...]
    x: Axis
    y: Axis
    why: str
    ignores: dict[str, str] = field(default_factory=dict)


TOOL = Axis("tool length [m]", (0.3541, 0.3566, 0.3616, 0.3666, 0.3716), PAPER_TOOL, setting=tool_length,
            note="L_pn's a_n* = 0.3516 m then asks for 2.5, 5, 10, 15, 20 mm of penetration: 2.5-20 N at k_e = "
                 "1000 N/m, against f* = 10 N")

MAPS: tuple[MapSpec, ...] = (
    MapSpec("force-speed", "fixed-contact", ("5.1-force-quicker", "5.1-force-stabler"), TOOL,
            Axis("force gain lambda_f / 0.0036 m/(s N)", (0.2, 0.5, 1.0, 2.0, 5.0), 1.0, key="tasks.L_f.gain",
                 value_of=lambda f: round(0.0036 * f, 12)),
            "the tool length sets whether L_pn, below L_f, asks for the same force as L_f (our 0.3616 m: both "
            "agree on 10 N at the goal, so strict priority has no conflict to settle); lambda_f sets how fast the "
            "force loop is against CWBC's fixed 2 s blend of L_f"),
    MapSpec("force-ripple", "moving-contact", ("5.2-force-fluctuates-less",), TOOL,
            Axis("OWBC weight of L_f", (3.0, 10.0, 30.0, 100.0, 1000.0), 1000.0, key="tasks.L_f.weight"),
            "the steady ripple differs between CWBC and OWBC only if the tasks conflict in the normal direction "
            "(the tool length sets L_pn's force against f*) and OWBC then trades L_f against L_pn by their "
            "weights (L_pn's is 1); CWBC's strict L_f does not see the weight",
            ignores={"cwbc": "y"}),
    MapSpec("transition-rmse", "transition",
            ("5.4-rmse-close", "5.4-st-close", "5.4-table3-rmse-lower", "5.4-os-far-lower"),
            Axis("CWBC transition time [s]", (0.25, 0.5, 1.0, 2.0, 4.0), 2.0, key="stack.transition_duration"),
            Axis("thruster lag [s]", (0.05, 0.1, 0.15, 0.2, 0.3), 0.05, key="plant.thruster_lag"),
            "CWBC's force error is the slow rise its blend imposes (the transition time), HWBC's is the "
            "overshoot and ringing of its direct switch, which grows with the lags in the loop; the thrusters' "
            "lag is the one the paper does not give (ROV thrusters: 0.05-0.3 s)",
            ignores={"hwbc": "x"}),
    *(MapSpec(f"joints-{sec}", scen, (f"{sec}-joints-fluctuate-less", f"{sec}-vehicle-fluctuates-more"),
              Axis("vehicle velocity cost / joint rate cost", (0.25, 0.5, 1.0, 2.0, 4.0), 1.0,
                   key="stack.velocity_cost", value_of=lambda c: [float(c)] * 6 + [1.0] * 6,
                   note="the final minimum-norm choice with the vehicle's six velocities costing this many times a "
                        "joint rate"),
              Axis("OWBC weight ratio between levels", (2.0, 4.0, 10.0, 25.0), 10.0, setting=owbc_spread),
              "the velocity cost decides how both controllers share what the tasks leave free between the "
              "vehicle and the arm; the weight ratio decides how far OWBC's compromise is from the strict "
              "hierarchy (the larger, the closer)",
              ignores={"cwbc": "y"})
      for sec, scen in (("5.1", "fixed-contact"), ("5.2", "moving-contact"))),
)
"""The maps, for the claims that fail at our set-up."""


def maps_for(claims: Sequence[Claim]) -> list[tuple[MapSpec, list[str]]]:
    """The maps that decide any of ``claims``, each with those of its claims that are among them."""
    names = {c.name for c in claims}
    return [(m, [c for c in m.claims if c in names]) for m in MAPS if names & set(m.claims)]


def _sweeps(spec: MapSpec) -> list[tuple[tuple[str, ...], str | None, list[int], list[int]]]:
    """The runs of a map grouped into sweeps: (labels, the axis they ignore, x indices, y indices) per group of
    labels that ignore the same axis (an ignored axis keeps its first value only)."""
    groups: dict[str | None, list[str]] = {}
    for label in BY_NAME[spec.claims[0]].labels:
        groups.setdefault(spec.ignores.get(label), []).append(label)
    nx, ny = len(spec.x.values), len(spec.y.values)
    return [(tuple(labels), axis, [0] if axis == "x" else list(range(nx)), [0] if axis == "y" else list(range(ny)))
            for axis, labels in groups.items()]


def cell_sweeps(spec: MapSpec, folder: Path) -> Iterator[tuple[tuple[str, ...], str | None, int | None,
                                                             int | None, Scenario, dict[str, list]]]:
    """The sweeps that make the cells of ``spec``: (labels, the axis they ignore, the x and y index of a
    ``setting`` axis or None for a key axis, the scenario, the grid). A key axis is the sweep's grid; a
    ``setting`` axis is one sweep per value, its keys single values of the grid (so that the scenario is read
    once with all of a cell's overrides); a label that ignores an axis runs at its first value only."""
    base = load_scenario(spec.scenario)
    for labels, ignored, xs, ys in _sweeps(spec):
        outer_x = [None] if spec.x.key is not None else xs
        outer_y = [None] if spec.y.key is not None else ys
        for oi in outer_x:
            for oj in outer_y:
                sc, grid = base, {}
                for axis, outer, idx in ((spec.x, oi, xs), (spec.y, oj, ys)):
                    if outer is None:
                        grid[axis.key] = [axis.key_value(axis.values[k]) for k in idx]
                        continue
                    overrides, model = axis.settings(axis.values[outer], folder)
                    grid.update({key: [value] for key, value in overrides.items()})
                    if model is not None:
                        sc = with_model(sc, urdf=model[0], params=model[1])
                yield labels, ignored, oi, oj, sc, grid


def map_cells(spec: MapSpec, seeds: Sequence[int], folder: Path, lazy: LazyClient, duration: float | None = None,
              progress: bool = False, say: Callable[[str], None] | None = None
              ) -> tuple[dict[tuple[int, int], dict], int]:
    """Run (or read) every cell of ``spec`` over ``seeds`` (:func:`cell_sweeps`): (x index, y index) -> the cell's
    runs (label -> seed -> quantities), and how many runs failed (stopped early: left out of their cell). The runs
    of a label that ignores an axis stand for every cell along it."""
    nx, ny = len(spec.x.values), len(spec.y.values)
    cells: dict[tuple[int, int], dict] = {(i, j): {} for i in range(nx) for j in range(ny)}
    failed = 0
    for labels, ignored, oi, oj, sc, grid in cell_sweeps(spec, folder):
        where = folder / f"{'+'.join(labels)}-{'x' if oi is None else oi}-{'y' if oj is None else oj}"
        table = sweep_runs(sc, labels, seeds, where, lazy, grid=grid, duration=duration, progress=progress, say=say)
        failed += table["counts"]["failed"]
        xs = [0] if ignored == "x" else list(range(nx))
        ys = [0] if ignored == "y" else list(range(ny))
        for row in table["rows"]:
            i = oi if oi is not None else xs[grid[spec.x.key].index(row[spec.x.key])]
            j = oj if oj is not None else ys[grid[spec.y.key].index(row[spec.y.key])]
            for x in range(nx) if ignored == "x" else (i,):     # an ignored axis: every cell along it
                for y in range(ny) if ignored == "y" else (j,):
                    for label, by_seed in runs_from_rows([row]).items():
                        cells[(x, y)].setdefault(label, {}).update(by_seed)
    return cells, failed


def run_map(spec: MapSpec, seeds: Sequence[int], out_dir: str | Path, *, claims: Sequence[str] | None = None,
            jobs: int | None = None, scheduler: str | None = None, client: Any = None, duration: float | None = None,
            progress: bool = False, say: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Run every cell of ``spec`` over ``seeds`` (skipping what is on disk), judge ``claims`` (default: all of the
    map's) in each cell, write ``OUT/maps/<map>.json`` and a figure per claim; returns one summary per claim."""
    out = Path(out_dir) / "maps"
    nx, ny = len(spec.x.values), len(spec.y.values)
    with LazyClient(jobs, scheduler, client) as lazy:
        cells, failed = map_cells(spec, seeds, out / spec.name, lazy, duration, progress, say)
    summaries = []
    record: dict[str, Any] = {"name": spec.name, "scenario": spec.scenario, "seeds": list(seeds), "why": spec.why,
                              "x": {"name": spec.x.name, "values": list(spec.x.values), "paper": spec.x.paper},
                              "y": {"name": spec.y.name, "values": list(spec.y.values), "paper": spec.y.paper},
                              "failed_runs": failed, "claims": {}}
    for name in claims or spec.claims:
        claim = BY_NAME[name]
        grid = [[evaluate(claim, cells[(i, j)]) for j in range(ny)] for i in range(nx)]
        record["claims"][name] = [[{k: g[k] for k in ("value", "ci95", "n", "verdict", "group")} for g in row]
                                  for row in grid]
        figure = draw_map(spec, claim, grid, out / f"{name}.png", len(seeds))
        flat = [g["verdict"] for row in grid for g in row]
        summaries.append({"name": name, "map": spec.name, "figure": str(figure), "cells": len(flat),
                          "holds": flat.count(HOLDS), "fails": flat.count(FAILS),
                          "undecided": flat.count(UNDECIDED), "failed_runs": failed})
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{spec.name}.json").write_text(strict_json.dumps(record, indent=2))
    return summaries


MARKS = {HOLDS: "holds", FAILS: "fails", UNDECIDED: "undecided"}


def margin(claim: Claim, value: float) -> float:
    """How far ``value`` is on the claim's side of its threshold (negative: on the other side): for a ratio
    ``log10(threshold / value)`` (``<``) or ``log10(value / threshold)`` (``>``), for a closeness
    ``threshold - |value|``, else the plain difference."""
    if value is None or math.isnan(value):
        return float("nan")
    if claim.test == "within":
        return claim.threshold - abs(value)
    sign = 1.0 if claim.test == "<" else -1.0
    if claim.summary == "median" and claim.threshold > 0:
        if value <= 0:
            return sign * math.inf
        return sign * (math.log10(claim.threshold) - math.log10(value)) if math.isfinite(value) else -sign * math.inf
    return sign * (claim.threshold - value)


def _margin_name(claim: Claim) -> str:
    if claim.test == "within":
        return "threshold - |value|"
    if claim.summary == "median" and claim.threshold > 0:
        return "log10(threshold / value)" if claim.test == "<" else "log10(value / threshold)"
    return "threshold - value" if claim.test == "<" else "value - threshold"


def draw_map(spec: MapSpec, claim: Claim, grid: list[list[dict]], path: Path, seeds: int) -> Path:
    """The map of one claim: each cell coloured by the claim's margin (:func:`margin`: blue on the claim's side
    of the threshold, red on the other), its value and verdict written in it, our reproduction of the paper's
    set-up outlined in black."""
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    nx, ny = len(spec.x.values), len(spec.y.values)
    score = np.array([[margin(claim, grid[i][j]["value"]) for i in range(nx)] for j in range(ny)], float)
    finite = score[np.isfinite(score)]
    span = float(np.max(np.abs(finite))) if finite.size and np.max(np.abs(finite)) > 0 else 1.0
    shown = np.clip(np.nan_to_num(score, nan=0.0, posinf=span, neginf=-span), -span, span)
    fig = Figure(figsize=(1.3 * nx + 3.4, 0.95 * ny + 2.3), dpi=120)
    ax = fig.add_subplot()
    image = ax.imshow(shown, origin="lower", cmap="RdBu", aspect="auto",
                      norm=TwoSlopeNorm(vcenter=0.0, vmin=-span, vmax=span))
    for j in range(ny):
        for i in range(nx):
            g = grid[i][j]
            ax.text(i, j, f"{format_value(g['value'])}\n{MARKS.get(g['verdict'], g['verdict'])}", ha="center",
                    va="center", fontsize=7.5, fontweight="bold" if g["verdict"] == HOLDS else "normal")
    px, py = _nearest(spec.x.values, spec.x.paper), _nearest(spec.y.values, spec.y.paper)
    ax.add_patch(Rectangle((px - 0.5, py - 0.5), 1, 1, fill=False, lw=2.5, ec="black"))
    ax.set_xticks(range(nx), [spec.x.label(v) for v in spec.x.values])
    ax.set_yticks(range(ny), [spec.y.label(v) for v in spec.y.values])
    ax.set_xlabel(spec.x.name)
    ax.set_ylabel(spec.y.name)
    test = f"within +-{claim.threshold:g}" if claim.test == "within" else f"{claim.test} {claim.threshold:g}"
    ax.set_title(f"{claim.name}: value {test}? (median over {seeds} seeds per cell)\n"
                 "verdict from the cell's 95 % interval; black outline: our set-up of the paper", fontsize=8.5)
    bar = fig.colorbar(image, ax=ax)
    bar.set_label(f"margin {_margin_name(claim)}\n(blue: the claim's side)", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def _nearest(values: Sequence[float], x: float) -> int:
    return int(np.argmin([abs(v - x) for v in values]))
