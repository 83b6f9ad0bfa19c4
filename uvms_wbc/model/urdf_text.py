"""Checks of a URDF's text made before Pinocchio parses it, where the URDF parser's own message would only
say that the whole file is not a valid URDF."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from uvms_wbc.exceptions import MissingJointLimitError, ModelFileError, RootJointError

_LIMITED = ("revolute", "prismatic")


def _parse(text: str, path: Path) -> ET.Element:
    try:
        return ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelFileError(f"{path}: not a valid URDF: {exc}") from exc


def check_joint_limits(text: str, path: Path) -> None:
    """Raise :class:`MissingJointLimitError` naming the first revolute/prismatic joint without ``<limit>``."""
    for joint in _parse(text, path).iter("joint"):
        if joint.get("type") in _LIMITED and joint.find("limit") is None:
            raise MissingJointLimitError(
                f"{path}: joint '{joint.get('name')}' ({joint.get('type')}) has no <limit>: URDF needs "
                "<limit lower=.. upper=.. effort=.. velocity=../> (or make it type=\"continuous\")")


def check_root(text: str, path: Path) -> None:
    """Raise :class:`RootJointError` when the URDF's root link is not the vehicle: a root joined to its child by a
    ``floating`` joint, or a ``world`` link (no mass, fixed to the hull). The toolkit adds the vehicle's
    free-flyer joint itself; such a root would give a 0 kg body and a singular model."""
    robot = _parse(text, path)
    joints = list(robot.iter("joint"))
    children = {j.find("child").get("link") for j in joints if j.find("child") is not None}
    roots = [link.get("name") for link in robot.iter("link") if link.get("name") not in children]
    hint = ("uvms_wbc adds the vehicle's free-flyer joint itself: remove that link and joint, so that the "
            "vehicle's link is the URDF's root")
    for joint in joints:
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            continue
        kind, name = joint.get("type"), parent.get("link")
        if kind == "floating":
            raise RootJointError(f"{path}: joint '{joint.get('name')}' is floating ('{name}' -> "
                                 f"'{child.get('link')}'): {hint}")
        if name in roots and name.lower() == "world":
            raise RootJointError(f"{path}: the root link '{name}' is joined to '{child.get('link')}' by a "
                                 f"{kind} joint '{joint.get('name')}': {hint}")
