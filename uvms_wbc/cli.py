"""The ``uvms-wbc`` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from uvms_wbc import __version__
from uvms_wbc.exceptions import ParameterError, UvmsWbcError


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


def _print_metrics(label: str, m: dict) -> None:
    f = m.get("force")
    line = f"{label}: {'complete' if m.get('complete') else 'STOPPED: ' + m.get('stop_reason', '?')}"
    if f:
        line += (f"; force from t = {f['t_insert']:.2f} s: RMSE {f['rmse']:.2f} N, settling {f['settling_time']:.2f} s,"
                 f" overshoot {f['overshoot']:.2f} N")
    if "force_mean_last_2s" in m:
        line += f"; mean force over the last 2 s {m['force_mean_last_2s']:.2f} N"
    if "contact_change" in m:
        line += f"; back within 5 % {m['contact_change']['recovery_time']:.2f} s after the contact change"
    line += f"; real-time factor {m.get('real_time_factor', 0):.1f}"
    print(line)


def _scenario(args: argparse.Namespace):
    """The scenario named on the command line with its ``--set KEY=VALUE`` overrides (one value each)."""
    from uvms_wbc.sim.scenario import load_scenario, parse_assignment, with_overrides

    overrides = {}
    for text in getattr(args, "set", None) or []:
        key, values = parse_assignment(text)
        if len(values) != 1:
            raise ParameterError(f"--set {text!r}: one value per key here; `uvms-wbc sweep` runs several")
        overrides[key] = values[0]
    return with_overrides(load_scenario(args.scenario), overrides)


def _cmd_run(args: argparse.Namespace) -> int:
    from uvms_wbc.sim.experiments import run_one
    from uvms_wbc.sim.simulator import SimulationError

    if args.scenario is None:           # the headline: the paper's Sec. 5.4 comparison
        args.scenario = "transition"
        return _cmd_compare(args)
    scenario = _scenario(args)
    controller = args.controller or scenario.controller
    out = Path(args.out) if args.out else Path("runs") / f"{scenario.name}-{controller}"
    try:
        result = run_one(scenario, controller, out, seed=args.seed, duration=args.duration,
                         progress=not args.quiet, plots=not args.no_plots, replay=not args.no_replay)
    except SimulationError as exc:
        print(f"uvms-wbc: the run stopped early: {exc}\n  what was recorded is in {out}", file=sys.stderr)
        return 1
    _print_metrics(f"{scenario.name}/{controller}", result.metrics)
    print(f"run folder: {out}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from uvms_wbc.sim.experiments import compare, format_table

    scenario = _scenario(args)
    out = Path(args.out) if args.out else Path("runs") / scenario.name
    controllers = tuple(args.controllers.split(",")) if getattr(args, "controllers", None) else None
    table = compare(scenario, out, controllers=controllers, seed=args.seed, duration=args.duration,
                    progress=not args.quiet, plots=not args.no_plots, replay=not args.no_replay)
    print(format_table(table))
    print(f"run folders and table.json / table.md in {out}")
    return 1 if table["failures"] else 0


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. plant.force_filter_hz=5 (repeatable)")
    p.add_argument("--out", default=None, help="output folder (default: runs/...)")
    p.add_argument("--duration", type=float, default=None, help="simulated time [s] (default: the scenario's)")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the scenario's)")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")
    p.add_argument("--no-replay", action="store_true", help="do not write replay.html")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="uvms-wbc", description=__doc__)
    parser.add_argument("--version", action="version", version=f"uvms_wbc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="summary of the model and a one-second free decay with its energy")
    info.add_argument("--urdf", default=None, help="URDF of another UVMS (default: the paper's)")
    info.add_argument("--params", default=None, help="its parameter file (TOML)")
    info.add_argument("--duration", type=float, default=1.0, help="free-decay duration [s]")
    info.set_defaults(func=_cmd_info)

    run = sub.add_parser("run", help="run a scenario (no argument: the paper's Sec. 5.4 CWBC vs HWBC comparison)")
    run.add_argument("scenario", nargs="?", default=None,
                     help="fixed-contact | moving-contact | gain-study | transition, or a scenario TOML file")
    run.add_argument("--controller", choices=("owbc", "hwbc", "cwbc"), default=None,
                     help="whole-body controller (default: the scenario's)")
    _add_run_options(run)
    run.set_defaults(func=_cmd_run)

    cmp = sub.add_parser("compare", help="run a scenario with several controllers (or gain cases) side by side")
    cmp.add_argument("scenario", nargs="?", default="transition")
    cmp.add_argument("--controllers", default=None, help="comma-separated (default: the scenario's list)")
    _add_run_options(cmp)
    cmp.set_defaults(func=_cmd_compare)

    from uvms_wbc.bench.cli import add_bench_parser
    from uvms_wbc.sim.sweep_cli import add_sweep_parser
    from uvms_wbc.viz.replay_cli import add_plot_parser, add_replay_parser

    add_sweep_parser(sub)
    add_replay_parser(sub)
    add_plot_parser(sub)
    add_bench_parser(sub)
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
