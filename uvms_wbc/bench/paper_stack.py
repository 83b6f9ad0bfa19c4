"""Head to head on the paper's stack: HWBC and CWBC against the peers, OWBC against Pink.

Two groups, each timed round-robin on the same closed-loop states (:mod:`.inputs`):

- Cascade (levels -> zeta, levels precomputed): HWBC on S2 = (L_c, L_f, L_q, L_pn, L_ps, L_pr) under the
  model's velocity bounds; the same HWBC with every level a QP (no closed-form certificate); the CWBC
  insertion step (L_f entering S1 at its index, ``alpha`` spread over (0, 1)); DAQP's hierarchical mode;
  the textbook cascade through qpsolvers (each back-end) and as one CasADi function (each plugin).
- Weighted IK (q -> zeta, everything from the state): our OWBC step (observation, levels, weighted
  QP on ProxSuite) and the OWBC solve alone, against Pink's ``solve_ik`` with equivalent tasks.

A peer is compared only if it gives the same answer: after the timing, each peer's zeta on every input is
checked against HWBC's (worst level-residual excess and max ``|zeta difference|``); a peer whose residual on
some level is worse by more than :data:`AGREEMENT_TOL` is reported as disagreeing, and left out of the
goals' ratios (its timing is still shown).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uvms_wbc.bench import peers
from uvms_wbc.bench.inputs import PaperInputs
from uvms_wbc.bench.timing import interleaved
from uvms_wbc.solvers import ContinuousSolver, HierarchicalSolver, WeightedSolver

AGREEMENT_TOL = 1e-4
"""Largest level-residual excess over HWBC's (in the rows' units, m/s or rad/s) that counts as the same answer."""


def _cascade_methods(pi: PaperInputs, availability: dict[str, dict[str, Any]]) -> tuple[dict[str, Any], dict]:
    n, bounds = pi.n, pi.bounds
    s1, s2 = pi.stack_s1, pi.stack_s2
    stacks = [pi.stack(i, s2) for i in range(len(pi))]
    olds = [pi.stack(i, s1) for i in range(len(pi))]
    news = [pi.levels[i][pi.insert_task] for i in range(len(pi))]
    hw = HierarchicalSolver(n, bounds)
    hw_qp = HierarchicalSolver(n, bounds, closed_form=False)
    cw = ContinuousSolver(n, bounds)
    k = pi.insert_index
    methods: dict[str, Any] = {
        "hwbc": lambda i: hw.solve(stacks[i]).zeta,
        "hwbc_all_qp": lambda i: hw_qp.solve(stacks[i]).zeta,
        "cwbc_insert": lambda i: cw.insert(olds[i], k, news[i], pi.alphas[i]).zeta,
    }
    solvers: dict[str, Any] = {}
    if availability.get("daqp", {}).get("available"):
        solvers["daqp_hierarchy"] = peers.DaqpHierarchy(n, bounds)
    for b in peers.QPSOLVERS_BACKENDS:
        if availability.get(f"qpsolvers/{b}", {}).get("available"):
            solvers[f"qpsolvers/{b}"] = peers.QpsolversCascade(n, bounds, b)
    for p in peers.CASADI_PLUGINS:
        if availability.get(f"casadi/{p}", {}).get("available"):
            solvers[f"casadi/{p}"] = peers.CasadiCascade(n, bounds, p)
    for name, s in solvers.items():
        methods[name] = (lambda solver: lambda i: solver.solve(stacks[i]))(s)
    return methods, {"stacks": stacks, "solvers": solvers, "hwbc": hw}


def _agreement(stacks: list, hw: HierarchicalSolver, solvers: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Each peer's answer against HWBC's on every input."""
    ref = [hw.solve(st).zeta for st in stacks]
    out = {}
    for name, s in solvers.items():
        before = s.failures
        dz = dres = 0.0
        for st, z0 in zip(stacks, ref, strict=True):
            z = s.solve(st)
            dz = max(dz, float(np.abs(z - z0).max()))
            dres = max(dres, max(lv.residual_norm(z) - lv.residual_norm(z0) for lv in st))
        out[name] = {"max_abs_zeta_diff": dz, "worst_level_residual_excess": dres,
                     "failures_in_check": s.failures - before, "agrees": bool(dres <= AGREEMENT_TOL)}
    return out


def _paths(hw: HierarchicalSolver, stacks: list) -> dict[str, Any]:
    """How HWBC solved the inputs: share of steps that needed a QP, QPs per step."""
    qps = [hw.solve(st).diagnostics.qp_count for st in stacks]
    return {"steps": len(qps), "steps_with_a_qp": int(sum(q > 0 for q in qps)),
            "qps_per_step_mean": float(np.mean(qps)), "qps_per_step_max": int(max(qps))}


BIND_TOL = 1e-6
"""An inequality row or variable bound within this of a finite bound at HWBC's answer binds there."""


def _binds(stack: list, z: np.ndarray, bounds: Any) -> bool:
    """Does any inequality row of the stack, or any variable bound, hold at HWBC's answer ``z``?"""
    for lev in stack:
        if lev.J_ineq is None:
            continue
        v = lev.J_ineq @ z
        if np.any(np.abs(v - lev.lower_ineq) <= BIND_TOL) or np.any(np.abs(v - lev.upper_ineq) <= BIND_TOL):
            return True
    if bounds is not None:
        lb, ub = (np.asarray(b, dtype=float) for b in bounds)
        return bool(np.any(np.abs(z - lb) <= BIND_TOL) or np.any(np.abs(z - ub) <= BIND_TOL))
    return False


