"""The Python stack API on UVMS-shaped stacks whose inequality rows bind, against the peers, Level construction
included.

Each control step hands every method the same float64 numpy arrays (J, lower, upper of six levels on 12
variables, the paper's S2 shape: L_c two two-sided rows on top, L_f, L_q, L_pn, L_ps, L_pr; rows of unit
norm), under the bounds ``|zeta_i| <= 1``. Every method builds the six :class:`~uvms_wbc.solvers.Level` from
them (the checked constructor) and solves: ours is ``HierarchicalSolver.solve(levels)``; the peers are those
of :mod:`uvms_wbc.bench.peers` (DAQP's hierarchical mode, the cascade as one CasADi function on qpOASES, the
textbook cascade through qpsolvers on DAQP). DAQP is also timed on the bare arrays (its call alone, no Level).
TSID is listed with the reason it cannot take the stack.

Stacks (300 steps each, Jacobians and targets drifting slowly, so warm starts see a control loop):

- ``bind-steady``: the top rows bind at every step (L_c narrow, centred away from what the levels below ask);
- ``bind-changing``: L_c's centre swings from +-1 through 0 to -+1 and back, so which of its bounds hold (and
  which velocity bounds) changes along the sequence;
- ``bind-steady-2``: the first with another seed.

Per method and stack: the median over interleaved rounds of the mean time per step [us], and the answer
against ours (worst level-residual excess, relative). Usage:
``python benchmarks/bench_stack_api.py [--rounds N] [--steps N] [--json PATH]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from uvms_wbc.bench.peers import CasadiCascade, DaqpHierarchy, QpsolversCascade, peer_availability
from uvms_wbc.bench.timing import interleaved
from uvms_wbc.solvers import HierarchicalSolver, Level
from uvms_wbc.solvers.exceptions import InfeasibleStackWarning

N = 12
SPEC = [("L_c", 2, "ineq"), ("L_f", 1, "eq"), ("L_q", 3, "eq"), ("L_pn", 1, "eq"), ("L_ps", 2, "eq"),
        ("L_pr", 2, "upper")]  # fmt: skip
Raw = list[tuple[np.ndarray, np.ndarray, np.ndarray, str]]


def sequence(steps: int, seed: int, changing: bool) -> list[Raw]:
    """``steps`` steps of raw arrays (J, lower, upper, name) per level (see the module docstring)."""
    rng = np.random.default_rng(seed)
    out: list[Raw] = []
    base = [
        (
            name,
            rng.standard_normal((m, N)),
            rng.standard_normal((m, N)),
            0.3 * rng.standard_normal(m),
            rng.uniform(0, 2 * np.pi),
            kind,
        )
        for name, m, kind in SPEC
    ]
    for k in range(steps):
        t = 0.01 * k
        step: Raw = []
        for i, (name, J0, dJ, c0, ph, kind) in enumerate(base):
            J = J0 + 0.05 * math.sin(0.7 * t + ph) * dJ
            J = J / np.linalg.norm(J, axis=1, keepdims=True)
            c = c0 + 0.1 * math.sin(t + ph)
            if i == 0:  # L_c: narrow band, centred off what the lower levels want
                swing = math.sin(2 * math.pi * k / steps) if changing else 1.0
                c = np.array([1.0, -1.0]) * swing + 0.1 * math.sin(t + ph)
                step.append((J, c - 0.02, c + 0.02, name))
            elif kind == "eq":
                step.append((J, c, c.copy(), name))
            else:
                step.append((J, np.full(c.shape, -np.inf), c + 5.0, name))
        out.append(step)
    return out


def levels_of(raw: Raw) -> list[Level]:
    """The six levels, by the checked constructor."""
    return [Level(J, lo, hi, name) for J, lo, hi, name in raw]


def daqp_bare(bounds: tuple[np.ndarray, np.ndarray]) -> Callable[[Raw], np.ndarray]:
    """DAQP's hierarchical call on the arrays themselves (bounds as a hard first level), no Level."""
    import daqp

    sizes = [N] + [m for _, m, _ in SPEC]
    bp = np.cumsum(sizes).astype(np.int32)
    sense0 = np.full(int(bp[-1]), 8, dtype=np.int32)
    sense0[:N] = 0
    eye = np.eye(N)

    def call(raw: Raw) -> np.ndarray:
        A = np.vstack([eye, *(r[0] for r in raw)])
        lo = np.clip(np.concatenate([bounds[0], *(r[1] for r in raw)]), -1e30, 1e30)
        hi = np.clip(np.concatenate([bounds[1], *(r[2] for r in raw)]), -1e30, 1e30)
        x, _, _, _ = daqp.solve(None, None, A, hi, lo, sense0.copy(), bp, primal_tol=1e-10)
        return np.asarray(x)

    return call


