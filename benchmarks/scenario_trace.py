"""Follow a scenario from ``run_one`` to the run file, call by call: every Python call that receives the
``Scenario`` object (or one of its sections) as an argument, the module it runs in, and how often each module
is entered again from another one along that chain.

    python benchmarks/scenario_trace.py [SCENARIO] [--duration S]

It prints the calls (depth, module, function) and, per module, the number of separate entries; the house's
rule is that the scenario is read once, into the run's components, and no module is entered more than twice.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from collections import Counter
from pathlib import Path

from uvms_wbc.sim.experiments import run_one
from uvms_wbc.sim.scenario import Scenario, load_scenario


def _parts(scenario: Scenario) -> set[int]:
    """The ids of the scenario and of its sections (the values a call may be handed instead of the whole)."""
    ids = {id(scenario)}
    for f in dataclasses.fields(scenario):
        value = getattr(scenario, f.name)
        if dataclasses.is_dataclass(value) or (isinstance(value, tuple) and value):   # () is one shared object
            ids.add(id(value))
    return ids


def trace(scenario: Scenario, duration: float) -> list[tuple[int, str, str]]:
    """(depth, module, function) of every call that is given the scenario or a section of it."""
    watched = _parts(scenario)
    calls: list[tuple[int, str, str]] = []
    depth = 0

    def profile(frame, event, _arg):
        nonlocal depth
        if event == "call":
            depth += 1
            code = frame.f_code
            args = [frame.f_locals.get(n) for n in code.co_varnames[: code.co_argcount + code.co_kwonlyargcount]]
            module = frame.f_globals.get("__name__", "?")
            if module.startswith("uvms_wbc") and any(id(a) in watched for a in args):
                calls.append((depth, module, code.co_name))
        elif event == "return":
            depth -= 1

    with tempfile.TemporaryDirectory() as tmp:
        sys.setprofile(profile)
        try:
            run_one(scenario, scenario.controller, Path(tmp) / "run", duration=duration)
        finally:
            sys.setprofile(None)
    return calls


ACCESSORS = "uvms_wbc.sim.scenario.types"
"""The scenario's own module: a call there is the scenario answering a question about itself (``needs_vision``,
``used_tasks``, ...), a read, not the scenario being passed on."""


def entries(calls: list[tuple[int, str, str]]) -> Counter:
    """How many times each module is entered from another module along the chain of calls that pass the
    scenario on (its own accessors left out)."""
    count: Counter = Counter()
    previous = None
    for _, module, _ in calls:
        if module == ACCESSORS:
            continue
        if module != previous:
            count[module] += 1
        previous = module
    return count


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="transition")
    parser.add_argument("--duration", type=float, default=0.05)
    args = parser.parse_args(argv)
    calls = trace(load_scenario(args.scenario), args.duration)
    for depth, module, name in calls:
        print(f"{'  ' * min(depth, 30)}{module}.{name}")
    print(f"\n{len(calls)} calls are given the scenario or a section of it; entries per module (the scenario's "
          f"own accessors in {ACCESSORS} left out):")
    for module, n in entries(calls).most_common():
        print(f"  {n:3d}  {module}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
