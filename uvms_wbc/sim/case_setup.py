"""A sweep worker's set-ups, built once and reused by every case it runs (:func:`cached_robot`).

What a case can share with the cases before it is what no run changes: the robot loaded from the scenario's
``[model]`` (the URDF parsed, the Pinocchio model and its data, the hydrodynamic elements, its compiled
``(M, n)``). It is kept per process under the model's canonical content: each file named by ``[model]`` (the
default when none is) with its size and modification time, so a file edited between two sweeps on a long-lived
worker is read again. Everything a run changes or draws from its seed is built fresh for each case by
:func:`~uvms_wbc.sim.components.build_components`: the controller's perturbed model (the model error drawn from
the case's seed), the sensor and its noise stream, the tasks, the stack and its transitions, the solvers and
their warm starts, the plant and its state, the record. A case run on a reused set-up therefore writes the run
file the same case writes in a fresh process, channel for channel (``tests/test_sweep_execution.py`` checks it bit for
bit, for CWBC and HWBC). Those per-case parts take 15-30 ms to build (1-2 % of a 30 s case); the robot took 16 ms more.
"""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

from uvms_wbc.model import UVMS
from uvms_wbc.sim.components import load_robot
from uvms_wbc.sim.scenario import Scenario

MAX_ROBOTS = 4
"""Robots kept per process (our choice: a sweep over ``[model]`` files keeps a few; each is a few MiB)."""

_robots: OrderedDict[tuple, UVMS] = OrderedDict()
_counts = {"built": 0, "reused": 0}


def _file_identity(path: Path | None) -> tuple | None:
    """``(path, size, mtime_ns)`` of a file named by ``[model]`` (``None``: the shipped default)."""
    if path is None:
        return None
    p = Path(path).resolve()
    try:
        st = p.stat()
    except OSError:  # missing: the loader names it; nothing worth keeping under this key
        return (str(p), -1, -1)
    return (str(p), st.st_size, st.st_mtime_ns)


def model_key(scenario: Scenario) -> tuple:
    """What decides the robot of ``scenario``: its URDF and parameter files (see the module doc)."""
    m = scenario.model
    return (_file_identity(m.urdf), _file_identity(m.params))


def cached_robot(scenario: Scenario) -> UVMS:
    """The robot of ``scenario``'s ``[model]``: loaded on first use in this process, then the same object."""
    key = model_key(scenario)
    robot = _robots.get(key)
    if robot is None:
        robot = load_robot(scenario)
        _robots[key] = robot
        _counts["built"] += 1
        while len(_robots) > MAX_ROBOTS:
            _robots.popitem(last=False)
    else:
        _robots.move_to_end(key)
        _counts["reused"] += 1
    return robot


def setup_counts() -> dict[str, int]:
    """How many robots this process ``built`` and how many times it ``reused`` one."""
    return dict(_counts)


def clear_setups() -> None:
    """Forget every kept robot (the next case loads its own again)."""
    _robots.clear()
