"""What a run records: the channels of its rows (:func:`channels`), the run file's attributes
(:func:`run_attributes`), and :class:`RunRecord`, which keeps every row of the run in memory (the result's
arrays, the metrics) and writes them to the run file (``run.h5``, :class:`~uvms_wbc.sim.recorder.RunRecorder`)
a flush's worth at a time.

One row per record step: the plant's state and inputs from the compiled loop (:class:`RowBlock`, the rows of
one stretch between two stack steps), the stack's reference and the whole-body solve's per-level results, the
norm of each task's error, the end-effector pose and, with the paper's set-up, the features, the force and
their references.

A level's per-level channels follow one rule (:func:`level_rows`): a level the stack solves strictly has its
place in the stack, its solve status and its residual; a level CWBC is blending (inserting, removing, or
swapping with its neighbour) has the status ``blending``, its place in the stack that holds it (the stack an
inserted level goes to, the one a removed or swapped level comes from) and its own residual at zeta*; a level
outside the stack has -1, -1 and NaN.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin

from uvms_wbc import _sim
from uvms_wbc._version import __version__
from uvms_wbc.control.whole_body import ACTUATION, WholeBodyOutput
from uvms_wbc.exceptions import ShapeError
from uvms_wbc.observation import KinematicObservation
from uvms_wbc.sim.components import RunComponents
from uvms_wbc.sim.metrics import task_tolerances
from uvms_wbc.sim.recorder import RunFileWriteError, RunRecorder
from uvms_wbc.sim.references import References
from uvms_wbc.small_arrays import norm
from uvms_wbc.tasks import Task

#: the stack's phases, as the ``phase`` channel numbers them
PHASES = ("steady", "insert", "remove", "swap", "direct")
_PHASE_CODES = {name: i for i, name in enumerate(PHASES)}     # the phase channel's numbers, by phase
#: the ``level_status`` channel's codes (-1: the level is not in the stack; ``blending``: CWBC is blending it in,
#: out or past a neighbour, its status in that solve not recorded)
STATUS = {"solved": 0, "inaccurate": 1, "fallback": 2, "blending": 3}


#: the unit of the rows of a level that is not a task: the actuation level's U^T zeta[:6] mixes forces' and
#: moments' directions of body velocity
LEVEL_UNITS = {ACTUATION: "m/s, rad/s"}


def recorded_error_tasks(components: RunComponents) -> tuple[tuple[str, Task], ...]:
    """The tasks whose error norm the record keeps, by name: every equality task but the force task (its
    metrics are the true force's)."""
    c = components
    return tuple((name, task) for name, task in c.tasks.items()
                 if type(task).compute_error is not Task.compute_error and name != c.force_task)


def channels(components: RunComponents) -> dict[str, tuple[tuple[int, ...], str]]:
    """The run's channels: name -> (shape of one row, dtype)."""
    r, L = components.robot, len(components.level_names)
    f8 = "f8"
    count = r.thrusters.count if r.thrusters is not None else 0
    out = {
        "t": ((), f8), "q": ((r.nq,), f8), "v": ((r.nv,), f8), "zeta_ref": ((r.nv,), f8),
        "tau": ((r.nv,), f8), "thrust": ((count,), f8), "alpha": ((), f8),
        "quat_ee": ((4,), f8), "p_ee": ((3,), f8), "level_residual": ((L,), f8), "level_status": ((L,), "i1"),
        "level_position": ((L,), "i1"), "phase": ((), "i1"),
        "task_error": ((len(recorded_error_tasks(components)),), f8),
    }
    if components.scene is not None:
        out.update({"s": ((3,), f8), "s_ref": ((3,), f8), "force_true": ((), f8), "force_measured": ((), f8),
                    "force_raw": ((), f8), "force_ref": ((), f8), "quat_ee_ref": ((4,), f8), "p_tool": ((3,), f8),
                    "p_tool_ref": ((3,), f8)})
    return out


def run_attributes(components: RunComponents, tolerances: Mapping[str, float | None] | None = None
                   ) -> dict[str, Any]:
    """The run file's attributes: the scenario (its text, name, overrides), controller, seed, package version,
    time steps [s], duration [s], level and phase names, the ``task_error`` channel's tasks with their error
    units and settling bands (``tolerances``, by task: default the task types'), the robot (URDF text, frames)
    and, with the paper's set-up, the target points, the wall and the camera (intrinsics [px], mount in E)."""
    c, scene, robot = components, components.scene, components.robot
    recorded = recorded_error_tasks(c)
    bands = task_tolerances(c.tasks) if tolerances is None else tolerances
    out = {
        "scenario": c.source_text, "scenario_name": c.name, "controller": c.controller, "seed": c.seed,
        "overrides": dict(c.overrides),
        "version": __version__, "dt_plant": c.dt, "dt_record": c.every_record * c.dt,
        "duration": c.duration, "level_names": c.level_names, "phase_names": list(PHASES),
        "dt_stack": c.every_stack * c.dt,
        "task_error_names": [name for name, _ in recorded],
        "task_error_units": [type(task).error_unit for _, task in recorded],
        "task_tolerances": [bands.get(name) for name, _ in recorded],
        "level_units": [type(c.tasks[name]).level_unit if name in c.tasks else LEVEL_UNITS.get(name, "")
                        for name in c.level_names],
        "urdf": robot.urdf_text, "ee_frame": robot.ee_frame, "world_frame": robot.params.world_frame,
    }
    if robot.tool_frame is not None:
        out["tool_frame"] = robot.tool_frame
    if scene is not None:
        cam = scene.camera
        R = pin.Quaternion(scene.mount.R_E_C)
        out.update({
            "target_points_I": scene.target.points_I, "wall_point_I": scene.contact.point_I,
            "wall_normal_I": scene.contact.normal_I,
            "camera": {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy, "width": cam.width,
                       "height": cam.height},
            "camera_l_c_E": scene.mount.l_c_E, "camera_quaternion_E_C": [R.w, R.x, R.y, R.z],
        })
    return out


#: the channels of the compiled loop's rows, in their order in each row (:meth:`uvms_wbc._sim.InnerLoop.advance`):
#: a run record keeps them side by side in one array, each channel a view of its columns
PACKED = ("t", "q", "v", "zeta_ref", "tau", "thrust", "force_true", "force_measured", "force_raw")


@functools.lru_cache(maxsize=64)
def packed_columns(nq: int, nv: int, thrusters: int) -> tuple[Mapping[str, int | slice], int]:
    """Each :data:`PACKED` channel's columns in a row (an index for a scalar channel, a slice for a vector
    one; read-only, the same mapping for the same sizes) and the row's width, for a robot of ``nq``, ``nv``
    and ``thrusters``."""
    widths = {"t": None, "q": nq, "v": nv, "zeta_ref": nv, "tau": nv, "thrust": thrusters, "force_true": None,
              "force_measured": None, "force_raw": None}      # None: a scalar channel
    out: dict[str, int | slice] = {}
    pos = 0
    for name in PACKED:
        width = widths[name]
        out[name] = pos if width is None else slice(pos, pos + width)
        pos += 1 if width is None else width
    return MappingProxyType(out), pos


@dataclass(frozen=True, slots=True)
class RowBlock:
    """The rows of one stretch between two stack steps: row ``i`` is plant step ``steps[i]``, with the plant's
    state and inputs there (``rows``: (rows, width), the :data:`PACKED` channels side by side, as
    :func:`packed_columns` lays them out; :meth:`channel` reads one), and every row shares the stack's output
    of the stretch (``zeta_ref`` (nv,), the whole-body output, and ``obs``, the observation at plant step
    ``stack_step``, reused for that row)."""

    steps: Sequence[int]
    rows: np.ndarray
    columns: Mapping[str, int | slice]
    zeta_ref: np.ndarray
    wbc_out: WholeBodyOutput | None
    obs: KinematicObservation | None = None
    stack_step: int = -1

    def channel(self, name: str) -> np.ndarray:
        """Channel ``name`` of :data:`PACKED` (``q`` (rows, nq), ``force_measured`` (rows,), ...)."""
        return self.rows[:, self.columns[name]]

    @classmethod
    def from_inner_loop(cls, block: Mapping[str, Any], zeta_ref: np.ndarray, wbc_out: WholeBodyOutput | None,
                        obs: KinematicObservation | None, stack_step: int) -> RowBlock:
        """The rows of a block of the compiled loop (:meth:`uvms_wbc._sim.InnerLoop.advance`): a read-only
        view of its one buffer."""
        steps = block["steps"]
        nq, nv, _, thrusters = block["widths"]
        columns, width = packed_columns(nq, nv, thrusters)
        rows = np.frombuffer(block["rows"]).reshape(len(steps), width)
        return cls(steps, rows, columns, zeta_ref, wbc_out, obs, stack_step)

    @classmethod
    def from_channels(cls, steps: Sequence[int], dt: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                      thrust: np.ndarray, force_true: np.ndarray, force_measured: np.ndarray,
                      force_raw: np.ndarray, zeta_ref: np.ndarray, wbc_out: WholeBodyOutput | None,
                      obs: KinematicObservation | None = None, stack_step: int = -1) -> RowBlock:
        """The rows from one array per channel (``q`` (rows, nq), ..., ``force_raw`` (rows,)), at the plant steps
        ``steps`` of ``dt`` [s]: what the compiled loop hands over, built in Python."""
        n = len(steps)
        columns, width = packed_columns(q.shape[1], v.shape[1], thrust.shape[1])
        rows = np.empty((n, width))
        values = {"t": np.array([int(k) * dt for k in steps]), "q": q, "v": v, "zeta_ref": np.tile(zeta_ref, (n, 1)),
                  "tau": tau, "thrust": thrust, "force_true": force_true, "force_measured": force_measured,
                  "force_raw": force_raw}
        for name in PACKED:
            rows[:, columns[name]] = values[name]
        return cls(list(steps), rows, columns, zeta_ref, wbc_out, obs, stack_step)


class RunRecord:
    """Every row of one run of ``steps`` plant steps, by channel, and, with ``path``, its run file (written as
    the rows come, a flush's worth at a time). ``references``: where the set-up's reference rows come from;
    ``tolerances``: each task's settling band by name, where it is not its type's default, on top of the
    scenario's own (``components.tolerances``; together :attr:`tolerances`, which the metrics read)."""

    def __init__(self, components: RunComponents, steps: int, path: Path | None = None,
                 references: References | None = None, tolerances: Mapping[str, float] | None = None):
        c = self._components = components
        layout = channels(c)
        #: each task's settling band by name, in its error's unit (None: the task has none)
        self.tolerances: dict[str, float | None] = task_tolerances(c.tasks, {**c.tolerances, **(tolerances or {})})
        self.recorder = (RunRecorder(path, layout, run_attributes(c, self.tolerances)) if path is not None
                         else None)
        rows = -(-steps // c.every_record)
        r = c.robot
        self._columns, width = packed_columns(r.nq, r.nv, r.thrusters.count if r.thrusters is not None else 0)
        # the compiled loop's channels side by side, as its rows come (one copy per block), each a view here
        self._packed = np.empty((rows, width))
        self._rows: dict[str, np.ndarray] = {
            name: self._packed[:, self._columns[name]] if name in self._columns else np.empty((rows, *shape), dtype)
            for name, (shape, dtype) in layout.items()}
        self._count = 0
        self._written = 0                               # how many of them are in the run file
        self._references = references if references is not None else References(c.tasks, c.scene)
        self._level_index = {name: i for i, name in enumerate(c.level_names)}
        self._level_columns: dict[tuple[str, ...], tuple] = {}         # level_rows' columns by stack order
        # the tasks whose error norm the record keeps (every equality task but the force task), by name
        self._recorded_errors: tuple[tuple[str, Task], ...] = recorded_error_tasks(c)
        self._error_tasks = tuple(task for _, task in self._recorded_errors)

    @property
    def count(self) -> int:
        """How many rows are recorded."""
        return self._count

    @property
    def error_names(self) -> tuple[str, ...]:
        """The tasks of the ``task_error`` channel's columns (every equality task but the force task)."""
        return tuple(name for name, _ in self._recorded_errors)

    @property
    def errors(self) -> list[dict[str, float]]:
        """Each row's task error norms by task (the ``task_error`` channel's rows), in their units."""
        names = self.error_names
        return [dict(zip(names, row, strict=True)) for row in self.column("task_error").tolist()]

    def column(self, name: str) -> np.ndarray:
        """The recorded rows of channel ``name`` (a view: the rows so far)."""
        return self._rows[name][: self._count]

    def arrays(self) -> dict[str, np.ndarray]:
        """The rows recorded so far, by channel (copies: they outlive the record)."""
        return {name: rows[: self._count].copy() for name, rows in self._rows.items()}

    def add(self, block: RowBlock) -> None:
        """The block's rows; each goes to the run file (if any) a flush's worth at a time."""
        if block.columns is not self._columns and block.columns != self._columns:
            raise ShapeError(f"run record: the block's rows are laid out as {dict(block.columns)}, the record's as "
                             f"{dict(self._columns)} (another robot's?)")
        k = self._count
        self._packed[k:k + len(block.steps)] = block.rows          # the compiled loop's channels, in one copy
        dt = self._components.dt
        for i, kr in enumerate(block.steps):
            self._add_row(block, i, int(kr) * dt)

    def _add_row(self, block: RowBlock, i: int, t: float) -> None:
        """Row ``i`` of ``block``, at ``t`` [s]; the block's observation is reused for the row of its stack
        step (its kinematics are this row's), the others observe again. Each value is written straight into
        its channel's row (the compiled loop's channels are in already: :meth:`add`)."""
        c, rows, k = self._components, self._rows, self._count
        wbc_out, zeta_ref = block.wbc_out, block.zeta_ref
        obs = block.obs if block.steps[i] == block.stack_step else None
        if obs is None:
            obs = c.observe(block.channel("q")[i], block.channel("v")[i], float(block.channel("force_measured")[i]))
        ee = c.robot.ee_frame_id
        residual, status, position = rows["level_residual"][k], rows["level_status"][k], rows["level_position"][k]
        residual.fill(np.nan)
        status.fill(-1)
        position.fill(-1)
        if wbc_out is not None:
            level_rows(self._level_index, wbc_out, zeta_ref, residual, status, position, self._level_columns)
            rows["alpha"][k] = wbc_out.alpha
            rows["phase"][k] = _PHASE_CODES.get(wbc_out.phase, 0)
        else:
            rows["alpha"][k] = np.nan
            rows["phase"][k] = 0
        # the task errors the levels of this step were built from (Task.error keeps them), else computed now
        errors = rows["task_error"][k]
        for j, task in enumerate(self._error_tasks):
            errors[j] = norm(task.error(obs, t))
        rows["quat_ee"][k] = obs.quaternion(ee)
        rows["p_ee"][k] = obs.position(ee)
        if c.scene is not None:
            refs = self._references
            s_ref = refs.features(t)
            quat_ref = refs.ee_quaternion(t)
            rows["s"][k] = obs.s
            rows["s_ref"][k] = s_ref
            rows["force_ref"][k] = c.force_ref
            rows["quat_ee_ref"][k] = quat_ref
            rows["p_tool"][k] = obs.position(c.robot.tool_frame_id)
            rows["p_tool_ref"][k] = refs.tool(s_ref, quat_ref)
        self._count = k + 1
        recorder = self.recorder
        if recorder is not None and self._count - self._written >= recorder.flush_every:
            self.write()

    def write(self) -> None:
        """The rows recorded since the last write, to the run file (and to disk); nothing without one."""
        start, stop = self._written, self._count
        self._written = stop
        if self.recorder is not None and stop > start:
            self.recorder.append_rows({name: rows[start:stop] for name, rows in self._rows.items()})

    def close(self, events: list[dict], complete: bool, reason: str) -> None:
        """The rows not yet written, the events and the run's end, to the run file; then it is closed (a write
        that fails now marks the run incomplete with that failure as its reason, as
        :meth:`~uvms_wbc.sim.recorder.RunRecorder.close` says). Nothing without a run file."""
        recorder = self.recorder
        if recorder is None:
            return
        if recorder.failure is None:
            with contextlib.suppress(RunFileWriteError):
                self.write()
        recorder.set_attr("events", events)
        recorder.close(complete, reason)


def level_rows(index: Mapping[str, int], wbc_out: WholeBodyOutput, zeta_ref: np.ndarray, residual: np.ndarray,
               status: np.ndarray, position: np.ndarray, cache: dict | None = None) -> None:
    """The per-level channels of one row (``index``: each level's column, by name): every level in the stack's
    residual ``||w||``, ``w = J zeta_ref - clip(J zeta_ref, lower, upper)`` (compiled:
    :func:`uvms_wbc._sim.level_residuals`), solve status and place in the stack. A level being blended
    (``wbc_out.blending``) has the status ``blending`` and its place in ``wbc_out.blend_stack``, the stack that
    holds it (the module's rule); so have the other levels while it blends. A fallback marks every level.
    ``cache``: a dict this function keeps each stack order's columns in (the run's record passes its own)."""
    blending = getattr(wbc_out, "blending", ())
    order = (getattr(wbc_out, "blend_stack", ()) or wbc_out.active) if blending else wbc_out.active
    key = order if type(order) is tuple else tuple(order)
    kept = cache.get(key) if cache is not None else None
    if kept is None:      # the stack's levels that have a column: their names, columns and places in the stack
        active = [(j, index[name], name) for j, name in enumerate(order) if name in index]
        kept = (tuple(name for _, _, name in active), np.array([i for _, i, _ in active], dtype=np.intp),
                np.array([j for j, _, _ in active], dtype=position.dtype))
        if cache is not None:
            cache[key] = kept
    names, columns, places = kept
    if not names:
        return
    diagnostics = wbc_out.diagnostics
    levels = wbc_out.levels
    residual[columns] = _sim.level_residuals([levels[name] for name in names], zeta_ref)
    position[columns] = places
    if getattr(diagnostics, "fallback", False):
        status[columns] = STATUS["fallback"]
        return
    statuses = level_statuses(diagnostics)
    blended = STATUS["blending"]
    status[columns] = [blended if name in blending else STATUS.get(statuses.get(name, "solved"), 0)
                       for name in names]


def level_statuses(diagnostics: Any) -> dict[str, str]:
    """Each level's solve status by name. The cascade's diagnostics hold them beside the level names
    (:attr:`~uvms_wbc.solvers.Diagnostics.statuses`); reading them there spares the per-level reports, which
    compute every residual again (the record has its own). Diagnostics of another kind: their reports."""
    names, statuses = getattr(diagnostics, "names", None), getattr(diagnostics, "statuses", None)
    if names is None or statuses is None:
        return {r.name: r.status for r in diagnostics.levels} if diagnostics is not None else {}
    out = dict(zip(names, statuses, strict=False))     # (a status beyond the names is not a level's)
    if len(statuses) < len(names):          # levels the solver gave no status: "" as their reports say
        out.update((name, "") for name in names[len(statuses):])
    return out
