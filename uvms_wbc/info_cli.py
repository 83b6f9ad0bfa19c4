"""``uvms-wbc info``: a model's summary, its checks and a free decay.

It prints the bodies (mass, volume, buoyancy and where each came from), the joint limits, the resolved
end-effector and tool frames, the thrusters (position, direction, limits), the unactuated wrench directions,
the trim at level in an arm posture (``--joints``, else a scenario's initial joints with ``--scenario``, else
the middle of each joint's range) and a free decay from it; then every warning
(:func:`uvms_wbc.model.checks.model_warnings`). ``--check`` makes the exit code say whether there was one.
"""

from __future__ import annotations

import argparse

import numpy as np

from uvms_wbc import cli_args
from uvms_wbc._version import __version__
from uvms_wbc.exceptions import ParameterError


def add_info_parser(sub: argparse._SubParsersAction) -> None:
    """The ``info`` subcommand and its options."""
    info = sub.add_parser("info", help="the model: bodies, limits, frames, thrusters, trim, checks and a free decay")
    info.add_argument("--urdf", default=None, help="URDF of another UVMS (default: the paper's, or the scenario's)")
    info.add_argument("--params", default=None, help="its parameter file (TOML)")
    info.add_argument(
        "--scenario",
        default=None,
        help="a shipped scenario or scenario file: its robot and its initial joints as the trim posture",
    )
    info.add_argument("--duration", type=cli_args.duration, default=1.0, help="free-decay duration [s]")
    info.add_argument(
        "--joints",
        type=cli_args.float_list,
        default=None,
        help="arm posture of the trim check, comma-separated [rad] (default: the scenario's initial "
        "joints, else the middle of each joint's range)",
    )
    info.add_argument(
        "--check", action="store_true", help="exit 1 when any warning is printed (0 otherwise), for scripts and CI"
    )
    info.set_defaults(func=cmd_info)


def _robot_and_posture(args: argparse.Namespace):
    """The robot and the trim posture [rad] the options name."""
    from uvms_wbc.model import load_uvms
    from uvms_wbc.model.checks import mid_range

    if args.scenario is not None:
        from uvms_wbc.sim.components import load_robot
        from uvms_wbc.sim.scenario import load_scenario, with_model

        scenario = with_model(load_scenario(args.scenario), args.urdf, args.params)
        robot = load_robot(scenario)
        joints = scenario.initial.joints
        source = f"scenario {scenario.name!r} [initial] joints"
        if joints is None:
            joints, source = np.zeros(robot.n_joints), f"scenario {scenario.name!r}: no [initial] joints, zeros"
    else:
        robot = load_uvms(args.urdf, args.params)
        joints, source = mid_range(robot), "the middle of each joint's range"
    if args.joints is not None:
        joints, source = np.asarray(args.joints, float), "--joints"
    if joints.size != robot.n_joints:
        raise ParameterError(
            f"{'--joints' if args.joints is not None else source}: {joints.size} angles for a "
            f"robot with {robot.n_joints} joints"
        )
    return robot, np.asarray(joints, float), source


def cmd_info(args: argparse.Namespace) -> int:
    """Print the model, its checks and a free decay; with ``--check``, 1 if any warning was printed."""
    from uvms_wbc.model.checks import model_warnings
    from uvms_wbc.model.trim import trim_report
    from uvms_wbc.sim import free_decay

    robot, joints, source = _robot_and_posture(args)
    s = robot.summary()
    print(f"uvms_wbc {__version__}: model summary")
    print(f"  configuration nq = {s['nq']}, velocity nv = {s['nv']} (6 vehicle + {s['joints']} joints)")
    _print_bodies(robot)
    g = float(np.linalg.norm(robot.gravity_I))
    print(f"  total mass {s['total_mass']:.2f} kg, weight {s['total_mass'] * g:.1f} N")
    print(
        f"  displaced volume {s['displaced_volume']:.4f} m^3, buoyancy {s['buoyancy']:.1f} N, "
        f"net buoyancy {s['net_buoyancy']:+.1f} N"
    )
    print(f"  hydrodynamic elements: {', '.join(s['hydro_elements'])}")
    q = robot.configuration(joints=joints)
    _print_joints_and_frames(robot, q)
    _print_thrusters(robot)
    trim = trim_report(robot, joints)
    print(f"  trim posture ({source}): [{', '.join(f'{x:.3g}' for x in joints)}] rad")
    _print_actuation_and_trim(robot, joints, trim)
    warnings = model_warnings(robot, joints, trim)
    for text in warnings:
        print(f"  WARNING: {text}")
    if not warnings:
        print("  checks: no warnings")
    v = np.zeros(robot.nv)
    v[0], v[5], v[6:] = 0.5, 0.2, 0.3
    trace = free_decay(robot, q, v, duration=args.duration)
    print(
        f"\nfree decay for {args.duration:g} s from the trim posture with surge 0.5 m/s, yaw 0.2 rad/s, joints "
        "0.3 rad/s (RK4, 1 ms):"
    )
    print(f"  {'t [s]':>6s} {'kinetic [J]':>12s} {'potential [J]':>14s} {'total [J]':>11s}")
    for t, ke, pe, tot in zip(trace.t, trace.kinetic, trace.potential, trace.total, strict=True):
        print(f"  {t:6.2f} {ke:12.4f} {pe:14.4f} {tot:11.4f}")
    lost = trace.total[0] - trace.total[-1]
    print(
        f"  dissipated by damping and friction: {lost:.4f} J "
        f"({100 * lost / trace.kinetic[0]:.1f} % of the initial kinetic energy)"
    )
    return 1 if args.check and warnings else 0


