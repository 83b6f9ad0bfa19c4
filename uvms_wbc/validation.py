"""The argument contract of the public entry points that reach the compiled core.

Arrays are real float64 of the stated shape: integer and lower-precision float arrays are converted, complex
ones, strings, ``None`` and objects that are not numbers are refused (:class:`DTypeError`); a wrong shape is a
:class:`ShapeError`; NaN or Inf (also a number too large for float64) a :class:`NonFiniteError`. Scalars are
real numbers within a stated range and counts are integers (``True`` is not a count): anything else is a
:class:`ParameterError`. Every message names the argument (as the caller passes it, e.g. ``"Plant.step: dt"``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.exceptions import DTypeError, NonFiniteError, ParameterError, ShapeError

_F64 = np.dtype(np.float64)
_CONVERTED_KINDS = frozenset("iuf")  # signed and unsigned integers, floats: converted to float64


def as_real_array(x: ArrayLike, name: str) -> np.ndarray:
    """``x`` as a float64 numpy array (no shape or finiteness check); refuses what is not real numbers."""
    if type(x) is np.ndarray and x.dtype is _F64:
        return x
    if x is None:
        raise DTypeError(f"{name} is None: an array of real numbers is needed")
    if isinstance(x, str | bytes):
        raise DTypeError(f"{name} is a string ({x[:40]!r}): an array of real numbers is needed")
    try:
        arr = np.asarray(x)
    except (TypeError, ValueError) as e:  # ragged nesting
        raise DTypeError(f"{name} is not an array of real numbers ({e})") from None
    kind = arr.dtype.kind
    if kind in _CONVERTED_KINDS:
        if arr.dtype.itemsize > 8 and kind == "f":  # long double: values past float64's range become Inf
            with np.errstate(over="ignore"):
                return arr.astype(float)
        return arr.astype(float, copy=False)
    if kind == "c":
        raise DTypeError(f"{name} is complex ({arr.dtype}): real numbers are needed (take .real if intended)")
    if kind == "O":
        if any(v is None or isinstance(v, complex | str | bytes) for v in arr.flat):
            raise DTypeError(f"{name} holds None, a string or a complex number: real numbers are needed")
        try:
            return arr.astype(float)
        except OverflowError:
            raise NonFiniteError(f"{name} holds an integer too large for a float64") from None
        except (TypeError, ValueError):
            pass
    raise DTypeError(f"{name} must hold real numbers, got an array of {arr.dtype}")


def as_vector(x: ArrayLike, size: int | None, name: str, *, allow_inf: bool = False) -> np.ndarray:
    """Return ``x`` as a 1-D float array of length ``size`` (any length if ``None``).

    Raises :class:`DTypeError` on what is not real numbers, :class:`ShapeError` on a wrong shape and
    :class:`NonFiniteError` on NaN (and on +-Inf unless ``allow_inf``).
    """
    arr = as_real_array(x, name)
    if arr.ndim != 1 or (size is not None and arr.shape[0] != size):
        want = f"({size},)" if size is not None else "a 1-D array"
        raise ShapeError(f"{name} must have shape {want}, got {arr.shape}")
    check_finite(arr, name, allow_inf=allow_inf)
    return arr


def as_matrix(x: ArrayLike, shape: tuple[int | None, int | None], name: str) -> np.ndarray:
    """Return ``x`` as a 2-D finite float array; ``None`` in ``shape`` accepts any size."""
    arr = as_real_array(x, name)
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


def as_scalar(
    x: object,
    name: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    allow_inf: bool = False,
) -> float:
    """``x`` as a float in ``[low, high]`` (``(low, high]`` when ``low_open``; a bound ``None`` is open).

    ``x`` must be a real number (a Python or numpy int or float, or a 0-d real array); ``True``/``False``,
    strings, ``None`` and complex numbers raise :class:`ParameterError`, NaN (and Inf unless ``allow_inf``)
    :class:`NonFiniteError`, a value out of range :class:`ParameterError`.
    """
    if type(x) is float:  # the common case, without the conversions below
        value = x
    else:
        if (
            isinstance(x, bool | np.bool_)
            or not isinstance(x, int | float | np.integer | np.floating | np.ndarray)
            or (isinstance(x, np.ndarray) and (x.ndim != 0 or x.dtype.kind not in _CONVERTED_KINDS))
        ):
            raise ParameterError(f"{name} must be a real number, got {type(x).__name__} {short_repr(x)}")
        try:
            value = float(x)
        except OverflowError:
            raise NonFiniteError(f"{name} = {short_repr(x)} is too large for a float64") from None
    if not math.isfinite(value) and (math.isnan(value) or not allow_inf):
        raise NonFiniteError(f"{name} must be finite, got {value}")
    if (low is not None and (value < low or (low_open and value == low))) or (high is not None and value > high):
        lo = "(-inf" if low is None else f"{'(' if low_open else '['}{low:g}"
        hi = "inf)" if high is None else f"{high:g}]"
        raise ParameterError(f"{name} must be in {lo}, {hi}, got {value:g}")
    return value


def as_count(x: object, name: str, *, low: int = 0, high: int | None = None) -> int:
    """``x`` as an int in ``[low, high]``: a Python or numpy integer (not ``True``/``False``, not a float,
    even an integral one), else :class:`ParameterError` naming ``name``."""
    if isinstance(x, bool | np.bool_) or not isinstance(x, int | np.integer):
        raise ParameterError(f"{name} must be an integer, got {type(x).__name__} {short_repr(x)}")
    value = int(x)
    if value < low or (high is not None and value > high):
        span = f"[{low}, {high}]" if high is not None else f">= {low}"
        raise ParameterError(f"{name} must be an integer {span}, got {short_repr(value)}")
    return value


def as_sequence(x: object, name: str) -> Sequence:
    """``x`` if it is a sequence (a list, a tuple; also a string, whose entries the caller then names), another
    iterable (a generator) read once into a list; what is not iterable raises :class:`ParameterError`."""
    if type(x) is list or type(x) is tuple or isinstance(x, Sequence):
        return x
    if not hasattr(x, "__iter__"):
        raise ParameterError(f"{name} must be a sequence, got {type(x).__name__} {short_repr(x)}")
    return list(x)  # type: ignore[call-overload]


def short_repr(x: object) -> str:
    """``repr(x)``, cut to 40 characters (a huge integer or a long string stays readable)."""
    text = repr(x)
    return text if len(text) <= 40 else text[:37] + "..."
