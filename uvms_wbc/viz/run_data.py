"""A recorded run, checked for what a replay or a plot needs: :func:`load_replay_run`.

Wraps :func:`uvms_wbc.sim.recorder.load_run` and adds the checks that the viewer and the plots rely on:
the run has rows, ``t`` increases, ``q`` fits the robot of the run's ``urdf`` attribute, and the rows with a
non-finite ``q`` (a run that diverged) are cut off. Every failure is a :class:`RunFileError` that names the
file and what is missing or wrong. What is optional (a channel or attribute that only one drawing uses) is
reported in :attr:`ReplayRun.notes` instead, and that drawing is skipped.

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
from uvms_wbc.sim.recorder import Run, RunFileError, load_run

#: Channels without which nothing can be replayed.
REQUIRED_CHANNELS = ("t", "q")
#: Attributes a run with the vision/force set-up writes (the wall, the target, the camera mount).
VISION_ATTRS = ("wall_point_I", "wall_normal_I", "target_points_I", "camera_l_c_E", "camera_quaternion_E_C")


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
        RunFileError: the folder or ``run.h5`` is missing, the file is not a readable run file, a required
            channel (``t``, ``q``) is missing, the run has no rows, ``q`` is not (rows, nq) or holds no finite
            row, or ``t`` does not increase. The message names the file and what was wrong.
    """
    path = Path(run_dir)
    if not path.exists():
        raise RunFileError(f"run folder not found: {path}")
    if path.is_dir() and not (path / "run.h5").is_file():
        present = sorted(p.name for p in path.iterdir())[:10]
        raise RunFileError(f"{path}: no run.h5 in the run folder (it holds: {', '.join(present) or 'nothing'})")
    run = load_run(path, require=REQUIRED_CHANNELS)
    file = run.path
    recorded = len(run)
    if recorded == 0:
        raise RunFileError(f"{file}: the run has no recorded rows (stop_reason: {run.attrs.get('stop_reason')!r})")
    q = run["q"]
    if q.ndim != 2 or q.shape[1] < 7:
        raise RunFileError(f"{file}: channel 'q' has shape {q.shape}, expected (rows, nq >= 7)")
    t = run["t"]
    if t.ndim != 1:
        raise RunFileError(f"{file}: channel 't' has shape {t.shape}, expected (rows,)")
    notes: list[str] = []
    good = np.isfinite(q).all(axis=1) & np.isfinite(t)
    rows = recorded if good.all() else int(np.argmin(good))
    if rows == 0:
        raise RunFileError(f"{file}: the first row of 'q' or 't' is not finite: nothing to replay")
    if rows < recorded:
        notes.append(f"rows {rows}..{recorded - 1} have a non-finite q or t: replay stops at t = {t[rows - 1]:.3f} s")
    if rows > 1 and not np.all(np.diff(t[:rows]) > 0):
        bad = int(np.argmin(np.diff(t[:rows]) > 0))
        raise RunFileError(f"{file}: channel 't' does not increase at row {bad + 1} "
                           f"({t[bad]:.6g} s then {t[bad + 1]:.6g} s)")
    arrays = {name: a[:rows] for name, a in run.arrays.items()}
    trimmed = Run(run.path, arrays, run.attrs)
    return ReplayRun(trimmed, rows, recorded, notes)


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
