"""The stack of tasks row by row, in words: which levels are active in which order, which one is in
transition and how far (``alpha``), and each level's solver status. Read from a run's ``level_position``,
``level_status``, ``alpha`` and ``phase`` channels with the ``level_names`` and ``phase_names`` attributes.

"In transition" is not a channel: a transition is a stretch of rows with a finite ``alpha``, and the level
in transition is the one that becomes active or inactive anywhere from the row before that stretch to the
row after it (the level being inserted or removed); when no level changes activity (a reordering), it is
those whose priority index changes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_wbc.viz.run_data import ReplayRun

#: ``level_status`` codes (the recorder's convention).
STATUS_NAMES = {-1: "inactive", 0: "solved", 1: "inaccurate", 2: "fallback", 3: "blending"}


@dataclass
class StackState:
    """Per-row stack bookkeeping of a run (``K`` rows, ``L`` levels).

    ``order``: (K,) index into ``orders``, the distinct active stacks, each a tuple of level indices from
    highest to lowest priority; ``in_transition``: (K,) index into ``transitions`` (tuples of level indices,
    ``()`` outside a transition); ``alpha``: (K,) NaN outside a transition; ``status``: (K, L) int8;
    ``residual``: (K, L) or None; ``phase``: (K,) int or None.
    """

    level_names: list[str]
    phase_names: list[str]
    orders: list[tuple[int, ...]]
    order: np.ndarray
    transitions: list[tuple[int, ...]]
    in_transition: np.ndarray
    alpha: np.ndarray
    status: np.ndarray
    residual: np.ndarray | None
    phase: np.ndarray | None

    def order_text(self, i: int) -> str:
        """``"L_c > L_f > L_q"`` for distinct stack ``i``."""
        return " > ".join(self.level_names[j] for j in self.orders[i]) or "(no active level)"

    def transition_text(self, i: int) -> str:
        """The names of the levels in distinct transition ``i`` (``""`` for none)."""
        return ", ".join(self.level_names[j] for j in self.transitions[i])

    def describe(self, row: int) -> str:
        """One line: the active stack, and the transition with alpha when there is one."""
        text = "stack: " + self.order_text(int(self.order[row]))
        a = self.alpha[row]
        if np.isfinite(a):
            who = self.transition_text(int(self.in_transition[row])) or "a level"
            text += f"  |  {who} in transition, alpha = {a:.2f}"
        return text

    def phase_name(self, row: int) -> str:
        """The name of the stack phase at ``row`` (empty without phases)."""
        if self.phase is None:
            return ""
        p = int(self.phase[row])
        return self.phase_names[p] if 0 <= p < len(self.phase_names) else f"phase {p}"


def stack_state(run: ReplayRun) -> StackState | None:
    """The stack of ``run`` row by row, or None (with a note in ``run.notes``) when it lacks
    ``level_position``."""
    pos = run.get("level_position")
    if pos is None or pos.ndim != 2:
        run.notes.append("channel 'level_position' missing: the stack overlay shows no task order")
        return None
    k, n_levels = pos.shape
    names = run.names("level_names", n_levels, "level ")
    status = run.get("level_status")
    if status is None or status.shape != pos.shape:
        status = np.where(pos >= 0, 0, -1).astype(np.int8)
    residual = run.get("level_residual")
    if residual is not None and residual.shape != pos.shape:
        residual = None
    alpha = run.get("alpha")
    alpha = np.full(k, np.nan) if alpha is None else np.asarray(alpha, float).reshape(k)
    phase = run.get("phase")
    phase = None if phase is None else np.asarray(phase).reshape(k).astype(int)
    n_phases = int(phase.max()) + 1 if phase is not None and phase.size else 0
    phase_names = run.names("phase_names", n_phases, "phase ")

    orders: list[tuple[int, ...]] = []
    order = np.empty(k, dtype=int)
    index: dict[tuple[int, ...], int] = {}
    changes = np.flatnonzero(np.concatenate([[True], (pos[1:] != pos[:-1]).any(axis=1)])) if k else []
    for a, b in zip(changes, [*changes[1:], k], strict=True):       # rows a..b-1 share one level_position
        active = np.flatnonzero(pos[a] >= 0)
        key = tuple(int(j) for j in active[np.argsort(pos[a, active], kind="stable")])
        if key not in index:
            index[key] = len(orders)
            orders.append(key)
        order[a:b] = index[key]

    transitions: list[tuple[int, ...]] = [()]
    in_transition = np.zeros(k, dtype=int)
    finite = np.isfinite(alpha)
    r = 0
    while r < k:
        if not finite[r]:
            r += 1
            continue
        start = r
        while r < k and finite[r]:
            r += 1
        lo, hi = max(start - 1, 0), min(r, k - 1)
        changed = _levels_in_transition(pos[lo:hi + 1])
        if changed not in transitions:
            transitions.append(changed)
        in_transition[start:r] = transitions.index(changed)
    return StackState(names, phase_names, orders, order, transitions, in_transition, alpha,
                      np.asarray(status, dtype=np.int8), residual, phase)


def _levels_in_transition(block: np.ndarray) -> tuple[int, ...]:
    """Levels (indices) in transition over ``block`` (rows of ``level_position`` around one transition)."""
    active = block >= 0
    toggled = np.flatnonzero((active != active[0]).any(axis=0))
    if toggled.size:
        return tuple(int(j) for j in toggled)
    return tuple(int(j) for j in np.flatnonzero((block != block[0]).any(axis=0)))
