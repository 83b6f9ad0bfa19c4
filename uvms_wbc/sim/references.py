"""The references a run records beside what it measured, rebuilt from the stack's tasks at each record step:
the features' ``s*(t)``, the end-effector attitude's reference, and where the tool tip would be with both met.

A task's reference is often one constant array returned again and again; what is derived from it (the unit
quaternion, the tool lever in I) is kept while the task returns the same array object, so a constant
reference costs one computation per run, not one per row.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from uvms_wbc.scene import Scene
from uvms_wbc.small_arrays import norm
from uvms_wbc.tasks import Task

_NAN3 = np.full(3, np.nan)


class References:
    """The record's references from ``tasks`` (the first tangential-moments, normal-moment and end-effector
    orientation tasks; a missing one gives NaN) and ``scene`` (the paper's set-up, for the tool tip)."""

    def __init__(self, tasks: Mapping[str, Task], scene: Scene | None):
        def first(kind: str) -> Task | None:
            return next((task for task in tasks.values() if type(task).type_name == kind), None)

        self._tangential = first("tangential_moments")
        self._normal = first("normal_moment")
        self._orientation = first("ee_orientation")
        self._scene = scene
        self._unit_reference: tuple[np.ndarray, np.ndarray] | None = None   # (E's reference, normalised)
        self._tool_lever_I: tuple[np.ndarray, np.ndarray] | None = None     # (that, the tool lever in I)
        self._offset3: tuple[object, np.ndarray] | None = None              # (scene.offset, as a 3-vector)
        self._features: tuple[object, object, np.ndarray] | None = None     # (the two references, s*)
        self._tool: tuple[object, object, object, np.ndarray] | None = None  # (s*, E's reference, offset, tip)

    def features(self, t: float) -> np.ndarray:
        """``s*(t)`` (3,) = (x_n*, y_n*, a_n*): the tangential task's reference and the normal-moment task's
        a_n* [m] (NaN where absent); read-only, the same array again while both tasks return the same arrays."""
        xy = self._tangential.reference(t) if self._tangential is not None else None
        a = self._normal.reference(t) if self._normal is not None else None
        kept = self._features
        if kept is not None and kept[0] is xy and kept[1] is a:
            return kept[2]
        out = _NAN3.copy()
        if xy is not None:
            out[:2] = xy
        if a is not None:
            out[2] = a[0]
        out.setflags(write=False)
        self._features = (xy, a, out)
        return out

    def ee_quaternion(self, t: float) -> np.ndarray:
        """The end-effector orientation task's reference attitude of E in I at ``t``, a unit quaternion (w, x, y,
        z) (NaN without the task); the same read-only array again while the task's reference is the same array
        (a constant one)."""
        task = self._orientation
        if task is None:
            return np.full(4, np.nan)
        ref = task.reference(t)
        kept = self._unit_reference
        if kept is None or kept[0] is not ref:
            unit = ref / norm(ref)
            unit.setflags(write=False)
            kept = self._unit_reference = (ref, unit)
        return kept[1]

    @functools.cached_property
    def _tool_lever_E(self) -> np.ndarray:
        """The tool tip seen from the camera's origin, in E [m] (both fixed on E)."""
        return self._scene.tool_tip_E - self._scene.mount.l_c_E

    def tool(self, s_ref: np.ndarray, quat_ref: np.ndarray) -> np.ndarray:
        """Tool-tip position in I [m] (3,) at which the camera would see the features ``s_ref`` with E at the
        attitude ``quat_ref`` (w, x, y, z); NaN when the quaternion is not finite (no task sets it). Needs the
        scene. Read-only, the same array again for the same ``s_ref`` and ``quat_ref`` arrays (constant
        references)."""
        scene = self._scene
        offset = scene.offset
        kept = self._tool
        if kept is not None and kept[0] is s_ref and kept[1] is quat_ref and kept[2] is offset:
            return kept[3]
        w, x, y, z = quat_ref.tolist()
        if not math.isfinite(w + x + y + z):      # a NaN or an infinity in the quaternion (no task sets it)
            return np.full(3, np.nan)
        kept = self._offset3
        if kept is None or kept[0] is not offset:          # (x_n, y_n) offset as a 3-vector, made once per offset
            kept = self._offset3 = (offset, np.array([offset[0], offset[1], 0.0]))
        p_C = scene.target.centroid_I - scene.target.R_I_A @ (s_ref - kept[1])
        kept = self._tool_lever_I
        if kept is None or kept[0] is not quat_ref:       # the lever in I, again while the reference stays
            R_I_E = pin.Quaternion(w, x, y, z).toRotationMatrix()
            kept = self._tool_lever_I = (quat_ref, R_I_E @ self._tool_lever_E)
        tip = p_C + kept[1]
        tip.setflags(write=False)
        self._tool = (s_ref, quat_ref, offset, tip)
        return tip
