"""Time the HWBC/CWBC solvers of uvms_wbc against peers on the same stacks.

Scenarios (each a sequence of control steps whose Jacobians and targets drift slowly, so warm
starts matter as in a control loop):

- ``uvms-free``: 12 variables, 6 levels of 1-3 rows shaped like the paper's S2 stack
  (L_c 2 two-sided rows, L_f 1, L_q 3, L_pn 1, L_ps 2, L_pr 2 one-sided rows); no inequality binds.
- ``uvms-active``: the same with a tight L_c, so the inequality rows bind and QPs are needed.
- ``random``: 12 variables, 6 random levels (equalities, two- and one-sided inequalities).
- ``scaling``: 40 variables, 1 to 20 levels of 1-2 rows, for the growth of the cost with the
  number of levels (a fitted exponent is printed).

Methods: this package's cascade (closed-form certificate on, the default; and every level through
ProxSuite); the textbook cascade (42) solved level by level through ``qpsolvers`` (each installed
back-end) and as one CasADi function chaining ``conic`` solvers (qpoases, osqp; the paper's tool); DAQP's
hierarchical mode (one C call with ``break_points``) — the peers of ``uvms_wbc.bench.peers``, shared with
``uvms-wbc bench``. Every stack's rows are normalised to unit norm, because DAQP's hierarchy
minimises distances to the constraint hyperplanes (normalised slacks), the others raw slacks:
with unit rows they agree. Each method's answer is checked against ours (largest difference of
per-level residual norms, relative), so a fast wrong answer shows.

Usage: ``python benchmarks/bench_solvers.py [--quick] [--json PATH] [--steps N]``.
Times are wall-clock medians per control step [us]; this machine may be shared, so look at the
ratios more than at the absolute values.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from collections.abc import Callable, Sequence

import numpy as np

from uvms_wbc.bench.peers import CasadiCascade, DaqpHierarchy, QpsolversCascade
from uvms_wbc.solvers import ContinuousSolver, HierarchicalSolver, Level


# ---------------------------------------------------------------------- stacks
def _unit_rows(J: np.ndarray) -> np.ndarray:
    return J / np.linalg.norm(J, axis=1, keepdims=True)


class _Drift:
    """A level whose Jacobian and bounds drift slowly with the step index."""

    def __init__(self, rng: np.random.Generator, name: str, m: int, n: int, kind: str, width: float) -> None:
        self.name, self.kind, self.width = name, kind, width
        self.J0 = rng.standard_normal((m, n))
        self.dJ = rng.standard_normal((m, n))
        self.c0 = 0.3 * rng.standard_normal(m)
        self.phase = rng.uniform(0, 2 * np.pi)

    def at(self, k: int) -> Level:
        t = 0.01 * k
        J = _unit_rows(self.J0 + 0.05 * math.sin(0.7 * t + self.phase) * self.dJ)
        c = self.c0 + 0.1 * math.sin(t + self.phase)
        if self.kind == "eq":
            return Level(J, c, c, self.name)
        if self.kind == "ineq":
            return Level(J, c - self.width, c + self.width, self.name)
        return Level(J, np.full(c.shape, -np.inf), c + self.width, self.name)  # one-sided


def uvms_sequence(steps: int, active: bool, seed: int = 0) -> list[list[Level]]:
    """The paper's S2 shape on 12 variables: L_c, L_f, L_q, L_pn, L_ps, L_pr."""
    rng = np.random.default_rng(seed)
    width_c = 0.02 if active else 5.0
    spec = [("L_c", 2, "ineq", width_c), ("L_f", 1, "eq", 0.0), ("L_q", 3, "eq", 0.0),
            ("L_pn", 1, "eq", 0.0), ("L_ps", 2, "eq", 0.0), ("L_pr", 2, "upper", 5.0)]  # fmt: skip
    levels = [_Drift(rng, name, m, 12, kind, w) for name, m, kind, w in spec]
    if active:  # the field-of-view rows bind: centre them away from what the lower levels want
        levels[0].c0 = np.array([1.0, -1.0])
    return [[lv.at(k) for lv in levels] for k in range(steps)]


