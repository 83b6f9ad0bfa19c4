"""Strict JSON for the files the package writes (``metrics.json``, ``table.json``, ``sweep.json``,
``cases.jsonl``, the benchmark report): no bare ``NaN`` or ``Infinity``, which JSON does not have and
``JSON.parse`` rejects.

A value that does not exist is written ``null``, and in an object its reason sits beside it under the same
key with :data:`NULL_SUFFIX` appended, e.g. ``"settling_time": null, "settling_time_null": "never happened
in the run"``. :func:`loads` reads such a file back with the NaN in place (the in-memory metrics use NaN for
"never", as the tables do).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

NULL_SUFFIX = "_null"
"""Appended to a key whose value is ``null`` to name the key that says why."""

NEVER = "never happened in the run"
"""The reason of a time that never came: a force that never settled, never rose to 90 %, never recovered."""

NO_SAMPLES = "not defined: no recorded samples in its window"
"""The reason of a statistic over an empty or too short window (or an infinite value)."""

TIME_KEYS = frozenset({"settling_time", "settling_time_smoothed", "settled_at", "rise_time", "recovery_time",
                       "recovery_time_smoothed", "contact_recovery_time", "contact_recovery_time_smoothed"})
"""Keys whose NaN means :data:`NEVER` (every other non-finite number is :data:`NO_SAMPLES`)."""


def null_reason(key: str | None) -> str:
    """Why the value under ``key`` is missing."""
    return NEVER if key in TIME_KEYS else NO_SAMPLES


def _plain(value: Any) -> Any:
    """numpy scalars and arrays as Python numbers and lists."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def strict(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (and its reason beside it in a dict)."""
    value = _plain(value)
    if isinstance(value, dict):
        out: dict = {}
        for key, item in value.items():
            item = _plain(item)
            if isinstance(item, float) and not math.isfinite(item):
                out[key] = None
                out[f"{key}{NULL_SUFFIX}"] = null_reason(key)
            else:
                out[key] = strict(item)
        return out
    if isinstance(value, list | tuple):
        return [strict(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps(obj: Any, **kwargs: Any) -> str:
    """``json.dumps`` of :func:`strict` ``(obj)``; refuses anything that is still not JSON."""
    return json.dumps(strict(obj), allow_nan=False, **kwargs)


def restore(value: Any) -> Any:
    """The inverse of :func:`strict` for what it wrote: a ``null`` with a reason beside it is NaN again (the
    reason dropped)."""
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            if key.endswith(NULL_SUFFIX) and value.get(key[: -len(NULL_SUFFIX)], 0) is None:
                continue
            if item is None and f"{key}{NULL_SUFFIX}" in value:
                out[key] = float("nan")
            else:
                out[key] = restore(item)
        return out
    if isinstance(value, list):
        return [restore(v) for v in value]
    return value


def loads(text: str) -> Any:
    """Read what :func:`dumps` wrote (or older files with bare NaN), NaN restored."""
    return restore(json.loads(text))