def _print_bodies(robot) -> None:
    from uvms_wbc.model.checks import body_rows

    g = float(np.linalg.norm(robot.gravity_I))
    print("  bodies (joint [links]: mass, displaced volume, buoyancy, buoyancy - weight; where they come from):")
    for r in body_rows(robot):
        print(
            f"    {r.joint:<12s} [{', '.join(r.links)}]: {r.mass:.2f} kg ({r.mass_source}), {r.volume:.5f} m^3, "
            f"{r.buoyancy:.1f} N ({r.volume_source}), net {r.buoyancy - r.mass * g:+.1f} N; added mass and damping: "
            f"{r.hydro_source}"
        )


def _print_joints_and_frames(robot, q: np.ndarray) -> None:
    from uvms_wbc.model.checks import frame_description, joint_limit_rows

    print("  joint limits (position [rad] / [deg], rate [rad/s], effort [N m]):")
    for name, lo, hi, rate, effort in joint_limit_rows(robot):
        print(
            f"    {name:<12s} [{lo:+.3f}, {hi:+.3f}] rad = [{np.rad2deg(lo):+.1f}, {np.rad2deg(hi):+.1f}] deg, "
            f"{rate:g} rad/s, {effort:g} N m"
        )
    print(f"  end-effector frame: {frame_description(robot, robot.ee_frame_id, q)}")
    print(f"  tool frame: {frame_description(robot, robot.tool_frame_id, q)}")


def _print_thrusters(robot) -> None:
    t = robot.thrusters
    if t is None:
        print("  thrusters: none defined")
        return
    print(f"  thrusters ({len(t.names)}, thrust map rank {t.rank}): {', '.join(t.names)}")
    layout = t.layout
    for name, p, d, lo, hi in zip(
        t.names, layout.positions, layout.directions, t.min_thrust, t.max_thrust, strict=True
    ):
        print(
            f"    {name:<16s} at [{', '.join(f'{x:+.3f}' for x in p)}] m, direction "
            f"[{', '.join(f'{x:+.3f}' for x in d)}] in B, thrust [{lo:g}, {hi:g}] N"
        )
    cap = robot.bounds.effort_upper[:6]
    print("  max wrench per axis [N, N m]: " + " ".join(f"{c:.0f}" for c in cap))


def _print_actuation_and_trim(robot, joints: np.ndarray, trim) -> None:
    from uvms_wbc.model.trim import unactuated_axes

    weak = [(name, frac) for name, frac in unactuated_axes(robot) if frac < 0.5]
    if robot.thrusters is not None and robot.thrusters.rank < 6:
        U = robot.thrusters.unactuated_basis
        print(
            f"  unactuated wrench directions in B (left null space of the thrust map, {U.shape[1]}), "
            "left to the restoring forces:"
        )
        for u in U.T:
            print("    [" + " ".join(f"{x:+.3f}" for x in u) + "]  (Fx Fy Fz Mx My Mz)")
        print(
            "  mostly unactuated axes (actuated fraction < 0.5): "
            + ", ".join(f"{name} {frac:.2f}" for name, frac in weak)
        )
    elif robot.thrusters is not None:
        print("  fully actuated: the thrusters produce every body wrench")
    tilt = np.rad2deg(trim.equilibrium_tilt)
    shown = ", ".join(
        "unstable" if not np.isfinite(x) else "none within 90 deg" if abs(x) > 90.0 else f"{x:+.1f} deg" for x in tilt
    )
    print(
        f"  trim at level, joints [{', '.join(f'{x:.3g}' for x in joints)}] rad: restoring moment roll "
        f"{trim.moment_at_level[0]:+.2f} N m, pitch {trim.moment_at_level[1]:+.2f} N m; stiffness "
        f"{trim.stiffness[0]:.1f}, {trim.stiffness[1]:.1f} N m/rad; equilibrium tilt {shown}"
    )