def random_sequence(steps: int, n: int, n_levels: int, seed: int = 1) -> list[list[Level]]:
    rng = np.random.default_rng(seed)
    kinds = rng.choice(["eq", "eq", "ineq", "upper"], n_levels)
    levels = [
        _Drift(rng, f"L{k}", int(rng.integers(1, 4)), n, str(kinds[k]), float(rng.uniform(0.05, 0.5)))
        for k in range(n_levels)
    ]
    return [[lv.at(k) for lv in levels] for k in range(steps)]


def scaling_sequence(steps: int, n_levels: int, seed: int = 2) -> list[list[Level]]:
    rng = np.random.default_rng(seed)
    levels = [
        _Drift(rng, f"L{k}", int(rng.integers(1, 3)), 40, "eq" if k % 3 else "ineq", 2.0) for k in range(n_levels)
    ]
    return [[lv.at(k) for lv in levels] for k in range(steps)]


# ---------------------------------------------------------------------- peers
# The peer cascades (textbook Algorithm 1 through qpsolvers, as one CasADi function, DAQP's hierarchical
# mode) live in uvms_wbc.bench.peers, shared with `uvms-wbc bench`.


# ---------------------------------------------------------------------- timing
def _time(solve: Callable[[Sequence[Level]], np.ndarray], seq: list[list[Level]], warm: int):
    times, zs = [], []
    for k, levels in enumerate(seq):
        t0 = time.perf_counter()
        z = solve(levels)
        dt = time.perf_counter() - t0
        if k >= warm:
            times.append(dt)
            zs.append(z)
    return np.array(times), zs


def _deviation(seq: list[list[Level]], zs: list[np.ndarray], ref: list[np.ndarray], warm: int) -> float:
    worst = 0.0
    for levels, z, zr in zip(seq[warm:], zs, ref, strict=True):
        r = np.array([lev.residual_norm(z) for lev in levels])
        rr = np.array([lev.residual_norm(zr) for lev in levels])
        worst = max(worst, float(np.max(np.abs(r - rr) / (1.0 + rr))))
    return worst


def _stats(t: np.ndarray) -> dict[str, float]:
    return {"median_us": float(np.median(t) * 1e6), "p90_us": float(np.percentile(t, 90) * 1e6), "n": int(t.size)}


def peers(n: int) -> tuple[dict[str, Callable[[Sequence[Level]], np.ndarray]], list[str]]:
    """Every peer that can run here, and the reasons for those that cannot."""
    out: dict[str, Callable[[Sequence[Level]], np.ndarray]] = {}
    skipped: list[str] = []
    try:
        import qpsolvers

        avail = set(qpsolvers.available_solvers)
        for name in ("proxqp", "daqp", "quadprog", "clarabel", "osqp", "piqp", "highs"):
            if name in avail:
                out[f"qpsolvers/{name}"] = QpsolversCascade(n, None, name).solve
            else:
                skipped.append(f"qpsolvers/{name}: back-end not installed")
    except ImportError as err:
        skipped.append(f"qpsolvers: {err}")
    try:
        import casadi as ca

        for plugin in ("qpoases", "osqp"):
            if ca.has_conic(plugin):
                out[f"casadi/{plugin}"] = CasadiCascade(n, None, plugin).solve
            else:
                skipped.append(f"casadi/{plugin}: conic plugin not available")
    except ImportError:
        skipped.append("casadi: not installed (pip install casadi, the 'bench' extra)")
    try:
        import daqp  # noqa: F401

        out["daqp-hierarchical"] = DaqpHierarchy(n, None).solve
    except ImportError:
        skipped.append("daqp-hierarchical: daqp not installed")
    return out, skipped


