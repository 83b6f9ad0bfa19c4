"""Small-array fast paths for the per-step code: the same floating-point operations as numpy's general
functions (so the same bits), without their dispatch overhead, which dominates for the few entries of a task's
error or a level's rows."""

from __future__ import annotations

import math

import numpy as np


def norm(x: np.ndarray) -> float:
    """``float(np.linalg.norm(x))`` of a vector: ``sqrt(x . x)``, which is what numpy computes for a contiguous
    1-D float64 array (anything else goes to numpy itself)."""
    if type(x) is np.ndarray and x.ndim == 1 and x.dtype == np.float64 and x.flags.c_contiguous:
        return math.sqrt(x.dot(x))
    return float(np.linalg.norm(x))
