"""The ``uvms-wbc`` command line."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from uvms_wbc import __version__
from uvms_wbc.exceptions import UvmsWbcError


def _cmd_info(args: argparse.Namespace) -> int:
    from uvms_wbc.model import load_uvms
    from uvms_wbc.sim import default_initial_state, free_decay

    robot = load_uvms(args.urdf, args.params)
    s = robot.summary()
    print(f"uvms_wbc {__version__}: model summary")
    print(f"  configuration nq = {s['nq']}, velocity nv = {s['nv']} (6 vehicle + {s['joints']} joints)")
    print("  bodies (joint: mass):")
    for name, mass in s["bodies"]:
        print(f"    {name:<12s} {mass:8.2f} kg")
    g = float(np.linalg.norm(robot.gravity_I))
    print(f"  total mass {s['total_mass']:.2f} kg, weight {s['total_mass'] * g:.1f} N")
    print(f"  displaced volume {s['displaced_volume']:.4f} m^3, buoyancy {s['buoyancy']:.1f} N, "
          f"net buoyancy {s['net_buoyancy']:+.1f} N")
    print(f"  hydrodynamic elements: {', '.join(s['hydro_elements'])}")
    if s["thrusters"]:
        print(f"  thrusters ({len(s['thrusters'])}, thrust map rank {s['thrust_map_rank']}): "
              f"{', '.join(s['thrusters'])}")
        cap = robot.bounds.effort_upper[:6]
        print("  max wrench per axis [N, N m]: " + " ".join(f"{c:.0f}" for c in cap))
    else:
        print("  thrusters: none defined")
    q, v = default_initial_state(robot)
    trace = free_decay(robot, q, v, duration=args.duration)
    print(f"\nfree decay for {args.duration:g} s from surge 0.5 m/s, yaw 0.2 rad/s, joints 0.3 rad/s (RK4, 1 ms):")
    print(f"  {'t [s]':>6s} {'kinetic [J]':>12s} {'potential [J]':>14s} {'total [J]':>11s}")
    for t, ke, pe, tot in zip(trace.t, trace.kinetic, trace.potential, trace.total, strict=True):
        print(f"  {t:6.2f} {ke:12.4f} {pe:14.4f} {tot:11.4f}")
    lost = trace.total[0] - trace.total[-1]
    print(f"  dissipated by damping and friction: {lost:.4f} J "
          f"({100 * lost / trace.kinetic[0]:.1f} % of the initial kinetic energy)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="uvms-wbc", description=__doc__)
    parser.add_argument("--version", action="version", version=f"uvms_wbc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="summary of the model and a one-second free decay with its energy")
    info.add_argument("--urdf", default=None, help="URDF of another UVMS (default: the paper's)")
    info.add_argument("--params", default=None, help="its parameter file (TOML)")
    info.add_argument("--duration", type=float, default=1.0, help="free-decay duration [s]")
    info.set_defaults(func=_cmd_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except UvmsWbcError as exc:
        print(f"uvms-wbc: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