def methods_for(
    bounds: tuple[np.ndarray, np.ndarray], avail: dict[str, dict[str, Any]]
) -> tuple[dict[str, Callable[[Raw], Any]], dict[str, str]]:
    """The timed calls (each from raw arrays) and the peers skipped, with the reason."""
    ours = HierarchicalSolver(N, bounds)
    methods: dict[str, Callable[[Raw], Any]] = {"ours": lambda raw: ours.solve(levels_of(raw)).zeta}
    skipped: dict[str, str] = {}
    if avail.get("daqp", {}).get("available"):
        dq = DaqpHierarchy(N, bounds)
        methods["daqp"] = lambda raw: dq.solve(levels_of(raw))
        methods["daqp (bare arrays, no Level)"] = daqp_bare(bounds)
    else:
        skipped["daqp"] = avail.get("daqp", {}).get("reason", "not installed")
    if avail.get("casadi/qpoases", {}).get("available"):
        ca = CasadiCascade(N, bounds, "qpoases")
        methods["casadi/qpoases"] = lambda raw: ca.solve(levels_of(raw))
    else:
        skipped["casadi/qpoases"] = avail.get("casadi/qpoases", {}).get("reason", "not installed")
    if avail.get("qpsolvers/daqp", {}).get("available"):
        qs = QpsolversCascade(N, bounds, "daqp")
        methods["qpsolvers/daqp"] = lambda raw: qs.solve(levels_of(raw))
    else:
        skipped["qpsolvers/daqp"] = avail.get("qpsolvers/daqp", {}).get("reason", "not installed")
    skipped["tsid"] = avail.get("tsid", {}).get("reason", "no adapter")
    return methods, skipped


def _excess(raw: Raw, z: np.ndarray, z_ours: np.ndarray) -> float:
    """Worst relative excess of a level's residual at z over ours, lexicographically (0: as good as ours)."""
    for J, lo, hi, _ in raw:
        a, b = (np.linalg.norm(v - np.clip(v, lo, hi)) for v in (J @ z, J @ z_ours))
        if abs(a - b) > 1e-6 * (1.0 + b):
            return float((a - b) / (1.0 + b))
    return 0.0


def run(steps: int, rounds: int) -> dict[str, Any]:
    """Every stack, every method: timings and agreement."""
    bounds = (-np.ones(N), np.ones(N))
    avail = peer_availability()
    stacks = {
        "bind-steady": sequence(steps, 0, False),
        "bind-changing": sequence(steps, 1, True),
        "bind-steady-2": sequence(steps, 2, False),
    }
    out: dict[str, Any] = {"stacks": {}}
    for name, seq in stacks.items():
        methods, skipped = methods_for(bounds, avail)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", InfeasibleStackWarning)
            timing = interleaved(methods, seq, rounds, warmup=1)
            probe = HierarchicalSolver(N, bounds)
            zs = [probe.solve(levels_of(r)) for r in seq]
        qp = sum(r.diagnostics.qp_count for r in zs) / len(seq)
        binding = sum(_binds(r, res.zeta) for r, res in zip(seq, zs, strict=True)) / len(seq)
        rows: dict[str, Any] = {}
        for m, call in methods.items():
            st = timing.stats(m)
            worst = max(_excess(r, np.asarray(call(r)), res.zeta) for r, res in zip(seq[::10], zs[::10], strict=True))
            rows[m] = {
                "median_us": st.median * 1e6,
                "iqr_us": st.iqr * 1e6,
                "x_ours": timing.ratio(m, "ours").median,
                "worst_excess": worst,
                "failures": timing.failures.get(m, ""),
            }
        out["stacks"][name] = {"methods": rows, "skipped": skipped, "qp_per_step": qp, "binding_share": binding}
    return out


