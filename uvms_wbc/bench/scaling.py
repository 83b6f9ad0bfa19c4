"""Per-step cost against the number of levels and the number of variables, with fitted exponents.

- Levels (1 to 20): random stacks of ``n`` variables under hard bounds ``|zeta_i| <= 1``, two rows per
  level, inequality (two-sided) and equality levels alternating, all drawn around one point that meets
  them (:func:`random_stack`): the inequality rows cut the unconstrained answer, so QPs are solved. The
  stack of L levels is the first L levels of a 20-level stack, so each added level only appends.
- Variables (12 to 48): the paper's vehicle with 1 to 7 arms (:mod:`.multi_arm`) at random postures, a
  five-level stack shaped like the paper's: each tool's linear speed within 0.2 m/s (inequality), each
  E's angular velocity, each E's linear velocity (references up to 0.4 m/s, so they meet the speed
  limit), vehicle roll and pitch rates, vehicle linear velocity; hard velocity bounds as in the model.

Every method is timed round-robin on the same inputs (:func:`~uvms_wbc.bench.timing.interleaved`); the
fit is ``t = a x^b`` over the medians (``b`` the exponent), and ``t = c + s x`` gives the fixed cost and
the cost per level.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from uvms_wbc.bench.timing import fit_affine, fit_power_law, interleaved
from uvms_wbc.solvers import HierarchicalSolver, Level

Bounds = tuple[np.ndarray, np.ndarray]


def random_stack(n: int, levels: int, rng: np.random.Generator, rows: int = 2) -> list[Level]:
    """A random stack of ``levels`` levels of ``rows`` rows on ``n`` variables (see the module docstring).

    Every level can be met: all are drawn around one point ``z_ref`` inside the bounds (equalities through
    it, inequality intervals containing it, one side of each within 0.05 of it), so the cascade's
    difficulty is in the inequality rows that the unconstrained answer violates, not in degenerate,
    conflicting rows (on which every solver here, ours included, can stall).
    """
    z_ref = rng.uniform(-0.5, 0.5, n)
    out = []
    for k in range(levels):
        J = rng.standard_normal((rows, n)) / np.sqrt(n)
        c = J @ z_ref
        if k % 2 == 0:
            near = rng.uniform(0.0, 0.05, rows)
            far = rng.uniform(0.1, 0.5, rows)
            flip = rng.random(rows) < 0.5
            lower = np.where(flip, c - near, c - far)
            upper = np.where(flip, c + far, c + near)
            out.append(Level(J, lower, upper, f"ineq{k}"))
        else:
            out.append(Level.equality(J, c, f"eq{k}"))
    return out


def random_bounds(n: int) -> Bounds:
    """``|zeta_i| <= 1``."""
    return -np.ones(n), np.ones(n)


def multi_arm_stacks(arms: int, count: int, rng: np.random.Generator) -> tuple[int, Bounds, list[list[Level]]]:
    """``count`` five-level stacks of the ``arms``-arm vehicle at random postures: ``(nv, bounds, stacks)``."""
    import tempfile
    from pathlib import Path

    import pinocchio as pin

    from uvms_wbc.bench.multi_arm import arm_prefix, write_multi_arm_urdf
    from uvms_wbc.model import load_uvms

    with tempfile.TemporaryDirectory() as tmp:
        robot = load_uvms(write_multi_arm_urdf(arms, Path(tmp) / f"uvms_{arms}_arms.urdf"))
    model, data = robot.model, robot.data
    nv = model.nv
    ee = [model.getFrameId(arm_prefix(k) + "E") for k in range(1, arms + 1)]
    tips = [model.getFrameId(arm_prefix(k) + "tool_tip") for k in range(1, arms + 1)]
    b = robot.bounds
    bounds = (np.asarray(b.velocity_lower, float), np.asarray(b.velocity_upper, float))
    stacks = []
    for _ in range(count):
        q = robot.configuration(position=rng.normal(size=3), rpy=rng.uniform(-0.1, 0.1, 3),
                                joints=rng.uniform(-1.5, 1.5, robot.n_joints))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        lwa = pin.LOCAL_WORLD_ALIGNED
        J_tip = np.vstack([pin.getFrameJacobian(model, data, f, lwa)[:3] for f in tips])
        J_ee = [pin.getFrameJacobian(model, data, f, lwa) for f in ee]
        J_ang = np.vstack([J[3:] for J in J_ee])
        J_lin = np.vstack([J[:3] for J in J_ee])
        speed = 0.2
        omega = 0.3 * rng.standard_normal(3 * arms)
        vel = rng.uniform(-0.4, 0.4, 3 * arms)
        J_att = np.zeros((2, nv))
        J_att[0, 3] = J_att[1, 4] = 1.0
        J_pos = np.zeros((3, nv))
        J_pos[:, :3] = np.eye(3)
        stacks.append([
            Level(J_tip, -speed, speed, "tool_speed"),
            Level.equality(J_ang, omega, "ee_orientation"),
            Level.equality(J_lin, vel, "ee_position"),
            Level.equality(J_att, 0.05 * rng.standard_normal(2), "attitude"),
            Level.equality(J_pos, np.zeros(3), "vehicle_hold"),
        ])
    return nv, bounds, stacks


MethodFactory = Callable[[int, Bounds], Callable[[list[Level]], Any]]


def cascade_methods(availability: dict[str, dict[str, Any]], qpsolvers_backend: str = "daqp",
                    casadi_plugin: str = "qpoases") -> dict[str, MethodFactory]:
    """The methods the scaling compares: HWBC and each available peer (one back-end per family)."""
    from uvms_wbc.bench import peers

    out: dict[str, MethodFactory] = {
        "hwbc": lambda n, bounds: HierarchicalSolver(n, bounds).solve,
    }
    if availability.get("daqp", {}).get("available"):
        out["daqp_hierarchy"] = lambda n, bounds: peers.DaqpHierarchy(n, bounds).solve
    if availability.get(f"qpsolvers/{qpsolvers_backend}", {}).get("available"):
        out[f"qpsolvers/{qpsolvers_backend}"] = (
            lambda n, bounds: peers.QpsolversCascade(n, bounds, qpsolvers_backend).solve)
    if availability.get(f"casadi/{casadi_plugin}", {}).get("available"):
        out[f"casadi/{casadi_plugin}"] = lambda n, bounds: peers.CasadiCascade(n, bounds, casadi_plugin).solve
    return out


def _measure_point(factories: dict[str, MethodFactory], n: int, bounds: Bounds, stacks: Sequence[list[Level]],
                   rounds: int, seed: int) -> dict[str, Any]:
    methods = {name: f(n, bounds) for name, f in factories.items()}
    timing = interleaved(methods, stacks, rounds, seed=seed)
    out: dict[str, Any] = {"timing": {name: timing.stats(name).as_dict() for name in methods},
                           "failures": dict(timing.failures)}
    if "hwbc" in factories:  # how HWBC solved them: QPs and ProxSuite iterations per step (not timed)
        hw = HierarchicalSolver(n, bounds)
        qps, its, errors = [], [], 0
        for st in stacks:
            try:
                d = hw.solve(st).diagnostics
            except Exception:  # a solver error is a result here
                errors += 1
                continue
            qps.append(d.qp_count)
            its.append(d.total_iterations)
        out["hwbc_paths"] = {"qps_per_step_mean": float(np.mean(qps)) if qps else float("nan"),
                             "iterations_per_step_mean": float(np.mean(its)) if its else float("nan"),
                             "errors": errors}
    return out


def _fits(xs: list[int], points: list[dict[str, Any]], names: Sequence[str]) -> dict[str, Any]:
    fits = {}
    for name in names:
        ys = [p["timing"].get(name, {}).get("median_us", float("nan")) for p in points]
        fits[name] = {**fit_power_law(xs, ys), **{k + "_us": v for k, v in fit_affine(xs, ys).items()}}
    return fits


def levels_scaling(level_counts: Sequence[int], *, n: int, inputs: int, rounds: int,
                   factories: dict[str, MethodFactory], seed: int = 7) -> dict[str, Any]:
    """Median step time per method against the number of levels, and the fits."""
    rng = np.random.default_rng(seed)
    full = [random_stack(n, max(level_counts), rng) for _ in range(inputs)]
    bounds = random_bounds(n)
    points = []
    for L in level_counts:
        stacks = [s[:L] for s in full]
        p = _measure_point(factories, n, bounds, stacks, rounds, seed + L)
        p["levels"] = int(L)
        points.append(p)
    xs = [p["levels"] for p in points]
    return {"axis": "levels", "n": n, "rows_per_level": 2, "inputs": inputs, "rounds": rounds, "points": points,
            "fits": _fits(xs, points, list(factories))}


def variables_scaling(arm_counts: Sequence[int], *, inputs: int, rounds: int,
                      factories: dict[str, MethodFactory], seed: int = 11) -> dict[str, Any]:
    """Median step time per method against the number of variables (vehicles with 1 to 7 arms), and the fits."""
    rng = np.random.default_rng(seed)
    points = []
    for k in arm_counts:
        nv, bounds, stacks = multi_arm_stacks(k, inputs, rng)
        p = _measure_point(factories, nv, bounds, stacks, rounds, seed + k)
        p["arms"], p["variables"], p["rows"] = int(k), int(nv), int(sum(lv.rows for lv in stacks[0]))
        points.append(p)
    xs = [p["variables"] for p in points]
    return {"axis": "variables", "levels": 5, "inputs": inputs, "rounds": rounds, "points": points,
            "fits": _fits(xs, points, list(factories))}
