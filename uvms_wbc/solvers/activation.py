"""Smooth activation profiles ``alpha = f(s)`` for continuous task transitions (paper Sec. 4).

Every profile maps the normalised transition time ``s = (t - t0) / T`` in [0, 1] monotonically
onto [0, 1] with ``f(0) = 0`` and ``f(1) = 1`` exactly; :func:`transition_alpha` clamps ``s``.

- ``linear``: ``f(s) = s``.
- ``cosine``: ``f(s) = (1 - cos(pi s)) / 2`` (zero slope at both ends).
- ``smoothstep``: ``f(s) = 3 s^2 - 2 s^3`` (zero slope at both ends).
- ``smootherstep``: ``f(s) = 6 s^5 - 15 s^4 + 10 s^3`` (zero slope and curvature at both ends).
- ``sigmoid``: a logistic ``1 / (1 + exp(-k (s - 1/2)))``, ``k = 12``, shifted and rescaled so the
  endpoints are exact.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from uvms_wbc.solvers.exceptions import ActivationError

Activation = Callable[[float], float]

_SIGMOID_GAIN = 12.0
_SIG_LO = 1.0 / (1.0 + math.exp(_SIGMOID_GAIN / 2.0))
_SIG_HI = 1.0 / (1.0 + math.exp(-_SIGMOID_GAIN / 2.0))


def linear(s: float) -> float:
    """``f(s) = s``."""
    return s


def cosine_ramp(s: float) -> float:
    """``f(s) = (1 - cos(pi s)) / 2``."""
    if s >= 1.0:
        return 1.0
    return 0.5 * (1.0 - math.cos(math.pi * s))


def smoothstep(s: float) -> float:
    """``f(s) = 3 s^2 - 2 s^3``."""
    return s * s * (3.0 - 2.0 * s)


def smootherstep(s: float) -> float:
    """``f(s) = 6 s^5 - 15 s^4 + 10 s^3``."""
    return s * s * s * (s * (6.0 * s - 15.0) + 10.0)


def sigmoid(s: float) -> float:
    """Logistic ramp rescaled to ``f(0) = 0``, ``f(1) = 1``."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    y = 1.0 / (1.0 + math.exp(-_SIGMOID_GAIN * (s - 0.5)))
    return (y - _SIG_LO) / (_SIG_HI - _SIG_LO)


ACTIVATIONS: dict[str, Activation] = {
    "linear": linear,
    "cosine": cosine_ramp,
    "smoothstep": smoothstep,
    "smootherstep": smootherstep,
    "sigmoid": sigmoid,
}


def get_activation(profile: str | Activation) -> Activation:
    """Return the profile named ``profile`` (see :data:`ACTIVATIONS`), or check a callable.

    A callable must map 0 to 0 and 1 to 1 (to 1e-12) and stay in [0, 1] on a grid of [0, 1];
    otherwise :class:`ActivationError` is raised.
    """
    if isinstance(profile, str):
        try:
            return ACTIVATIONS[profile]
        except KeyError:
            raise ActivationError(f"unknown activation {profile!r}; choose one of {sorted(ACTIVATIONS)}") from None
    if not callable(profile):
        raise ActivationError(f"activation must be a name or a callable, got {type(profile).__name__}")
    f0, f1 = float(profile(0.0)), float(profile(1.0))
    if abs(f0) > 1e-12 or abs(f1 - 1.0) > 1e-12:
        raise ActivationError(f"activation must map 0 -> 0 and 1 -> 1, got f(0)={f0}, f(1)={f1}")
    prev = 0.0
    for k in range(1, 65):
        v = float(profile(k / 64.0))
        if not (-1e-12 <= v <= 1.0 + 1e-12) or v < prev - 1e-12:
            raise ActivationError(f"activation must be monotone in [0, 1]; f({k / 64.0}) = {v}")
        prev = v
    return profile


def transition_alpha(t: float, t0: float, duration: float, profile: Activation) -> float:
    """``alpha(t) = f(clip((t - t0) / duration, 0, 1))``; a zero duration jumps to 1 at ``t0``."""
    if duration <= 0.0:
        return 1.0 if t >= t0 else 0.0
    s = (t - t0) / duration
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return min(1.0, max(0.0, float(profile(s))))
