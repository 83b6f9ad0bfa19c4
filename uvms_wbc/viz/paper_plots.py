"""The paper's figures of a run of its vision/force set-up, after its Sec. 5 (Figs. 4-16), and the overlay of
one of their quantities over several runs (:func:`plot_comparison`, Figs. 14-16). A paper figure number is in
a title only on the paper's own scenarios (:data:`~uvms_wbc.viz.plot_style.PAPER_SCENARIOS`).

===========================  =====================================================================  ============
file                         content                                                                paper
===========================  =====================================================================  ============
``tangential_moments.png``   ``x_n``, ``y_n`` [m] and their references                              Figs. 4, 9
``ee_quaternion.png``        E's attitude quaternion (w, x, y, z) in I and its reference            Figs. 5, 10
``normal_moment_force.png``  ``a_n`` [m] and the contact force [N] (true, measured, reference),     Figs. 6, 11
                             with L_f's insertion marked
``vehicle_velocity.png``     ``zeta[0:6]``: B's linear [m/s] and angular [rad/s] velocity in B      Figs. 7, 12
``joint_velocity.png``       ``zeta[6:]`` [rad/s]                                                   Figs. 8, 13
``ee_velocity_x.png``        E's linear velocity along the wall normal, in I [m/s]                  Fig. 16
===========================  =====================================================================  ============

Every plot shades the blends and marks where L_f enters the stack; every line is drawn decimated
(:func:`~uvms_wbc.viz.plot_style.decimate`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from uvms_wbc.sim.recorder import RunFileError
from uvms_wbc.viz import plot_style as style
from uvms_wbc.viz.plot_style import REF_STYLE, PlotError, figure, line, need, styled
from uvms_wbc.viz.run_data import ReplayRun, load_replay_run

if TYPE_CHECKING:
    from matplotlib.axes import Axes

FORCE_LEVEL = "L_f"
COMPARABLE = ("force", "force_measured", "a_n", "x_n", "y_n", "ee_velocity_x")


def insertion_times(run: ReplayRun, level: str = FORCE_LEVEL) -> list[float]:
    """Times [s] at which ``level`` starts to enter the stack.

    From ``level_position``: each row where the level becomes active; when that row ends (or lies in) a
    transition (finite ``alpha``), the transition's first row, since a level being blended in is recorded
    from its transition's first row (and, in run files written before the ``blending`` status, only once it
    is over). Without ``level_position``: the first event naming the level.
    """
    pos = run.get("level_position")
    names = run.attrs.get("level_names")
    if pos is not None and pos.ndim == 2 and isinstance(names, list) and level in names:
        active = pos[:, names.index(level)] >= 0
        alpha = run.get("alpha")
        moving = np.isfinite(alpha) if alpha is not None and alpha.ndim == 1 else np.zeros(len(active), bool)
        out = []
        for i in np.flatnonzero(active[1:] & ~active[:-1]) + 1:
            j = int(i) if moving[i] else int(i) - 1 if moving[i - 1] else int(i)
            if moving[j]:
                while j > 0 and moving[j - 1]:
                    j -= 1
            out.append(float(run.t[j]))
        return out
    out = [t for t, what in style.events(run) if level in what]
    return out[:1]


def _decorate(ax: Axes, run: ReplayRun, label_events: bool = False) -> None:
    """Shade the blends and mark L_f's insertion on ``ax``."""
    style.shade_blends(ax, run, label=label_events)
    for i, ti in enumerate(insertion_times(run)):
        ax.axvline(ti, color="tab:purple", linestyle=":", linewidth=1.4,
                   label=f"{FORCE_LEVEL} inserted" if label_events and i == 0 else None)


# ---------------------------------------------------------------------- one figure each
def _component_panels(run: ReplayRun, axes: list[Axes], values: np.ndarray, ref: np.ndarray | None,
                      labels: tuple[str, ...], unit: str, fontsize: int) -> None:
    """One panel per column of ``values`` (with its reference column, if any) against time."""
    for i, (ax, label) in enumerate(zip(axes, labels, strict=True)):
        line(ax, run.t, values[:, i], label=label, color="tab:blue")
        if ref is not None:
            line(ax, run.t, ref[:, i], label=f"{label} reference", **REF_STYLE)
        _decorate(ax, run, label_events=i == 0)
        ax.set_ylabel(f"{label} [{unit}]")
        ax.legend(loc="best", fontsize=fontsize)
    axes[-1].set_xlabel("time [s]")


@styled
def plot_tangential_moments(run: ReplayRun, path: Path) -> Path:
    """``x_n``, ``y_n`` [m] and their references against time."""
    s = need(run, "s", 2)
    s_ref = run.get("s_ref")
    fig, axes = figure(2)
    _component_panels(run, axes, s, s_ref if s_ref is not None and s_ref.ndim == 2 else None, ("x_n", "y_n"),
                      "m", 8)
    fig.suptitle(style.title(run, "Tangential image moments", "paper Figs. 4, 9"))
    return style.save(fig, path)


