"""Loader of the vision / contact / force-sensor set-up file ``models/vision.toml``.

Every section and key of the schema below is required and no other is accepted; a missing,
unknown or ill-typed key raises :class:`VisionConfigError` naming the key and the file. The
numbers and their sources are in the TOML file itself.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

import uvms_wbc
from uvms_wbc.contact import ContactPlane
from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.force_sensor import ForceSensor
from uvms_wbc.validation import as_vector
from uvms_wbc.vision.camera import PinholeCamera
from uvms_wbc.vision.camera_mount import CameraMount
from uvms_wbc.vision.exceptions import VisionConfigError
from uvms_wbc.vision.moments import desired_area
from uvms_wbc.vision.target import Target

# section -> key -> kind: "float", "bool", or an int n for a list of n floats
_SCHEMA: dict[str, dict[str, str | int]] = {
    "camera": {
        "h_fov_deg": "float",
        "v_fov_deg": "float",
        "width": "float",
        "height": "float",
        "z_min": "float",
    },
    "mount": {"l_c": 3, "quaternion_E_C": 4},
    "tool": {"tip": 3},
    "wall": {"x_e": "float", "normal": 3},
    "target": {"side": "float", "extra_point": "bool", "x_axis_hint": 3},
    "features": {"z_star": "float", "tangential_offset": 2},
    "contact": {"stiffness": "float", "damping": "float"},
    "force_sensor": {"snr_db": "float", "reference_force": "float", "cutoff_hz": "float"},
}


@dataclass(frozen=True)
class VisionSetup:
    """The default set-up read from ``vision.toml`` (frames and units: see the file).

    Attributes:
        camera: the pinhole camera.
        mount: the fixed transform E -> C (``l_c`` in E, ``R_E_C``).
        tool_tip_E: tool tip in E [m], (3,).
        wall_x_e: wall offset along its normal [m]; wall_normal_I: unit normal into the wall, in I.
        target_side [m], target_extra_point, target_x_axis_hint_I: the target pattern.
        z_star: ``Z*`` [m]; tangential_offset: ``(o_x, o_y)`` [m] added to ``(x_n, y_n)``.
        contact_stiffness [N/m], contact_damping [N s/m]: the contact law (a change during a run is the
        scenario's: ``[contact_change]`` in its file).
        sensor_snr_db [dB], sensor_reference_force [N], sensor_cutoff_hz [Hz] or None.
        source: the file read.
    """

    camera: PinholeCamera
    mount: CameraMount
    tool_tip_E: np.ndarray
    wall_x_e: float
    wall_normal_I: np.ndarray
    target_side: float
    target_extra_point: bool
    target_x_axis_hint_I: np.ndarray
    z_star: float
    tangential_offset: np.ndarray
    contact_stiffness: float
    contact_damping: float
    sensor_snr_db: float
    sensor_reference_force: float
    sensor_cutoff_hz: float | None
    source: Path

    def make_target(self, center_I: ArrayLike) -> Target:
        """The target pattern centred at ``center_I`` [m], which must lie on the wall (1e-6 m)."""
        c = as_vector(center_I, 3, "center_I")
        off = float(self.wall_normal_I @ c) - self.wall_x_e
        if abs(off) > 1e-6:
            raise VisionConfigError(f"target centre {c.tolist()} is {off:.4g} m off the wall plane")
        return Target.square(
            c, self.wall_normal_I, self.target_side, self.target_x_axis_hint_I, self.target_extra_point
        )

    def a_star(self, target: Target) -> float:
        """``a*`` of ``target`` at ``z_star`` (:func:`~uvms_wbc.vision.moments.desired_area`)."""
        return desired_area(target, self.z_star)

    def make_contact(self) -> ContactPlane:
        """A fresh contact plane with the initial (Sec. 5.1) parameters."""
        return ContactPlane(
            self.wall_x_e * self.wall_normal_I,
            self.wall_normal_I,
            self.contact_stiffness,
            self.contact_damping,
        )

    def make_force_sensor(self, dt: float, seed: int | None = None) -> ForceSensor:
        """A force sensor with the file's noise and filter settings, sampled every ``dt`` [s]."""
        return ForceSensor(
            snr_db=self.sensor_snr_db,
            reference_force=self.sensor_reference_force,
            seed=seed,
            cutoff_hz=self.sensor_cutoff_hz,
            dt=dt,
        )


def default_config_path() -> Path:
    """``vision.toml`` shipped with the package (wheel: ``uvms_wbc/_models``; source tree: ``models/``)."""
    pkg = Path(uvms_wbc.__file__).resolve().parent
    for candidate in (pkg / "_models" / "vision.toml", pkg.parent / "models" / "vision.toml"):
        if candidate.is_file():
            return candidate
    raise VisionConfigError(f"vision.toml not found in {pkg / '_models'} or {pkg.parent / 'models'}")


def load_vision_config(path: str | Path | None = None) -> VisionSetup:
    """Read and check a vision set-up file (default: :func:`default_config_path`)."""
    file = default_config_path() if path is None else Path(path)
    try:
        with file.open("rb") as fh:
            raw = tomllib.load(fh)
    except FileNotFoundError:
        raise VisionConfigError(f"{file}: file not found") from None
    except OSError as exc:
        raise VisionConfigError(f"{file}: cannot be read: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise VisionConfigError(f"{file}: not valid TOML: {exc}") from exc
    v = _read(raw, file)
    try:
        camera = PinholeCamera.from_fov(
            math.radians(v["camera"]["h_fov_deg"]),
            math.radians(v["camera"]["v_fov_deg"]),
            v["camera"]["width"],
            v["camera"]["height"],
            v["camera"]["z_min"],
        )
    except UvmsWbcError as exc:
        raise VisionConfigError(f"{file}: [camera]: {exc}") from exc
    try:
        mount = CameraMount.from_quaternion(v["mount"]["l_c"], v["mount"]["quaternion_E_C"])
    except UvmsWbcError as exc:
        raise VisionConfigError(f"{file}: [mount]: {exc}") from exc
    normal = v["wall"]["normal"]
    n_norm = float(np.linalg.norm(normal))
    if n_norm < 1e-12:
        raise VisionConfigError(f"{file}: [wall] normal must be non-zero")
    normal = normal / n_norm
    cutoff = v["force_sensor"]["cutoff_hz"]
    setup = VisionSetup(
        camera=camera,
        mount=mount,
        tool_tip_E=v["tool"]["tip"],
        wall_x_e=v["wall"]["x_e"],
        wall_normal_I=normal,
        target_side=v["target"]["side"],
        target_extra_point=v["target"]["extra_point"],
        target_x_axis_hint_I=v["target"]["x_axis_hint"],
        z_star=v["features"]["z_star"],
        tangential_offset=v["features"]["tangential_offset"],
        contact_stiffness=v["contact"]["stiffness"],
        contact_damping=v["contact"]["damping"],
        sensor_snr_db=v["force_sensor"]["snr_db"],
        sensor_reference_force=v["force_sensor"]["reference_force"],
        sensor_cutoff_hz=None if cutoff == 0.0 else cutoff,
        source=file,
    )
    _check_ranges(setup, file)
    return setup


def _read(raw: dict[str, Any], file: Path) -> dict[str, dict[str, Any]]:
    unknown = sorted(set(raw) - set(_SCHEMA))
    if unknown:
        raise VisionConfigError(f"{file}: unknown section [{unknown[0]}] (expected one of {sorted(_SCHEMA)})")
    out: dict[str, dict[str, Any]] = {}
    for section, keys in _SCHEMA.items():
        if section not in raw:
            raise VisionConfigError(f"{file}: missing section [{section}]")
        table = raw[section]
        if not isinstance(table, dict):
            raise VisionConfigError(f"{file}: [{section}] must be a table")
        extra = sorted(set(table) - set(keys))
        if extra:
            raise VisionConfigError(
                f"{file}: unknown key '{extra[0]}' in [{section}] (expected {sorted(keys)})"
            )
        out[section] = {}
        for key, kind in keys.items():
            if key not in table:
                raise VisionConfigError(f"{file}: missing key '{key}' in [{section}]")
            out[section][key] = _convert(table[key], kind, f"{file}: [{section}] {key}")
    return out


def _convert(value: Any, kind: str | int, where: str) -> Any:
    if kind == "bool":
        if not isinstance(value, bool):
            raise VisionConfigError(f"{where} must be true or false, got {value!r}")
        return value
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise VisionConfigError(f"{where} must be a finite number, got {value!r}")
        return float(value)
    assert isinstance(kind, int)
    if (
        not isinstance(value, list)
        or len(value) != kind
        or not all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in value)
    ):
        raise VisionConfigError(f"{where} must be a list of {kind} finite numbers, got {value!r}")
    return np.array(value, dtype=float)


def _check_ranges(s: VisionSetup, file: Path) -> None:
    checks = [
        (s.target_side > 0.0, "[target] side must be > 0"),
        (s.z_star > 0.0, "[features] z_star must be > 0"),
        (s.contact_stiffness >= 0.0, "[contact] stiffness must be >= 0"),
        (s.contact_damping >= 0.0, "[contact] damping must be >= 0"),
        (s.sensor_cutoff_hz is None or s.sensor_cutoff_hz > 0.0, "[force_sensor] cutoff_hz must be >= 0"),
    ]
    for ok, message in checks:
        if not ok:
            raise VisionConfigError(f"{file}: {message}")
    try:
        s.make_target(s.wall_x_e * s.wall_normal_I)  # the pattern and hint are valid
    except UvmsWbcError as exc:
        raise VisionConfigError(f"{file}: [target]: {exc}") from exc