def _binds(raw: Raw, z: np.ndarray) -> bool:
    """Does a top row sit at a bound (within 1e-6) at z?"""
    J, lo, hi, _ = raw[0]
    v = J @ z
    return bool(np.any(np.abs(v - lo) < 1e-6) or np.any(np.abs(v - hi) < 1e-6) or np.any(v < lo) or np.any(v > hi))


def markdown(res: dict[str, Any], command: str, seconds: float) -> str:
    """The report's section."""
    lines = [
        f"Command: `{command}` ({seconds:.0f} s). Machine: {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load average {', '.join(f'{x:.1f}' for x in os.getloadavg())} at the end.",
        "",
    ]
    for name, s in res["stacks"].items():
        lines += [
            f"**{name}**: top rows binding at our answer on {100 * s['binding_share']:.0f} % of the steps; "
            f"ours solved {s['qp_per_step']:.2f} ProxSuite QPs per step.",
            "",
            "| method | median [us/step] | IQR [us] | x ours | worst level-residual excess over ours |",
            "|---|---|---|---|---|",
        ]
        for m, r in s["methods"].items():
            fail = f" (failed: {r['failures']})" if r["failures"] else ""
            lines.append(
                f"| {m}{fail} | {r['median_us']:.0f} | {r['iqr_us']:.0f} | {r['x_ours']:.2f} | "
                f"{r['worst_excess']:.1e} |"
            )
        for m, why in s["skipped"].items():
            lines.append(f"| {m}: skipped ({why}) | - | - | - | - |")
        lines.append("")
    return "\n".join(lines)


def paper(rounds: int) -> dict[str, float]:
    """HWBC (S2) and the CWBC insertion step on the paper's 24 closed-loop states, the bench's inputs
    (:func:`uvms_wbc.bench.inputs.paper_inputs`): median per-round mean per call [us] and their paired ratio.
    Runs on any checkout of the package (to compare before and after a change, run it on each)."""
    from uvms_wbc.bench.inputs import paper_inputs
    from uvms_wbc.solvers import ContinuousSolver

    pi = paper_inputs(24)
    s2 = [pi.stack(i, pi.stack_s2) for i in range(len(pi))]
    s1 = [pi.stack(i, pi.stack_s1) for i in range(len(pi))]
    new = [pi.levels[i][pi.insert_task] for i in range(len(pi))]
    hw, cw = HierarchicalSolver(pi.n, pi.bounds), ContinuousSolver(pi.n, pi.bounds)
    k = pi.insert_index
    timing = interleaved(
        {"hwbc": lambda i: hw.solve(s2[i]), "cwbc_insert": lambda i: cw.insert(s1[i], k, new[i], pi.alphas[i])},
        list(range(len(pi))),
        rounds,
        warmup=2,
    )
    return {
        "hwbc_us": timing.stats("hwbc").median * 1e6,
        "cwbc_insert_us": timing.stats("cwbc_insert").median * 1e6,
        "cwbc_over_hwbc": timing.ratio("cwbc_insert", "hwbc").median,
        "hwbc_qp_per_step": sum(hw.solve(s).diagnostics.qp_count for s in s2) / len(s2),
    }


def main(argv: list[str] | None = None) -> int:
    """Run and print the report section (and write JSON with --json)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--json", default="")
    ap.add_argument("--md", default="", help="also write the section to this file (qpOASES prints on stdout)")
    ap.add_argument("--paper", action="store_true", help="time HWBC and CWBC on the paper's states instead")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    if a.paper:
        print(json.dumps(paper(a.rounds)))
        return 0
    res = run(a.steps, a.rounds)
    command = "python benchmarks/bench_stack_api.py " + " ".join(sys.argv[1:] if argv is None else argv)
    text = markdown(res, command.strip(), time.perf_counter() - t0)
    print(text)
    if a.md:
        with open(a.md, "w") as f:
            f.write(text + "\n")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
