"""The bounds a scenario's values share, and how long a run may be: the memory its record's rows need.

The simulator keeps every recorded row in memory (one buffer per channel, allocated for the whole run before it
starts: ``uvms_wbc/sim/simulator.py``), about ``duration * rates.record`` rows. A duration whose buffers would
need more than :data:`MEMORY_BUDGET` is refused when the scenario is read (the file's ``duration``, ``--set
duration=...``, :meth:`Scenario.with_duration`) and on the command line (``--duration``), with the memory it would
need. The robot is not loaded when a scenario is read, so the estimate is a lower bound: the row of the
smallest robot the schema allows (the vehicle alone, 6 degrees of freedom, no thrusters) with the scenario's
stack levels and its vision/force channels; a larger robot needs more per row.
"""

from __future__ import annotations

import math

from uvms_wbc.config_reader import Range, within

#: our choice: the row buffers of one run may take at most 2 GiB (the result's copy of the rows, made when the
#: run ends, and the per-row task errors come on top)
MEMORY_BUDGET = 2 * 2**30          # [bytes]
#: our choice: ``seed`` and ``seed + 1`` (the force sensor's) stay 32-bit integers (the command line's ``--seed``
#: has the same bound)
MAX_SEED = 2**32 - 2
#: every rate of ``[rates]`` and the velocity controller's model rate [Hz]: at most 100 kHz, so that the
#: plant's step (10 us at least) stays well above the compiled loop's time resolution; at least 1 Hz, since a
#: step of more than 1 s cannot resolve the vehicle (thruster lag 0.05 s, velocity loops of several rad/s)
RATE = within(1.0, 1e5, "Hz")
#: the most tasks a scenario may define: each is a QP level of the stack solved at the stack rate
MAX_TASKS = 100
#: a task's gain lambda [1/s]: a gain far above the stack rate only overshoots
GAIN = within(0.0, 1e3, "1/s")
#: a transition's or an event's time [s] (a CWBC blend longer than a few hours is no blend)
TRANSITION_TIME = within(0.0, 1e4, "s")
#: a time within the run [s]: >= 0, and not after the run's end (checked against ``duration``)
RUN_TIME = Range(0.0, unit="s")

#: the smallest robot the schema allows: the vehicle alone (a free flyer: nq = 7, nv = 6), no thrusters
_SMALLEST = {"nq": 7, "nv": 6, "thrusters": 0}
#: the vision/force set-up's channels: s, s_ref (3 each), the four forces, quat_ee_ref (4), p_tool, p_tool_ref
_VISION_FLOATS = 3 + 3 + 4 + 4 + 3 + 3


def row_bytes(nq: int, nv: int, thrusters: int, levels: int, vision: bool, task_errors: int = 0) -> int:
    """The bytes of one recorded row [bytes] of a robot with ``nq``/``nv`` coordinates and ``thrusters``, a
    stack of ``levels`` levels, ``task_errors`` recorded task errors (0 for a lower bound) and (``vision``)
    the vision/force channels: the layout of the simulator's channels (a test keeps the two equal)."""
    floats = 1 + nq + 3 * nv + thrusters + 1 + 4 + 3 + levels + task_errors   # t, q, v, zeta_ref, tau, ...
    small = 2 * levels + 1                                          # level_status, level_position, phase (int8)
    return 8 * (floats + (_VISION_FLOATS if vision else 0)) + small


def record_bytes(duration: float, record_rate: float, levels: int, vision: bool, unit: float = 1.0) -> float:
    """At least how much memory [``unit`` bytes] the row buffers of a run of ``duration`` [s] recorded at
    ``record_rate`` [Hz] take (the smallest robot's rows)."""
    per_row = row_bytes(**_SMALLEST, levels=levels, vision=vision) / unit
    if duration * record_rate < 1e18:
        return math.ceil(duration * record_rate) * per_row
    return duration * (record_rate * per_row)          # (in this order: finite for a finite duration in GiB)


#: the longest run any scenario's record can hold [s]: the lowest record rate, the smallest row
MAX_DURATION = MEMORY_BUDGET / (RATE.low * row_bytes(**_SMALLEST, levels=1, vision=False))


GIB = 2**30          # [bytes]


def _gib(n: float) -> str:
    """``n`` [GiB] for a message."""
    return f"{n:.2g} GiB"


def duration_problem(duration: float, record_rate: float, levels: int, vision: bool) -> str | None:
    """Why a run of ``duration`` [s] recorded at ``record_rate`` [Hz] cannot be held in memory, or ``None``."""
    need = record_bytes(duration, record_rate, levels, vision, GIB)
    if need <= MEMORY_BUDGET / GIB:
        return None
    per_row = row_bytes(**_SMALLEST, levels=levels, vision=vision)
    return (f"the record would need at least {_gib(need)} of memory (at most {_gib(MEMORY_BUDGET / GIB)}: "
            f"{duration:g} s x {record_rate:g} Hz (rates.record) rows of at least {per_row} bytes; shorten the run "
            "or lower rates.record)")


def duration_cap_problem(duration: float) -> str | None:
    """Why no scenario could hold a run of ``duration`` [s] (beyond :data:`MAX_DURATION`: the lowest record
    rate and the smallest row), or ``None``: the command line's check, before the scenario is read."""
    if duration <= MAX_DURATION:
        return None
    need = record_bytes(duration, RATE.low, 1, False, GIB)
    return (f"the record would need at least {_gib(need)} of memory even at the lowest record rate "
            f"({RATE.low:g} Hz; at most {_gib(MEMORY_BUDGET / GIB)}, {MAX_DURATION:.3g} s)")
