"""Scenarios: the robot, the set-up, the tasks, the stack and its schedule of one experiment, read from a TOML
file with every key checked.

The paper's experiments ship inside the package (``uvms_wbc/scenarios/*.toml``); a user passes a file of their
own. Every key a scenario may hold is in the parser tables of :mod:`~uvms_wbc.sim.scenario.schema`
(``ROOT_KEYS``, ``SECTIONS``, ``TASK_KEYS``, ``EVENT_KEYS`` and each task class's ``keys``): name, kind, default
and description in one place, for the parser and for the documentation. A section not given takes its
defaults; unknown keys, wrong types and bad values raise :class:`~uvms_wbc.exceptions.ParameterError` naming
the file, the table and the key (``--set KEY`` for a value set on the command line).

The stack's schedule: ``[[stack.events]]``, each ``add``, ``remove`` or ``swap``, at a time ``at`` [s] and/or
when a signal crosses a threshold (``when = "a_n < 0.361"``; ``SIGNALS``). Events happen in the order they are
listed: one becomes armed when the one before it has happened, so the stack each event acts on is known when
the file is read, and checked then.

The modules: :mod:`~uvms_wbc.sim.scenario.schema` (the parser tables), :mod:`~uvms_wbc.sim.scenario.types`
(the dataclasses a file becomes), :mod:`~uvms_wbc.sim.scenario.files` (loading, ``extends``),
:mod:`~uvms_wbc.sim.scenario.parsing` (a merged table to a :class:`~uvms_wbc.sim.scenario.types.Scenario`) and
:mod:`~uvms_wbc.sim.scenario.overrides` (``--set``, ``--urdf/--params/--vision``). The names below are
re-exported here.
"""

from uvms_wbc.sim.scenario.files import builtin_scenarios, load_scenario, parse_scenario
from uvms_wbc.sim.scenario.overrides import parse_assignment, parse_value, with_model, with_overrides, with_plugins
from uvms_wbc.sim.scenario.schema import (
    ACTIONS,
    EVENT_KEYS,
    OPTIONAL_SECTIONS,
    ROOT_KEYS,
    SECTIONS,
    SIGNALS,
    TASK_KEYS,
)
from uvms_wbc.sim.scenario.types import (
    Condition,
    Event,
    Initial,
    ModelSection,
    PlantSection,
    Rates,
    Scenario,
    Stack,
    Study,
    TaskSpec,
    VelocityControllerSection,
)

__all__ = [
    "ACTIONS", "EVENT_KEYS", "OPTIONAL_SECTIONS", "ROOT_KEYS", "SECTIONS", "SIGNALS", "TASK_KEYS", "Condition",
    "Event", "Initial", "ModelSection", "PlantSection", "Rates", "Scenario", "Stack", "Study", "TaskSpec",
    "VelocityControllerSection", "builtin_scenarios", "load_scenario", "parse_assignment", "parse_scenario",
    "parse_value", "with_model", "with_overrides", "with_plugins",
]
