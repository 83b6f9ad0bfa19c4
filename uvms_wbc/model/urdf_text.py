"""Checks of a URDF's text made before Pinocchio parses it, where the URDF parser's own message would only
say that the whole file is not a valid URDF."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from uvms_wbc.exceptions import MissingJointLimitError, ModelFileError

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
