"""Checks of command-line values, as argparse ``type=`` functions, and a parser whose errors are one line.

Each check turns a bad value into one line naming the option and what is wrong (``argparse`` exits with
code 2), before anything is run or written: durations must be finite, > 0 and short enough for a run's record
to hold (the scenario's own record rate is checked once it is read), seeds integers in [0, MAX_SEED], output
folders creatable and writable.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import tempfile
import tomllib
from pathlib import Path
from typing import NoReturn

import numpy as np

from uvms_wbc.package_data import scenarios_dir
from uvms_wbc.sim.scenario.limits import MAX_SEED, duration_cap_problem
from uvms_wbc.suggestions import did_you_mean


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line on stderr (exit 2), pointing at ``--help``; its
    epilogs keep their line breaks (the lists of scenarios and the examples)."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        bad = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if bad:                      # a misspelt subcommand or controller: the closest name, if one is close
            choices = re.findall(r"'([^']*)'", bad.group(2)) or [c.strip() for c in bad.group(2).split(",")]
            message += did_you_mean(bad.group(1), choices)
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def shipped_scenarios() -> dict[str, str]:
    """The scenarios that ship with the package: name -> description (read from their TOML files)."""
    out = {}
    for entry in sorted(scenarios_dir().glob("*.toml")):
        try:
            data = tomllib.loads(entry.read_text())
        except (OSError, tomllib.TOMLDecodeError):
            data = {}
        out[entry.stem] = str(data.get("description", ""))
    return out


def scenario_epilog(command: str) -> str:
    """The help text's list of every shipped scenario and examples of ``command``."""
    lines = ["scenarios:"] + [f"  {name:<27s} {text}" for name, text in shipped_scenarios().items()]
    lines.append("  FILE.toml                   your own: extends = \"transition\", then the keys you change")
    examples = {
        "run": ["uvms-wbc run                                  # the Sec. 5.4 comparison (= compare transition)",
                "uvms-wbc run fixed-contact --controller owbc --duration 10 --out runs/owbc",
                "uvms-wbc run transition --set plant.force_filter_hz=5 --seed 2"],
        "compare": ["uvms-wbc compare moving-contact --out runs/sec52",
                    "uvms-wbc compare transition --controllers cwbc,hwbc --set tasks.force_row=a_n"],
    }.get(command, [f"uvms-wbc {command} transition"])
    return "\n".join([*lines, "", "examples:", *(f"  {e}" for e in examples)])


MAIN_EPILOG = """examples:
  uvms-wbc run                              # the paper's Sec. 5.4 experiment, CWBC vs HWBC (about 20 s)
  uvms-wbc run moving-contact --duration 10 # one run of Sec. 5.2 into runs/moving-contact-cwbc/
  uvms-wbc compare gain-study               # the three gains of Sec. 5.3 side by side
  uvms-wbc replay runs/transition/cwbc      # the run in a browser, served on 127.0.0.1 only
  uvms-wbc info                             # the model and a free decay

`uvms-wbc COMMAND --help` lists each command's options (and, for run and compare, every scenario)."""


def duration(text: str) -> float:
    """A simulated time [s]: a finite number > 0 that a run's record could hold
    (:func:`~uvms_wbc.sim.scenario.limits.duration_cap_problem`)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text!r}")
    problem = duration_cap_problem(value)   # the scenario's own record rate is checked once it is read
    if problem is not None:
        raise argparse.ArgumentTypeError(f"{text}: {problem}")
    return value


def seed(text: str) -> int:
    """A random seed: an integer in [0, MAX_SEED]."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be an integer in [0, {MAX_SEED}], got {text!r}")
    return value


def _writable_parent(path: Path) -> Path:
    """The nearest existing ancestor of ``path``; raise ``ArgumentTypeError`` unless it is a directory in
    which a folder can be created (tried for real: a probe folder is made and removed at once)."""
    base = path
    while not base.exists():
        if base.parent == base:
            break
        base = base.parent
    if not base.is_dir():
        raise argparse.ArgumentTypeError(f"{path}: {base} is a file, not a folder")
    try:
        probe = tempfile.mkdtemp(prefix=".uvms-wbc-probe-", dir=base)
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"{path}: cannot write in {base}: {exc.strerror or exc}") from None
    os.rmdir(probe)
    return base


def out_folder(text: str) -> Path:
    """An output folder: absent (then its nearest existing parent must be writable) or a writable folder."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a file, not a folder")
    _writable_parent(path)
    return path


def out_file(text: str) -> Path:
    """An output file: not a folder, in a folder that exists or can be created, writable."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a folder, not a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise argparse.ArgumentTypeError(f"{path}: not writable")
    _writable_parent(path.parent)
    return path


def float_list(text: str) -> np.ndarray:
    """Comma-separated numbers (e.g. joint angles [rad]) as an array."""
    try:
        return np.array([float(x) for x in text.split(",")])
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from exc


def bounded(low: float, high: float, what: str):
    """A ``type=`` check for a number in ``(low, high]`` (e.g. frames per second)."""

    def check(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not low < value <= high:
            raise argparse.ArgumentTypeError(f"{what} must be in ({low:g}, {high:g}], got {text!r}")
        return value

    return check


def fail(message: str, code: int = 2) -> int:
    """Print ``uvms-wbc: error: message`` on one line of stderr and return ``code``."""
    print(f"uvms-wbc: error: {message}", file=sys.stderr)
    return code


def add_plugin_option(p: argparse.ArgumentParser) -> None:
    """``--plugin FILE.py|MODULE`` (repeatable): task plugins loaded before the scenario is read."""
    p.add_argument("--plugin", action="append", default=[], metavar="FILE.py|MODULE",
                   help="a Python file (relative to the working folder) or module that registers task types, "
                        "loaded before the scenario's tasks are read, and on every sweep worker (repeatable)")


def scenario_with_plugins(name: str, plugins: list[str]):
    """The scenario ``name`` (shipped or a file) read after the ``--plugin`` entries are loaded, with them
    added to its own (:func:`uvms_wbc.sim.scenario.with_plugins`)."""
    from uvms_wbc.sim.scenario import load_scenario, with_plugins
    from uvms_wbc.tasks.plugins import load_plugins

    load_plugins(plugins, where="--plugin")          # their task types, before the file's tasks are read
    return with_plugins(load_scenario(name), plugins)
