"""A vehicle with 1 to 7 copies of the paper's arm, from the same URDF pieces, for the variable-count scaling.

Each arm is the paper's 6-DOF arm (``models/uvms.toml``'s ``[arm]``) written by
:func:`uvms_wbc.model.build_uvms_urdf` at its own mount on the hull; the URDFs are merged into one robot
with one ``base_link``. Arm 1 keeps the single-arm names (``link1`` ... ``E``, ``tool_tip``), so
:func:`uvms_wbc.model.load_uvms` finds its end-effector with the default parameters; arm k >= 2 has every
link and joint name prefixed ``arm{k}_``. ``nv = 6 + 6 k``: 12, 18, ..., 48.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np

from uvms_wbc.exceptions import ParameterError

# (xyz [m], rpy [rad]) of each arm base in B, on the 1.2 x 0.9 x 0.8 m hull; arm 1 is the paper's mount.
MOUNTS: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = (
    ((0.65, 0.0, 0.3), (0.0, 0.0, 0.0)),
    ((-0.65, 0.0, 0.3), (0.0, 0.0, np.pi)),
    ((0.0, -0.5, 0.3), (0.0, 0.0, -np.pi / 2)),
    ((0.0, 0.5, 0.3), (0.0, 0.0, np.pi / 2)),
    ((0.65, -0.3, 0.3), (0.0, 0.0, -np.pi / 4)),
    ((0.65, 0.3, 0.3), (0.0, 0.0, np.pi / 4)),
    ((-0.65, -0.3, 0.3), (0.0, 0.0, -3 * np.pi / 4)),
)
MAX_ARMS = len(MOUNTS)


def arm_prefix(k: int) -> str:
    """Name prefix of arm k (1-based): ``""`` for arm 1, ``"arm{k}_"`` otherwise."""
    return "" if k == 1 else f"arm{k}_"


def multi_arm_urdf(arms: int, params_path: str | Path | None = None) -> str:
    """URDF text of the paper's vehicle with ``arms`` (1 to 7) copies of its arm."""
    from uvms_wbc.model import build_uvms_urdf, load_parameters, model_dir

    if not 1 <= arms <= MAX_ARMS:
        raise ParameterError(f"arms must be 1 to {MAX_ARMS}, got {arms}")
    params = load_parameters(params_path or model_dir() / "uvms.toml")
    if params.vehicle is None or params.arm is None:
        raise ParameterError("the parameter file needs [vehicle] and [arm] sections")
    veh = params.vehicle
    robot: ET.Element | None = None
    for k in range(1, arms + 1):
        xyz, rpy = MOUNTS[k - 1]
        arm = replace(params.arm, mount_xyz=xyz, mount_rpy=rpy)
        text = build_uvms_urdf(f"uvms_{arms}_arms", veh.mass, tuple(veh.inertia), tuple(veh.size), arm)
        root = ET.fromstring(text)
        if robot is None:
            robot = root
            continue
        pre = arm_prefix(k)
        for el in root:
            if el.tag == "material":
                continue
            if el.tag == "link" and el.get("name") == "base_link":
                continue
            el.set("name", pre + el.get("name", ""))
            for tag in ("parent", "child"):
                sub = el.find(tag)
                if sub is not None and sub.get("link") != "base_link":
                    sub.set("link", pre + sub.get("link", ""))
            robot.append(el)
    assert robot is not None
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode")


def write_multi_arm_urdf(arms: int, path: str | Path) -> Path:
    """Write :func:`multi_arm_urdf` to ``path`` (for :func:`uvms_wbc.model.load_uvms`) and return it."""
    p = Path(path)
    p.write_text(multi_arm_urdf(arms))
    return p
