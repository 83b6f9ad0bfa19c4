"""The stack's schedule during a run: its ``[[stack.events]]`` (each due at its time, or when its signal
crosses its threshold, in the order listed), applied to the whole-body controller at the stack rate, and the
contact change of the wall (Sec. 5.2), which the compiled loop applies at its plant step.

Every event and the contact change is logged as ``{"t": [s], "what": text}``: the run file's ``events``
attribute and the metrics' ``events``.
"""

from __future__ import annotations

import math

import numpy as np

from uvms_wbc.contact import ContactPlane
from uvms_wbc.observation import KinematicObservation
from uvms_wbc.sim.components import RunComponents
from uvms_wbc.sim.scenario import Event
from uvms_wbc.small_arrays import norm

#: each event signal's unit in the log (task errors have their task's unit, left unnamed)
_UNITS = {"a_n": " m", "x_n": " m", "y_n": " m", "force": " N"}
#: an event at ``at`` is due from ``at - _AT_TOLERANCE`` [s] (the stack steps' times carry rounding)
_AT_TOLERANCE = 1e-9


class Schedule:
    """The events still to come and those that happened (:attr:`log`), and when the force task entered the
    stack (:attr:`t_insert` [s]: 0 when it starts in the stack, NaN until it enters)."""

    def __init__(self, components: RunComponents):
        c = self._components = components
        self.pending: list[Event] = list(c.events)
        self.log: list[dict] = []
        self.t_insert = 0.0 if c.force_task in c.initial_stack else float("nan")

    # ------------------------------------------------------------------ the stack's events
    def apply_due(self, obs: KinematicObservation, t: float) -> bool:
        """Apply, in order, every pending event due at ``t`` [s] with the observation ``obs``, logging each;
        the first event not yet due holds back those after it. Returns whether one of them added the force
        task (:meth:`force_task_entered` takes it once the stack is solved with it)."""
        pending = self.pending
        force_task = self._components.force_task
        added = False
        while pending:
            due, detail = self._due(pending[0], obs, t)
            if not due:
                break
            event = pending.pop(0)
            self._apply(event, t)
            added |= event.action == "add" and event.tasks[0] == force_task
            self.log.append({"t": t, "what": event.label + detail})
        return added

    def force_task_entered(self, t: float) -> None:
        """The stack was solved with the force task just added, at ``t`` [s]: its first entry is
        :attr:`t_insert`."""
        if np.isnan(self.t_insert):
            self.t_insert = t

    def _signal(self, event: Event, obs: KinematicObservation, t: float) -> float:
        """The value of the event's ``when`` signal: a task's error norm, the measured force [N] or a
        feature [m]."""
        name = event.when.signal
        if name.endswith(".error"):
            return norm(self._components.tasks[name[: -len(".error")]].error(obs, t))
        if name == "force":
            return float(obs.force)
        return float(obs.s[("x_n", "y_n", "a_n").index(name)])

    def _due(self, event: Event, obs: KinematicObservation, t: float) -> tuple[bool, str]:
        """Whether ``event`` is due at ``t`` [s], and the log's detail (the signal's value) when it is."""
        if event.at is not None and t < event.at - _AT_TOLERANCE:
            return False, ""
        if event.when is None:
            return True, ""
        value = self._signal(event, obs, t)
        if not event.when.holds(value):
            return False, ""                # (the detail is only read for an event that is due)
        unit = _UNITS.get(event.when.signal, "")
        return True, f" ({event.when.signal} = {value:.4f}{unit})"

    def _apply(self, event: Event, t: float) -> None:
        """The event's change of the stack, from ``t`` [s] (over its duration, with CWBC)."""
        wbc = self._components.wbc
        if event.action == "add":
            wbc.add(event.tasks[0], event.index, event.duration, t=t)
        elif event.action == "remove":
            wbc.remove(event.tasks[0], event.duration, t=t)
        else:
            wbc.swap(event.tasks[0], event.tasks[1], event.duration, t=t)

    # ------------------------------------------------------------------ the contact change
    def contact_after(self) -> ContactPlane | None:
        """The wall after the contact change (a new plane; the scene's is left as it is), ``None`` without a
        change."""
        c = self._components
        if c.contact_change is None:
            return None
        wall = c.scene.contact
        after = ContactPlane(wall.point_I, wall.normal_I, wall.stiffness, wall.damping)
        c.contact_change.apply(after)
        return after

    def contact_change_step(self, steps: int) -> int:
        """The first plant step ``k`` with ``k dt >=`` the contact change's time (-1: none within the run's
        ``steps``, or no change)."""
        c = self._components
        if c.contact_change is None:
            return -1
        time_, dt = c.contact_change.time, c.dt
        k = max(0, math.ceil(time_ / dt) - 1)
        while k > 0 and (k - 1) * dt >= time_:
            k -= 1
        while k < steps and k * dt < time_:
            k += 1
        return k if k < steps else -1

    def contact_changed(self, k: int) -> None:
        """The compiled loop changed the contact at the start of plant step ``k``: the scene's wall follows, and
        the log says so."""
        c = self._components
        change = c.contact_change
        change.apply(c.scene.contact)
        self.log.append({"t": k * c.dt, "what": f"contact change: x_e = {change.x_e} m, "
                                                f"k_e = {change.stiffness} N/m"})
