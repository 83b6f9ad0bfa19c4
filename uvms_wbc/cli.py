"""The ``uvms-wbc`` command line."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from uvms_wbc import cli_args
from uvms_wbc._version import __version__
from uvms_wbc.control.modes import MODES
from uvms_wbc.exceptions import ParameterError, UvmsWbcError


def _print_metrics(label: str, m: dict) -> None:
    """One line: how the run ended, the force metrics where the paper's force task runs, each task's error at
    the end and its settling time from its last entry, the largest command jump at an event, the thrusters'
    saturation, the real-time factor and the notes."""
    from uvms_wbc.sim.experiments import format_time

    f = m.get("force")
    line = f"{label}: {'complete' if m.get('complete') else 'STOPPED: ' + m.get('stop_reason', '?')}"
    if f:          # the table's names: RMSE, ST (settling time), OS (overshoot); "never" if it never settled
        st = format_time(f["settling_time"])
        st += " s" if st[0].isdigit() else ""
        line += f"; force from t = {f['t_insert']:.2f} s: RMSE {f['rmse']:.2f} N, ST {st}, OS {f['overshoot']:.2f} N"
    if "force_mean_last_2s" in m:
        line += f"; mean force over the last 2 s {m['force_mean_last_2s']:.2f} N"
    if "contact_change" in m:
        line += f"; back within 5 % {m['contact_change']['recovery_time']:.2f} s after the contact change"
    tasks = m.get("tasks") or {}
    if tasks:      # error at the end [the task's unit], settling time from its last entry into the stack
        parts = []
        for name, t in tasks.items():
            st = format_time(t.get("settling_time"))
            st = f"ST {st} s" if st[0].isdigit() else f"ST {st}"
            final = t.get("final_error")
            parts.append(f"{name} {'-' if final is None or final != final else f'{final:.3g}'} "
                         f"{t.get('unit') or ''}".rstrip() + f" ({st})")
        line += "; task errors at the end: " + ", ".join(parts)
    jumps = [e for e in m.get("events", ()) if isinstance(e.get("max_command_jump"), float)
             and e["max_command_jump"] == e["max_command_jump"]]
    if jumps:
        e = max(jumps, key=lambda e: e["max_command_jump"])
        line += f"; largest command jump {e['max_command_jump']:.3g} at {e['what']} (t = {e['t']:.2f} s)"
    sat = (m.get("thrusters") or {}).get("saturated_fraction")
    if isinstance(sat, float) and sat == sat:
        line += f"; a thruster at its limit in {100 * sat:.1f} % of rows"
    line += f"; real-time factor {m.get('real_time_factor', 0):.1f}"
    for note in m.get("notes", ()):
        line += f"; note: {note}"
    print(line)


def _scenario(args: argparse.Namespace):
    """The scenario named on the command line (read after its ``--plugin`` files are loaded) with its
    ``--set KEY=VALUE`` overrides (one value each) and its ``--urdf/--params`` in place of its ``[model]``."""
    from uvms_wbc.sim.scenario import parse_assignment, with_model, with_overrides

    overrides = {}
    for text in getattr(args, "set", None) or []:
        key, values = parse_assignment(text)
        if len(values) != 1:
            raise ParameterError(f"--set {text!r}: one value per key here; `uvms-wbc sweep` runs several")
        overrides[key] = values[0]
    scenario = cli_args.scenario_with_plugins(args.scenario, getattr(args, "plugin", None) or [])
    scenario = with_model(scenario, getattr(args, "urdf", None), getattr(args, "params", None))
    scenario = with_overrides(scenario, overrides)
    if getattr(args, "duration", None) is not None:      # what the record can hold at the scenario's rate
        scenario.check_duration(args.duration, "--duration")
    return scenario


def _default_out(name: str) -> Path:
    """``runs/<name>``, the default output folder of run and compare; a name that would lead outside ``runs/``
    (the scenario's name is checked when it is read: this is a second line of defence) raises
    :class:`ParameterError`. The path is normalised, not resolved through links: a folder under ``runs/`` that
    the user linked elsewhere stays theirs to use."""
    runs = Path(os.path.abspath("runs"))
    out = Path(os.path.abspath(runs / name))
    if out == runs or runs not in out.parents:
        raise ParameterError(f"the default output folder runs/{name} would not lie inside runs/ ({out}); give "
                             "the scenario a plain name or pass --out")
    return Path("runs") / name


def _outputs(args: argparse.Namespace, defer: bool = False):
    """The figure writers for run and compare (the command line wires viz into sim's runs); ``defer``: a
    comparison's, whose figures of one run are drawn while the next is simulated."""
    from uvms_wbc.viz.outputs import comparison_output, run_outputs

    return run_outputs(not args.no_plots, not args.no_replay, defer=defer), comparison_output(not args.no_plots)


def _cmd_run(args: argparse.Namespace) -> int:
    from uvms_wbc.sim import run_folder
    from uvms_wbc.sim.experiments import run_one
    from uvms_wbc.sim.simulator import SimulationError

    if args.scenario is None:           # the headline: the paper's Sec. 5.4 comparison (or one of its runs)
        args.scenario = "transition"
        if args.controller is None:
            return _cmd_compare(args)
    scenario = _scenario(args)
    controller = args.controller or scenario.controller
    out = Path(args.out) if args.out else _default_out(f"{scenario.name}-{controller}")
    with run_folder.claim(out) as replaced:
        if replaced:
            print(f"uvms-wbc: note: {run_folder.describe(replaced, out)}", file=sys.stderr)
        try:
            result = run_one(scenario, controller, out, seed=args.seed, duration=args.duration,
                             progress=not args.quiet, figures=_outputs(args)[0])
        except SimulationError as exc:
            print(f"uvms-wbc: the run stopped early: {exc}; what was recorded is in {out}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print(f"uvms-wbc: interrupted at t = {run_folder.last_time(out):.2f} s; the partial run is in {out}",
                  file=sys.stderr)
            return 130
    _print_metrics(f"{scenario.name}/{controller}", result.metrics)
    print(f"run folder: {out}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from uvms_wbc.sim import run_folder
    from uvms_wbc.sim.experiments import cases, compare, format_table

    scenario = _scenario(args)
    out = Path(args.out) if args.out else _default_out(scenario.name)
    controllers = (tuple(c.strip().lower() for c in args.controllers.split(","))
                   if getattr(args, "controllers", None) else None)
    figures, comparison = _outputs(args, defer=True)
    with run_folder.claim(out, runs=cases(scenario, controllers)) as replaced:
        if replaced:
            print(f"uvms-wbc: note: {run_folder.describe(replaced, out)}", file=sys.stderr)
        table = compare(scenario, out, controllers=controllers, seed=args.seed, duration=args.duration,
                        progress=not args.quiet, figures=figures, comparison_figure=comparison)
    print(format_table(table))
    print(f"run folders and table.json / table.md in {out}")
    return 1 if table["failures"] else 0


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. plant.force_filter_hz=5 (repeatable)")
    p.add_argument("--out", type=cli_args.out_folder, default=None,
                   help="output folder (default: runs/...); outputs of a previous run there are replaced")
    p.add_argument("--duration", type=cli_args.duration, default=None,
                   help="simulated time [s] (default: the scenario's)")
    p.add_argument("--seed", type=cli_args.seed, default=None, help="random seed (default: the scenario's)")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")
    p.add_argument("--no-replay", action="store_true", help="do not write replay.html")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--urdf", default=None, help="URDF of another UVMS, in place of the scenario's [model] urdf")
    p.add_argument("--params", default=None, help="its parameter file, in place of [model] params")
    cli_args.add_plugin_option(p)


def build_parser() -> argparse.ArgumentParser:
    parser = cli_args.Parser(prog="uvms-wbc", description=__doc__, epilog=cli_args.MAIN_EPILOG)
    parser.add_argument("--version", action="version", version=f"uvms_wbc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    from uvms_wbc.info_cli import add_info_parser

    add_info_parser(sub)

    run = sub.add_parser("run", help="run a scenario (no argument: the paper's Sec. 5.4 CWBC vs HWBC comparison)",
                         epilog=cli_args.scenario_epilog("run"))
    run.add_argument("scenario", nargs="?", default=None,
                     help="a shipped scenario (listed below) or a scenario TOML file; none: the Sec. 5.4 "
                          "comparison, or with --controller its one run")
    run.add_argument("--controller", type=str.lower, choices=MODES, default=None,
                     help="whole-body controller, in any case (default: the scenario's)")
    _add_run_options(run)
    run.set_defaults(func=_cmd_run)

    cmp = sub.add_parser("compare", help="run a scenario with several controllers (or gain cases) side by side",
                         epilog=cli_args.scenario_epilog("compare"))
    cmp.add_argument("scenario", nargs="?", default="transition",
                     help="a shipped scenario (listed below) or a scenario TOML file (default: transition)")
    cmp.add_argument("--controllers", default=None, help="comma-separated (default: the scenario's list)")
    _add_run_options(cmp)
    cmp.set_defaults(func=_cmd_compare)

    from uvms_wbc.bench.cli import add_bench_parser
    from uvms_wbc.claims_cli import add_claims_parser
    from uvms_wbc.examples_cli import add_examples_parser
    from uvms_wbc.replay_cli import add_plot_parser, add_replay_parser
    from uvms_wbc.sweep_cli import add_sweep_parser

    add_sweep_parser(sub)
    add_claims_parser(sub)
    add_replay_parser(sub)
    add_plot_parser(sub)
    add_bench_parser(sub)
    add_examples_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except UvmsWbcError as exc:
        return cli_args.fail(str(exc))
    except KeyboardInterrupt:
        print("uvms-wbc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