def _split_by_binding(pi: PaperInputs, methods: dict[str, Any], ctx: dict, rounds: int,
                      budget_s: float | None) -> dict[str, Any]:
    """The cascade methods timed again, separately on the inputs where rows bind at the answer and on the
    ones where nothing binds (each group interleaved on its own)."""
    hw = ctx["hwbc"]
    binding = [_binds(st, hw.solve(st).zeta, pi.bounds) for st in ctx["stacks"]]
    out: dict[str, Any] = {}
    for key, want in (("binding", True), ("nothing_binds", False)):
        idx = [i for i, b in enumerate(binding) if b == want]
        if not idx:
            out[key] = {"inputs": 0}
            continue
        timing = interleaved(methods, idx, rounds, seed=3, budget_s=budget_s)
        out[key] = {"inputs": len(idx),
                    "timing": {name: timing.stats(name).as_dict() for name in methods},
                    "ratios_to_hwbc": {name: _ratio(timing, name, "hwbc") for name in methods if name != "hwbc"},
                    "hwbc_paths": _paths(hw, [ctx["stacks"][i] for i in idx])}
    return out


def _ik_methods(pi: PaperInputs, availability: dict[str, dict[str, Any]]) -> tuple[dict[str, Any], dict]:
    sim = pi.sim
    sc, scene, tasks = sim.scenario, sim.scene, sim.tasks
    names = pi.stack_s2
    weights = [sc.weights[nm] for nm in names]
    n, bounds = pi.n, pi.bounds
    ws_full = WeightedSolver(n, bounds)
    ws_only = WeightedSolver(n, bounds)
    stacks = [pi.stack(i, names) for i in range(len(pi))]

    def owbc_step(i: int) -> np.ndarray:
        obs = scene.observe(pi.q[i], pi.v[i], pi.force[i])
        t = pi.t[i]
        return ws_full.solve([tasks[nm].level(obs, t) for nm in names], weights).zeta

    methods: dict[str, Any] = {"owbc_step": owbc_step,
                               "owbc_solve": lambda i: ws_only.solve(stacks[i], weights).zeta}
    failing: dict[str, Any] = {}
    if availability.get("pink", {}).get("available"):
        for solver in ("daqp", "proxqp"):
            if not availability.get(f"qpsolvers/{solver}", {}).get("available"):
                continue
            ik = peers.PinkIK(sim.robot, weights=dict(sc.weights), gains=dict(sc.gains),
                              ee_quaternion=sc.task("L_q").values["quaternion"], dt=1.0 / sc.rates.stack, solver=solver)
            methods[f"pink/{solver}"] = (lambda p: lambda i: p.step(pi.q[i], pi.tool_targets[i]))(ik)
            failing[f"pink/{solver}"] = ik
    return methods, failing


def run_paper_stack(pi: PaperInputs, availability: dict[str, dict[str, Any]], rounds: int,
                    budget_s: float | None = None) -> dict[str, Any]:
    """Time both groups and return their statistics, ratios, agreement and failures (JSON-ready)."""
    idx = list(range(len(pi)))
    methods, ctx = _cascade_methods(pi, availability)
    timing = interleaved(methods, idx, rounds, seed=1, budget_s=budget_s)
    agreement = _agreement(ctx["stacks"], ctx["hwbc"], ctx["solvers"])
    cascade = {
        "timing": {name: timing.stats(name).as_dict() for name in methods},
        "ratios_to_hwbc": {name: _ratio(timing, name, "hwbc") for name in methods if name != "hwbc"},
        "failures": {**{name: s.failures for name, s in ctx["solvers"].items()},
                     **{name: why for name, why in timing.failures.items()}},
        "agreement": agreement,
        "casadi_cold_recoveries": {name: s.recoveries for name, s in ctx["solvers"].items()
                                   if hasattr(s, "recoveries")},
        "hwbc_paths": _paths(ctx["hwbc"], ctx["stacks"]),
        "by_binding": _split_by_binding(pi, methods, ctx, rounds, budget_s),
    }
    ik_methods, iks = _ik_methods(pi, availability)
    ik_timing = interleaved(ik_methods, idx, rounds, seed=2, budget_s=budget_s)
    ws = WeightedSolver(pi.n, pi.bounds)
    w = [pi.sim.scenario.weights[nm] for nm in pi.stack_s2]
    diags = [ws.solve(pi.stack(i, pi.stack_s2), w).diagnostics for i in idx]
    statuses = [d.levels[0].status if d.levels else "?" for d in diags]
    ik = {
        "owbc_qp": {"statuses": {s: statuses.count(s) for s in sorted(set(statuses))},
                    "iterations_mean": float(np.mean([d.total_iterations for d in diags])),
                    "qps_per_step_mean": float(np.mean([d.qp_count for d in diags]))},
        "timing": {name: ik_timing.stats(name).as_dict() for name in ik_methods},
        "ratios_to_owbc_step": {name: _ratio(ik_timing, name, "owbc_step") for name in ik_methods
                                if name != "owbc_step"},
        "failures": {**{name: p.failures for name, p in iks.items()}, **dict(ik_timing.failures)},
    }
    return {"inputs": {"scenario": pi.scenario, "duration_s": pi.duration, "states": len(pi),
                       "t_first": pi.t[0], "t_last": pi.t[-1], "insert_time": pi.insert_time,
                       "stack_s1": list(pi.stack_s1), "stack_s2": list(pi.stack_s2),
                       "rows_s2": int(sum(pi.levels[0][nm].rows for nm in pi.stack_s2)), "n": pi.n},
            "rounds": rounds, "cascade": cascade, "ik": ik}


def _ratio(timing: Any, slow: str, fast: str) -> dict[str, float]:
    r = timing.ratio(slow, fast)
    return {"median": r.median, "q25": r.q25, "q75": r.q75, "samples": r.samples}
