"""A recorded run, checked for what a replay or a plot needs: :func:`load_replay_run`.

Wraps :func:`uvms_wbc.sim.recorder.load_run` (which checks the rows and ``t``) and adds the checks that the
viewer and the plots rely on: the run has rows, ``q`` fits the robot of the run's ``urdf`` attribute, the rows
with a non-finite ``q`` (a run that diverged) are cut off, and in the rows kept the base quaternions are of unit
norm (within :data:`QUATERNION_TOLERANCE`) and the positions (``q``'s, ``p_tool``, ``p_tool_ref``, ``p_ee``)
within :data:`POSITION_BOUND` of the origin. Every failure is a :class:`RunFileError` that names the file and
what is missing or wrong (the channel and its first bad row). What is optional (a channel or attribute that
only one drawing uses) is reported in :attr:`ReplayRun.notes` instead, and that drawing is skipped.

Frames: I is the inertial frame of the run (NED unless the run's ``world_frame`` attribute says ``"ENU"``),
positions in metres, forces in newtons, times in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from uvms_wbc.model.loader import mesh_package_dirs, parsed_geometry, parsed_model
from uvms_wbc.sim.recorder import Run, RunFileError, check_time, load_run
from uvms_wbc.tasks.frame_position_task import POSITION

#: Channels without which nothing can be replayed.
REQUIRED_CHANNELS = ("t", "q")
#: Attributes a run with the vision/force set-up writes (the wall, the target, the camera mount).
VISION_ATTRS = ("wall_point_I", "wall_normal_I", "target_points_I", "camera_l_c_E", "camera_quaternion_E_C")
#: [m] every coordinate of a position in a run is within this of the origin (the scenarios' bound, 10 km)
POSITION_BOUND = float(POSITION.high)
#: how far from 1 the norm of a recorded unit quaternion may be (a loose bound: they are unit to rounding)
QUATERNION_TOLERANCE = 1e-3
#: a direction (the wall's normal) shorter than this is no direction
MIN_DIRECTION_NORM = 1e-12
#: channels of positions in I [m], (rows, 3), checked against POSITION_BOUND (NaN rows are gaps, kept)
POSITION_CHANNELS = ("p_tool", "p_tool_ref", "p_ee")


@dataclass
class RobotModels:
    """The kinematic model and its visual geometry, built from a run's URDF (or the default robot)."""

    model: pin.Model
    visual_model: pin.GeometryModel
    source: str           # "run attribute 'urdf'" or "default robot (load_uvms)"
    tool_frame_id: int | None
    ee_frame_id: int | None