def run_scenario(name: str, seq: list[list[Level]], n: int, warm: int, with_peers: bool) -> dict:
    ours = HierarchicalSolver(n)
    pure = HierarchicalSolver(n, closed_form=False)
    t_ours, z_ours = _time(lambda lv: ours.solve(lv).zeta, seq, warm)
    qps = [ours.solve(lv).diagnostics.qp_count for lv in seq[-5:]]
    result = {"ours": {**_stats(t_ours), "deviation": 0.0, "qp_per_step": float(np.mean(qps))}}
    t_pure, z_pure = _time(lambda lv: pure.solve(lv).zeta, seq, warm)
    result["ours (every level a QP)"] = {**_stats(t_pure), "deviation": _deviation(seq, z_pure, z_ours, warm)}
    if with_peers:
        methods, skipped = peers(n)
        for label, solve in methods.items():
            try:
                t, z = _time(solve, seq, warm)
            except Exception as err:  # a peer that fails is reported, not hidden
                result[label] = {"error": f"{type(err).__name__}: {err}"}
                continue
            result[label] = {**_stats(t), "deviation": _deviation(seq, z, z_ours, warm)}
        result["_skipped"] = skipped
    return result


def run_cwbc(seq: list[list[Level]], warm: int) -> dict:
    """One CWBC insertion step (L_f into S1 at index 1, alpha sweeping) vs one HWBC step of S2."""
    cw = ContinuousSolver(12)
    hw = HierarchicalSolver(12)
    steps = len(seq)
    t_c = []
    t_h = []
    for k, levels in enumerate(seq):
        s1 = [levels[0], *levels[2:]]
        alpha = 0.5 - 0.5 * math.cos(math.pi * (k % 100) / 99.0)
        t0 = time.perf_counter()
        cw.insert(s1, 1, levels[1], alpha)
        t1 = time.perf_counter()
        hw.solve(levels)
        t2 = time.perf_counter()
        if k >= warm:
            t_c.append(t1 - t0)
            t_h.append(t2 - t1)
    t_c, t_h = np.array(t_c), np.array(t_h)
    return {"cwbc_insert": _stats(t_c), "hwbc": _stats(t_h), "ratio": float(np.median(t_c) / np.median(t_h)),
            "steps": steps}  # fmt: skip


def run_level_build(seq: list[list[Level]]) -> dict:
    """What a controller pays to wrap its arrays in Levels each step (not part of the solve times)."""
    raw = [[(lev.J.copy(), lev.lower.copy(), lev.upper.copy(), lev.name) for lev in levels] for levels in seq]
    t = []
    for step in raw:
        t0 = time.perf_counter()
        [Level(J, lo, hi, name) for J, lo, hi, name in step]
        t.append(time.perf_counter() - t0)
    return _stats(np.array(t))


def run_scaling(steps: int, warm: int, counts: Sequence[int]) -> dict:
    rows = {}
    for L in counts:
        seq = scaling_sequence(steps, L)
        for label, closed in (("ours", True), ("ours (every level a QP)", False)):
            s = HierarchicalSolver(40, closed_form=closed)
            t, _ = _time(lambda lv, s=s: s.solve(lv).zeta, seq, warm)
            rows.setdefault(label, {})[L] = float(np.median(t) * 1e6)
    fits = {}
    for label, data in rows.items():
        x = np.log(np.array(list(data.keys()), dtype=float))
        y = np.log(np.array(list(data.values())))
        fits[label] = float(np.polyfit(x, y, 1)[0])
    return {"median_us": rows, "exponent": fits}


# ---------------------------------------------------------------------- report
def _print_table(title: str, res: dict) -> None:
    print(f"\n== {title}")
    base = res["ours"]["median_us"]
    print(f"  {'method':28s} {'median us':>10s} {'p90 us':>9s} {'x ours':>8s} {'max dev':>9s}")
    for label, r in res.items():
        if label.startswith("_"):
            continue
        if "error" in r:
            print(f"  {label:28s} failed: {r['error']}")
            continue
        print(
            f"  {label:28s} {r['median_us']:10.1f} {r['p90_us']:9.1f} {r['median_us'] / base:8.2f} "
            f"{r['deviation']:9.1e}"
        )
    for reason in res.get("_skipped", []):
        print(f"  skipped {reason}")


