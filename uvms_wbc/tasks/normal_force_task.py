"""L_f: the normal contact force (paper Sec. 3.1.3, Table 2 gain 0.0036), through the a_n row of J_sa (the
paper's) or the tool tip's own normal rate."""

from __future__ import annotations

from typing import Any

import numpy as np

from uvms_wbc.config_reader import Key, above
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.observation import VisionForceObservation
from uvms_wbc.tasks.compiled_levels import kernel, no_cap
from uvms_wbc.tasks.registry import register_task
from uvms_wbc.tasks.task import Reference, ReferenceLike, Task, TaskContext

ROWS = ("a_n", "tool")


@register_task("normal_force")
class NormalForceTask(Task):
    """One row ``J zeta = -lambda (f* - f)`` [m/s], ``lambda`` in m/s per N; ``f`` is the *measured* force.

    ``row = "a_n"`` (the paper): ``J = J_sa[2]``, the rate of the normal image moment, i.e. of the camera's
    distance to the wall. Pressing harder means ``a_n`` falling, hence the minus sign: the paper prints
    ``x_dot = lambda e``, which with ``e = f* - f > 0`` (too little force) would back away from the wall; the
    extraction lost the sign (docs/equations.md §3: it drops them).

    ``row = "tool"``: ``J = -n_I^T J_tip`` (minus the tool tip's rate into the wall), the same law on the
    point where the force acts. The two rows agree while E does not rotate; when it does, a camera beside the
    tool (8 cm in ``models/vision.toml``) sees ``a_n`` stand still while the tip moves along the normal, so
    the orientation task, solved in the force row's null space, still moves the tip and the force with it
    (the paper's row leaves a bias of 0.2-0.4 N in our runs; see the README).
    """

    summary = "L_f: the normal contact force to f* (paper Sec. 3.1.3; 1 row)"
    error_unit = "N"
    level_unit = "m/s"
    #: 0.5 N: the paper's set-up's 5 % of f* = 10 N, the band of the force metrics (uvms_wbc/sim/metrics.py),
    #: which are what the runs report for this task
    settling_tolerance = 0.5

    observation = VisionForceObservation
    keys = (Key("force", "number", default=10.0, range=above(0.0, 1e4, "N"),
                doc="f*: the normal force to press with [N] (> 0: the tool presses, it cannot pull on the wall; "
                "at most 10 kN, far beyond what the thrusters push)"),
            Key("row", "string", default="a_n", choices=ROWS,
                doc="the row the law acts on: a_n (the paper's J_sa row) or tool (the tool tip's normal rate)"))

    @classmethod
    def build(cls, context: TaskContext, *, force: float, **values: Any) -> Task:
        return cls(force, **values)

    def __init__(self, reference: ReferenceLike = 10.0, gain: float = 0.0036,
                 max_rate: float | None = None, weight: float = 1.0, name: str = "normal_force", *,
                 row: str = "a_n"):
        super().__init__(name, gain, max_rate, weight)
        if row not in ROWS:
            raise ParameterError(f"{name}: unknown force row '{row}' (choose from {', '.join(ROWS)})")
        self.row = row
        self.reference = Reference(reference, 1, f"{name} reference")

    def compute_error(self, obs: VisionForceObservation, t: float) -> np.ndarray:
        """``f* - f`` [N]."""
        return self.reference(t) - np.array([obs.force])

    def bounds(self, obs: VisionForceObservation, t: float) -> tuple[np.ndarray, np.ndarray]:
        target = self.saturate(-self.gain * self.error(obs, t))
        return target, target

    def compute_jacobian(self, obs: VisionForceObservation) -> np.ndarray:
        return obs.J_sa[2:3] if self.row == "a_n" else -obs.J_tool_n

    def kernel_input(self, obs: VisionForceObservation, t: float) -> tuple:
        return (_KERNEL, self.gain, no_cap(self.max_rate), self.reference(t), obs.force,
                self.compute_jacobian(obs))


_KERNEL = kernel("normal_force")