@dataclass
class ReplayRun:
    """A run ready for the viewer and the plots.

    ``run`` holds the channels truncated to ``rows`` rows; ``notes`` lists what was missing, cut or
    unusual (shown in the overlay and printed by the CLI); ``rows_recorded`` is the row count on file.
    """

    run: Run
    rows: int
    rows_recorded: int
    notes: list[str] = field(default_factory=list)

    # ------------------------------------------------------------------ access
    @property
    def path(self) -> Path:
        """The run file's path."""
        return self.run.path

    @property
    def attrs(self) -> dict[str, Any]:
        """The run file's attributes (JSON values decoded)."""
        return self.run.attrs

    @property
    def complete(self) -> bool:
        """Whether the run reached its end."""
        return self.run.complete

    @property
    def stop_reason(self) -> str:
        """Why the run stopped (``unknown`` when the file does not say)."""
        return str(self.attrs.get("stop_reason", "unknown"))

    def has(self, name: str) -> bool:
        """Whether the run file has the channel ``name``."""
        return name in self.run.arrays

    def __getitem__(self, name: str) -> np.ndarray:
        return self.run[name]

    def get(self, name: str) -> np.ndarray | None:
        """Channel ``name`` (rows,) or (rows, n), or None when the run lacks it."""
        return self.run.arrays.get(name)

    @property
    def t(self) -> np.ndarray:
        """Time of each row [s]."""
        return self.run["t"]

    def title(self) -> str:
        """``scenario_name (controller)`` for figure titles and the overlay."""
        name = self.attrs.get("scenario_name") or self.path.parent.name
        controller = self.attrs.get("controller")
        return f"{name} ({controller})" if controller else str(name)

    def status_line(self) -> str:
        """One line saying whether the run finished and, if not, where and why it stopped."""
        t_end = float(self.t[-1])
        if self.complete:
            return f"complete run, t = {float(self.t[0]):.2f} .. {t_end:.2f} s"
        return f"run stopped early at t = {t_end:.2f} s ({self.stop_reason}); the replay ends there"

    def names(self, attr: str, count: int, prefix: str) -> list[str]:
        """A list-of-str attribute (``level_names``, ``phase_names``) padded to ``count`` names."""
        raw = self.attrs.get(attr)
        names = [str(n) for n in raw] if isinstance(raw, list) else []
        return names[:count] + [f"{prefix}{i}" for i in range(len(names), count)]

    @property
    def has_vision(self) -> bool:
        """Whether the run had the vision/force set-up (a wall, a target, a camera): what is missing of it is
        then worth a note; a kinematic run has none of it to miss."""
        return any(name in self.attrs for name in VISION_ATTRS) or self.has("force_true")

    def vector_attr(self, name: str, size: int) -> np.ndarray | None:
        """A numeric attribute of ``size`` entries, or None (with a note) when absent or malformed; an absent
        one is noted only in a run with the vision set-up (:attr:`has_vision`)."""
        if name not in self.attrs:
            if self.has_vision:
                self.notes.append(f"attribute '{name}' missing: not drawn")
            return None
        try:
            value = np.asarray(self.attrs[name], dtype=float).reshape(-1)
        except (TypeError, ValueError):
            self.notes.append(f"attribute '{name}' is not numeric: not drawn")
            return None
        if value.size != size or not np.all(np.isfinite(value)):
            self.notes.append(f"attribute '{name}' has {value.size} entries (want {size} finite): not drawn")
            return None
        return value

    def position_attr(self, name: str, size: int = 3) -> np.ndarray | None:
        """:meth:`vector_attr` of a position (or positions, ``size`` a multiple of 3) [m]: a coordinate beyond
        :data:`POSITION_BOUND` is :class:`RunFileError`."""
        value = self.vector_attr(name, size)
        if value is not None:
            check_positions(self.path, f"attribute '{name}'", value.reshape(-1, 3), rows=False)
        return value

    def direction_attr(self, name: str) -> np.ndarray | None:
        """:meth:`vector_attr` of a direction (3 entries), normalized: one shorter than
        :data:`MIN_DIRECTION_NORM` is :class:`RunFileError` (it would be drawn as NaN)."""
        value = self.vector_attr(name, 3)
        if value is None:
            return None
        norm = float(_norm(value))
        if not norm >= MIN_DIRECTION_NORM:
            raise RunFileError(f"{self.path}: attribute '{name}' {value.tolist()} has norm {norm:.3g}: not a "
                               f"direction (norm below {MIN_DIRECTION_NORM:g})")
        unit = value / np.max(np.abs(value))          # first to about 1: no overflow in the norm
        return unit / np.linalg.norm(unit)

    def quaternion_attr(self, name: str) -> np.ndarray | None:
        """:meth:`vector_attr` of a unit quaternion (4 entries): a norm off 1 by more than
        :data:`QUATERNION_TOLERANCE` is :class:`RunFileError`."""
        value = self.vector_attr(name, 4)
        if value is not None:
            norm = float(_norm(value))
            if not abs(norm - 1.0) <= QUATERNION_TOLERANCE:
                raise RunFileError(f"{self.path}: attribute '{name}' {value.tolist()} has norm {norm:.6g}, not 1 "
                                   f"(within {QUATERNION_TOLERANCE:g}): not a unit quaternion")
        return value

    # ------------------------------------------------------------------ robot
    def robot_models(self) -> RobotModels:
        """The robot of the run: its ``urdf`` attribute with a free-flyer root and VISUAL geometry, or the
        default robot (:func:`uvms_wbc.model.load_uvms`) when the attribute is absent."""
        urdf = self.attrs.get("urdf")
        if isinstance(urdf, str) and urdf.strip():
            try:
                model = parsed_model(urdf)          # cached per process: the run's own URDF parsed once
            except (RuntimeError, ValueError) as exc:
                raise RunFileError(f"{self.path}: attribute 'urdf' is not a usable URDF: {exc}") from exc
            visual = self._visual_geometry(model, urdf)
            source = "run attribute 'urdf'"
        else:
            from uvms_wbc.model import load_uvms

            robot = load_uvms()
            model, visual = robot.model, robot.visual_model
            source = "default robot (load_uvms)"
            self.notes.append("attribute 'urdf' missing: drawing the default robot")
        nq = int(self["q"].shape[1])
        if nq != model.nq:
            raise RunFileError(f"{self.path}: channel 'q' has {nq} columns but the robot from the {source} "
                               f"has nq = {model.nq}")
        return RobotModels(model, visual, source, self._frame_id(model, "tool_frame", "tool_tip"),
                           self._frame_id(model, "ee_frame", "E"))

    def _visual_geometry(self, model: pin.Model, urdf: str) -> pin.GeometryModel:
        """The URDF's visual geometry, its ``package://`` meshes found through :func:`mesh_package_dirs`; if a
        mesh still cannot be found, its collision geometry, else a small box on every joint (with a note)."""
        dirs = mesh_package_dirs()
        for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
            try:
                geometry = parsed_geometry(urdf, kind, dirs)
            except (RuntimeError, ValueError, OSError) as exc:
                problem = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                continue
            if kind == pin.GeometryType.COLLISION:
                self.notes.append(f"visual meshes not found ({problem}): drawing the collision geometry")
            return geometry
        self.notes.append(f"no mesh of the URDF could be loaded ({problem}): drawing a box on every joint")
        return joint_boxes(model)

    def _frame_id(self, model: pin.Model, attr: str, default: str) -> int | None:
        name = str(self.attrs.get(attr) or default)
        return model.getFrameId(name) if model.existFrame(name) else None


