"""Argument checks used at every public entry point: shapes and finiteness.

Each helper returns a float64 numpy array or raises a named exception from
:mod:`uvms_wbc.exceptions` that says which argument was wrong and how.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.exceptions import NonFiniteError, ShapeError


def as_vector(x: ArrayLike, size: int | None, name: str, *, allow_inf: bool = False) -> np.ndarray:
    """Return ``x`` as a 1-D float array of length ``size`` (any length if ``None``).

    Raises :class:`ShapeError` on a wrong shape and :class:`NonFiniteError` on NaN
    (and on +-Inf unless ``allow_inf``).
    """
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        want = f"({size},)" if size is not None else "a 1-D array"
        raise ShapeError(f"{name} must have shape {want}, got {arr.shape}")
    check_finite(arr, name, allow_inf=allow_inf)
    return arr


def as_matrix(x: ArrayLike, shape: tuple[int | None, int | None], name: str) -> np.ndarray:
    """Return ``x`` as a 2-D finite float array; ``None`` in ``shape`` accepts any size."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 2 or any(s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)):
        want = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(f"{name} must have shape {want}, got {arr.shape}")
    check_finite(arr, name)
    return arr


def check_finite(arr: np.ndarray, name: str, *, allow_inf: bool = False) -> None:
    """Raise :class:`NonFiniteError` if ``arr`` holds NaN (or Inf, unless ``allow_inf``)."""
    if np.isfinite(arr).all():
        return
    bad = np.isnan(arr) if allow_inf else ~np.isfinite(arr)
    if np.any(bad):
        idx = np.argwhere(bad)[0].tolist()
        kind = "NaN" if np.isnan(arr[tuple(idx)]) else "Inf"
        raise NonFiniteError(f"{name} holds {kind} at index {tuple(idx) if len(idx) > 1 else idx[0]}")