def _goal(text: str, value: float, ok: bool) -> dict:
    print(f"  [{'met ' if ok else 'MISS'}] {text}: {value:.3g}")
    return {"goal": text, "value": value, "met": bool(ok)}


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short run (fewer steps, fewer level counts)")
    ap.add_argument("--steps", type=int, default=None, help="control steps per scenario")
    ap.add_argument("--json", type=str, default=None, help="write the results to this JSON file")
    args = ap.parse_args(argv)
    steps = args.steps or (80 if args.quick else 400)
    warm = min(20, steps // 4)
    counts = (1, 2, 5, 10, 20) if args.quick else (1, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20)
    report: dict = {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "steps": steps,
        "warmup": warm,
    }
    scenarios = {
        "uvms-free": (uvms_sequence(steps, active=False), 12),
        "uvms-active": (uvms_sequence(steps, active=True), 12),
        "random": (random_sequence(steps, 12, 6), 12),
    }
    for name, (seq, n) in scenarios.items():
        report[name] = run_scenario(name, seq, n, warm, with_peers=True)
        _print_table(f"{name}: {n} variables, {len(seq[0])} levels, rows {[lv.rows for lv in seq[0]]}", report[name])
        print(f"  (ours solved {report[name]['ours']['qp_per_step']:.1f} ProxSuite QPs per step)")

    report["level_build"] = run_level_build(uvms_sequence(steps, active=False))
    print(f"\n== building the 6 Levels of a uvms step from arrays (validation included): "
          f"{report['level_build']['median_us']:.1f} us")  # fmt: skip
    report["cwbc"] = run_cwbc(uvms_sequence(steps, active=False), warm)
    c = report["cwbc"]
    print(f"\n== CWBC insertion step vs HWBC step (uvms-free): {c['cwbc_insert']['median_us']:.1f} us vs "
          f"{c['hwbc']['median_us']:.1f} us, ratio {c['ratio']:.2f}")  # fmt: skip
    report["scaling"] = run_scaling(max(40, steps // 4), min(10, warm), counts)
    print("\n== scaling with the number of levels (40 variables), median us")
    for label, data in report["scaling"]["median_us"].items():
        cells = "  ".join(f"{L}:{v:.0f}" for L, v in data.items())
        print(f"  {label:26s} {cells}   fitted exponent {report['scaling']['exponent'][label]:.2f}")

    print("\n== goals")
    goals = []
    ours = report["uvms-free"]["ours"]["median_us"]
    goals.append(_goal("median HWBC step, uvms-free [us] (<= 100)", ours, ours <= 100.0))
    act = report["uvms-active"]["ours"]["median_us"]
    goals.append(_goal("median HWBC step, uvms-active [us] (<= 100)", act, act <= 100.0))
    for scen in ("uvms-free", "uvms-active", "random"):
        res = report[scen]
        mine = res["ours"]["median_us"]
        cas = [r["median_us"] for k, r in res.items() if k.startswith("casadi/") and "median_us" in r]
        if cas:
            goals.append(_goal(f"{scen}: CasADi cascade / ours (>= 10)", min(cas) / mine, min(cas) / mine >= 10))
        qs = [r["median_us"] for k, r in res.items() if k.startswith("qpsolvers/") and "median_us" in r]
        if qs:
            goals.append(_goal(f"{scen}: fastest qpsolvers cascade / ours (>= 3)", min(qs) / mine, min(qs) / mine >= 3))
        if "median_us" in res.get("daqp-hierarchical", {}):
            r = mine / res["daqp-hierarchical"]["median_us"]
            goals.append(_goal(f"{scen}: ours / DAQP hierarchical (<= 2)", r, r <= 2))
    goals.append(_goal("CWBC insertion step / HWBC step (<= 2.5)", c["ratio"], c["ratio"] <= 2.5))
    e = report["scaling"]["exponent"]["ours"]
    goals.append(_goal("fitted exponent of cost vs levels, ours (~1, linear)", e, e <= 1.2))
    report["goals"] = goals
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(report, fh, indent=2, default=float)
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
