"""uvms_wbc: whole-body strict-priority vision/force control of underwater vehicle-manipulator systems."""

from __future__ import annotations

__version__ = "0.1.0"