def _align_quaternions(quat: np.ndarray, ref: np.ndarray | None) -> np.ndarray:
    """Flip the sign of rows of ``quat`` (w, x, y, z) so each is in the reference's hemisphere (or, without
    a reference, continuous): q and -q are the same attitude."""
    out = np.array(quat, float)
    if ref is not None:
        out[np.einsum("ij,ij->i", out, ref) < 0] *= -1.0
        return out
    for k in range(1, len(out)):
        if out[k] @ out[k - 1] < 0:
            out[k] *= -1.0
    return out


@styled
def plot_ee_quaternion(run: ReplayRun, path: Path) -> Path:
    """E's unit quaternion (w, x, y, z) in I and its reference."""
    ref = run.get("quat_ee_ref")
    ref = ref if ref is not None and ref.ndim == 2 and ref.shape[1] == 4 else None
    quat = _align_quaternions(need(run, "quat_ee", 4), ref)
    fig, axes = figure(4, height=1.5)
    _component_panels(run, axes, quat, ref, ("q_w", "q_x", "q_y", "q_z"), "-", 7)
    fig.suptitle(style.title(run, "End-effector quaternion (E in I)", "paper Figs. 5, 10"))
    return style.save(fig, path)


@styled
def plot_normal_moment_force(run: ReplayRun, path: Path) -> Path:
    """``a_n`` [m] with its reference, and the normal contact force [N]: true, measured, reference."""
    s = need(run, "s", 3)
    force = need(run, "force_true")
    s_ref = run.get("s_ref")
    fig, axes = figure(2, height=2.6)
    ax = axes[0]
    line(ax, run.t, s[:, 2], color="tab:blue", label="a_n")
    if s_ref is not None and s_ref.ndim == 2 and s_ref.shape[1] >= 3:
        line(ax, run.t, s_ref[:, 2], label="a_n reference", **REF_STYLE)
    _decorate(ax, run, label_events=True)
    ax.set_ylabel("a_n [m]")
    ax.legend(loc="best", fontsize=8)
    ax = axes[1]
    measured = run.get("force_measured")
    if measured is not None:
        line(ax, run.t, measured, color="tab:orange", alpha=0.5, linewidth=0.8, label="measured")
    line(ax, run.t, force, color="tab:green", linewidth=1.6, label="true")
    ref = run.get("force_ref")
    if ref is not None:
        line(ax, run.t, ref, label="reference", **REF_STYLE)
    _decorate(ax, run, label_events=True)
    ax.set_ylabel("normal contact force [N]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="best", fontsize=8)
    fig.suptitle(style.title(run, "Normal image moment and contact force", "paper Figs. 6, 11"))
    return style.save(fig, path)


@styled
def plot_vehicle_velocity(run: ReplayRun, path: Path) -> Path:
    """``zeta[0:6]``: B's linear velocity (u, v, w) [m/s] and angular velocity (p, q, r) [rad/s], in B."""
    v = need(run, "v", 6)
    fig, axes = figure(2)
    for i, name in enumerate(("u", "v", "w")):
        line(axes[0], run.t, v[:, i], label=name)
    for i, name in enumerate(("p", "q", "r")):
        line(axes[1], run.t, v[:, 3 + i], label=name)
    axes[0].set_ylabel("linear, in B [m/s]")
    axes[1].set_ylabel("angular, in B [rad/s]")
    for i, ax in enumerate(axes):
        _decorate(ax, run, label_events=i == 0)
        ax.legend(loc="best", fontsize=8, ncol=4)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(style.title(run, "Vehicle velocities", "paper Figs. 7, 12"))
    return style.save(fig, path)


@styled
def plot_joint_velocity(run: ReplayRun, path: Path) -> Path:
    """``zeta[6:]``: the joint rates [rad/s]."""
    v = need(run, "v", 7)
    fig, axes = figure(1, height=3.5)
    ax = axes[0]
    for j in range(6, v.shape[1]):
        line(ax, run.t, v[:, j], label=f"q_{j - 5}")
    _decorate(ax, run, label_events=True)
    ax.set_ylabel("joint velocity [rad/s]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="best", fontsize=8, ncol=4)
    fig.suptitle(style.title(run, "Joint velocities", "paper Figs. 8, 13"))
    return style.save(fig, path)


def ee_velocity_normal(run: ReplayRun) -> tuple[np.ndarray, str]:
    """E's linear velocity along the wall normal, in I [m/s] (K,), and how it was obtained.

    From the robot of the run (``urdf`` attribute) and ``q``, ``v``: ``n^T J_m^I[:3] zeta`` with E's
    LOCAL_WORLD_ALIGNED Jacobian; without ``v`` or the frame, by central differences of ``p_ee``. The normal
    is ``wall_normal_I``, or I's x axis (the paper's Fig. 16) when the run does not give it.
    """
    normal = run.attrs.get("wall_normal_I")
    try:
        n = np.asarray(normal, float).reshape(3)
        n = n / np.linalg.norm(n)
        axis = "wall normal"
    except (TypeError, ValueError):
        n, axis = np.array([1.0, 0.0, 0.0]), "x axis of I"
    v = run.get("v")
    try:
        robot = run.robot_models()
    except RunFileError:
        robot = None
    if v is not None and robot is not None and robot.ee_frame_id is not None and v.shape[1] == robot.model.nv:
        model, data = robot.model, robot.model.createData()
        out = np.empty(len(run.t))
        for k, (qk, vk) in enumerate(zip(run["q"], v, strict=True)):
            pin.forwardKinematics(model, data, qk, vk)
            out[k] = n @ pin.getFrameVelocity(model, data, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED).linear
        return out, f"along the {axis}, from J_m^I zeta"
    p = need(run, "p_ee", 3)
    if len(run.t) < 2:
        raise PlotError(f"{run.path}: one row is not enough to differentiate 'p_ee'")
    return np.gradient(p @ n, run.t), f"along the {axis}, finite differences of p_ee"


@styled
def plot_ee_velocity_x(run: ReplayRun, path: Path) -> Path:
    """E's velocity along the wall normal (the force direction) [m/s]."""
    vel, how = ee_velocity_normal(run)
    fig, axes = figure(1, height=3.2)
    ax = axes[0]
    line(ax, run.t, vel, color="tab:red", label="v_E . n")
    _decorate(ax, run, label_events=True)
    ax.set_ylabel("E velocity along n, in I [m/s]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="best", fontsize=8)
    fig.suptitle(style.title(run, f"End-effector velocity {how}", "paper Fig. 16"))
    return style.save(fig, path)


FIGURES: dict[str, Callable[[ReplayRun, Path], Path]] = {
    "tangential_moments.png": plot_tangential_moments,
    "ee_quaternion.png": plot_ee_quaternion,
    "normal_moment_force.png": plot_normal_moment_force,
    "vehicle_velocity.png": plot_vehicle_velocity,
    "joint_velocity.png": plot_joint_velocity,
    "ee_velocity_x.png": plot_ee_velocity_x,
}
PAPER_FIGURES = tuple(FIGURES)
"""The figures of the paper's vision/force set-up: drawn only for a run with it (a camera)."""


# ---------------------------------------------------------------------- several runs
def _quantity(run: ReplayRun, quantity: str) -> tuple[np.ndarray, str]:
    if quantity == "force":
        return need(run, "force_true"), "normal contact force [N]"
    if quantity == "force_measured":
        return need(run, "force_measured"), "measured normal force [N]"
    if quantity in ("a_n", "x_n", "y_n"):
        return need(run, "s", 3)[:, ("x_n", "y_n", "a_n").index(quantity)], f"{quantity} [m]"
    if quantity == "ee_velocity_x":
        return ee_velocity_normal(run)[0], "E velocity along the wall normal [m/s]"
    raise ValueError(f"unknown quantity {quantity!r} (one of {', '.join(COMPARABLE)})")


@styled
def plot_comparison(run_dirs: dict[str, str | Path], out_path: str | Path, quantity: str = "force") -> Path:
    """Overlay ``quantity`` of several runs (``{label: run folder}``) in one PNG at ``out_path``: the contact
    force (paper Figs. 14, 15), or ``force_measured``, ``a_n``, ``x_n``, ``y_n``, ``ee_velocity_x`` (Fig. 16).
    The runs are named by their controller in upper case and drawn in :data:`~uvms_wbc.viz.plot_style.RUN_STYLES`
    (widest first); the first run's reference (``force_ref`` or ``s_ref``) is drawn dashed and each run's L_f
    insertion dotted in its colour.
    """
    if quantity not in COMPARABLE:
        raise ValueError(f"unknown quantity {quantity!r} (one of {', '.join(COMPARABLE)})")
    if not run_dirs:
        raise ValueError("plot_comparison needs at least one run")
    runs = {label: load_replay_run(d) for label, d in run_dirs.items()}
    fig, axes = figure(1, height=3.6)
    ax = axes[0]
    ylabel = quantity
    names = []
    for i, (label, run) in enumerate(runs.items()):
        values, ylabel = _quantity(run, quantity)
        suffix = "" if run.complete else f" (stopped at {float(run.t[-1]):.1f} s)"
        name = style.run_label(label, run)
        names.append(name)
        look = style.RUN_STYLES[i % len(style.RUN_STYLES)]
        line(ax, run.t, values, label=f"{name}{suffix}", zorder=2 + i, **look)
        for ti in insertion_times(run):
            ax.axvline(ti, color=look["color"], linestyle=":", linewidth=1.0)
        if i == 0:
            ref = run.get("force_ref") if quantity.startswith("force") else None
            if quantity in ("a_n", "x_n", "y_n") and run.get("s_ref") is not None:
                ref = run["s_ref"][:, ("x_n", "y_n", "a_n").index(quantity)]
            if ref is not None:
                line(ax, run.t, ref, label="reference", zorder=10, **REF_STYLE)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.legend(loc="best")
    first = next(iter(runs.values()))
    paper = "   [paper Figs. 14, 15]" if style.is_paper_scenario(first) else ""
    fig.suptitle(f"{ylabel.split(' [')[0].capitalize()}: {', '.join(names)} — {style.scenario_name(first)}{paper}")
    return style.save(fig, Path(out_path))