def load_replay_run(run_dir: str | Path) -> ReplayRun:
    """Read and check a run folder (or its ``run.h5``) for replay and plotting.

    Raises:
        RunFileError: the folder or ``run.h5`` is missing, the file is not a readable run file or is
            inconsistent (:func:`~uvms_wbc.sim.recorder.load_run`: a required channel (``t``, ``q``) missing,
            channels of different lengths, ``t`` not finite ...), ``t`` does not increase, the run has no rows, ``q``
            is not (rows, nq) or holds no finite row, or, in the rows replayed, a base quaternion is not of
            unit norm or a position is beyond :data:`POSITION_BOUND`. The message names the file and what was
            wrong.
    """
    path = Path(run_dir)
    if not path.exists():
        raise RunFileError(f"run folder not found: {path}")
    if path.is_dir() and not (path / "run.h5").is_file():
        present = sorted(p.name for p in path.iterdir())[:10]
        raise RunFileError(f"{path}: no run.h5 in the run folder (it holds: {', '.join(present) or 'nothing'})")
    run = load_run(path, require=REQUIRED_CHANNELS)          # t: one finite value per row
    file = run.path
    recorded = len(run)
    if recorded == 0:
        raise RunFileError(f"{file}: the run has no recorded rows (stop_reason: {run.attrs.get('stop_reason')!r})")
    q = run["q"]
    if q.ndim != 2 or q.shape[1] < 7:
        raise RunFileError(f"{file}: channel 'q' has shape {q.shape}, expected (rows, nq >= 7)")
    t = run["t"]
    check_time(file, t)                                      # ... each above the one before
    notes: list[str] = []
    good = np.isfinite(q).all(axis=1)
    rows = recorded if good.all() else int(np.argmin(good))
    if rows == 0:
        raise RunFileError(f"{file}: the first row of 'q' is not finite: nothing to replay")
    if rows < recorded:
        notes.append(f"rows {rows}..{recorded - 1} have a non-finite q: replay stops at t = {t[rows - 1]:.3f} s")
    notes += run.notes
    arrays = {name: a[:rows] for name, a in run.arrays.items()}
    check_quaternions(file, "q", arrays["q"][:, 3:7], "base quaternion (x, y, z, w)")
    check_positions(file, "channel 'q'", arrays["q"][:, :3])
    for name in POSITION_CHANNELS:
        a = arrays.get(name)
        if a is not None and a.ndim == 2 and a.shape[1] == 3:
            check_positions(file, f"channel '{name}'", a)
    trimmed = Run(run.path, arrays, run.attrs, list(run.notes))
    return ReplayRun(trimmed, rows, recorded, notes)


def _norm(v: np.ndarray, axis: int | None = None) -> np.ndarray:
    """The Euclidean norm of ``v`` (along ``axis``) by ``hypot``: no overflow for entries up to the largest
    float (a norm beyond it is inf, silently); NaN where ``v`` holds NaN."""
    with np.errstate(over="ignore"):
        return np.hypot.reduce(v, axis=axis)


def check_quaternions(file: Path, name: str, quat: np.ndarray, what: str) -> None:
    """Each row of ``quat`` (rows, 4) of unit norm within :data:`QUATERNION_TOLERANCE`, else
    :class:`RunFileError` naming channel ``name`` and its first bad row (NaN rows are left to the caller)."""
    norm = _norm(quat, axis=1)
    bad = np.abs(norm - 1.0) > QUATERNION_TOLERANCE
    if bad.any():
        i = int(np.argmax(bad))
        raise RunFileError(f"{file}: channel '{name}' row {i}: {what} {quat[i].tolist()} has norm {norm[i]:.6g}, "
                           f"not 1 (within {QUATERNION_TOLERANCE:g})")


def check_positions(file: Path, what: str, p: np.ndarray, rows: bool = True) -> None:
    """Every coordinate of the positions ``p`` (rows, 3) [m] within :data:`POSITION_BOUND` of the origin (NaN
    is a gap, left to the caller), else :class:`RunFileError` naming ``what`` (``channel 'q'``) and, with
    ``rows``, its first bad row."""
    bad = (np.abs(p) > POSITION_BOUND).any(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        where = f"{what} row {i}: position" if rows else what
        raise RunFileError(f"{file}: {where} {p[i].tolist() if rows else p.reshape(-1).tolist()} m is beyond "
                           f"{POSITION_BOUND:g} m of the origin (each coordinate within ±{POSITION_BOUND:g} m)")


def frame_rows(t: np.ndarray, fps: float) -> np.ndarray:
    """Row index shown at each animation frame: frames every ``1 / fps`` s of sim time from ``t[0]`` to
    ``t[-1]`` (the last row always included), each the latest row at or before the frame's time."""
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    duration = float(t[-1] - t[0])
    n = int(np.floor(duration * fps + 1e-9)) + 1
    times = t[0] + np.arange(n) / fps
    rows = np.clip(np.searchsorted(t, times + 1e-9, side="right") - 1, 0, t.size - 1)
    if rows[-1] != t.size - 1:
        rows = np.append(rows, t.size - 1)
    return rows


JOINT_BOX = 0.08
"""[m] edge of the box drawn on every joint of a robot none of whose meshes could be loaded."""


def joint_boxes(model: pin.Model) -> pin.GeometryModel:
    """A visual model with a small box on every joint of ``model`` but the universe: a robot whose meshes are
    missing is still seen to move."""
    import coal

    geometry = pin.GeometryModel()
    for j in range(1, model.njoints):
        geometry.addGeometryObject(pin.GeometryObject(f"{model.names[j]}_box", j, pin.SE3.Identity(),
                                                      coal.Box(JOINT_BOX, JOINT_BOX, JOINT_BOX)))
    return geometry
