"""Spring-damper contact with a plane (paper Sec. 2.2, law (9)).

The wall is the half-space beyond a plane through ``point_I`` with unit normal ``n_I``
pointing *into* the wall (all in I). For the tool tip at ``p`` [m] moving at ``v`` [m/s]
(both in I), the penetration and its rate are

    x = (p - point_I) . n_I   [m],      xdot = v . n_I   [m/s],

and the normal force magnitude [N] is

    f = 0                                  if x <= 0,
    f = max(0, b_e xdot + k_e x)           if x > 0,

i.e. the paper's ``f = b_e xdot + k_e (x - x_e)`` beyond the equilibrium position ``x_e``,
measured here from the plane. The clamp at 0 is our choice: a plane can push but not
pull, so a tool withdrawing fast (``b_e xdot < -k_e x``) feels no force rather than a
pull. The force on the robot pushes the tool back out of the wall: ``F_I = -f n_I``,
applied at the tool tip.

Paper values (:meth:`ContactPlane.paper_wall`): plane x = x_e = 1.14 m, ``n_I = +x_I``,
``k_e = 1000 N/m``, ``b_e = 300 N s/m``; Sec. 5.2 changes them at about 12 s to
``x_e = 1.12 m, k_e = 600 N/m`` (:meth:`ContactPlane.set_parameters`, effective from the
next call: the model keeps no state).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.exceptions import NonFiniteError, ParameterError
from uvms_wbc.validation import as_vector

#: Paper Sec. 5.1 wall (docs/equations.md §2).
PAPER_X_E = 1.14  # [m]
PAPER_STIFFNESS = 1000.0  # [N/m]
PAPER_DAMPING = 300.0  # [N s/m]


@dataclass(frozen=True)
class ContactChange:
    """A scheduled change of the contact (paper Sec. 5.2): at ``time`` [s], the new plane offset ``x_e`` [m]
    along its normal, ``stiffness`` [N/m] and ``damping`` [N s/m]."""

    time: float
    x_e: float
    stiffness: float
    damping: float

    def apply(self, contact: ContactPlane) -> None:
        """Apply the change to ``contact`` (effective at its next evaluation)."""
        contact.set_parameters(x_e=self.x_e, stiffness=self.stiffness, damping=self.damping)


class ContactPlane:
    """A compliant plane: law (9) with a no-pull clamp (module doc).

    Args:
        point_I: a point of the plane in I [m], shape (3,).
        normal_I: normal in I pointing into the wall (normalized here), shape (3,).
        stiffness: ``k_e`` [N/m], >= 0.
        damping: ``b_e`` [N s/m], >= 0.
    """

    def __init__(self, point_I: ArrayLike, normal_I: ArrayLike, stiffness: float, damping: float) -> None:
        self._point_I = as_vector(point_I, 3, "point_I").copy()
        self._normal_I = _unit(normal_I)
        self._stiffness = _non_negative(stiffness, "stiffness")
        self._damping = _non_negative(damping, "damping")

    @classmethod
    def paper_wall(cls) -> ContactPlane:
        """The paper's wall: plane x = 1.14 m, normal +x_I, k_e = 1000 N/m, b_e = 300 N s/m."""
        return cls((PAPER_X_E, 0.0, 0.0), (1.0, 0.0, 0.0), PAPER_STIFFNESS, PAPER_DAMPING)

    # ------------------------------------------------------------------ parameters
    @property
    def point_I(self) -> np.ndarray:
        """A point of the plane in I [m] (copy)."""
        return self._point_I.copy()

    @property
    def normal_I(self) -> np.ndarray:
        """Unit normal in I, into the wall (copy)."""
        return self._normal_I.copy()

    @property
    def x_e(self) -> float:
        """Plane offset along its normal [m]: ``n_I . point_I`` (the paper's x_e for the wall x = x_e)."""
        return float(self._normal_I @ self._point_I)

    @property
    def stiffness(self) -> float:
        """``k_e`` [N/m]."""
        return self._stiffness

    @property
    def damping(self) -> float:
        """``b_e`` [N s/m]."""
        return self._damping

    def set_parameters(
        self,
        *,
        x_e: float | None = None,
        point_I: ArrayLike | None = None,
        normal_I: ArrayLike | None = None,
        stiffness: float | None = None,
        damping: float | None = None,
    ) -> None:
        """Change the contact during a run; the next force evaluation uses the new values.

        ``x_e`` moves the plane along its (new, if given) normal so that ``n_I . point_I = x_e``;
        it cannot be combined with ``point_I``. Arguments left ``None`` keep their value. All
        arguments are checked before any is applied.
        """
        if x_e is not None and point_I is not None:
            raise ParameterError("give x_e or point_I, not both")
        normal = self._normal_I if normal_I is None else _unit(normal_I)
        point = self._point_I if point_I is None else as_vector(point_I, 3, "point_I").copy()
        if x_e is not None:
            x_e = _finite(x_e, "x_e")
            point = point + (x_e - float(normal @ point)) * normal
        k = self._stiffness if stiffness is None else _non_negative(stiffness, "stiffness")
        b = self._damping if damping is None else _non_negative(damping, "damping")
        self._normal_I, self._point_I, self._stiffness, self._damping = normal, point, k, b

    # ------------------------------------------------------------------ law (9)
    def penetration(self, p_tip_I: ArrayLike) -> float:
        """``x = (p - point_I) . n_I`` [m]: > 0 inside the wall."""
        return float((as_vector(p_tip_I, 3, "p_tip_I") - self._point_I) @ self._normal_I)

    def in_contact(self, p_tip_I: ArrayLike) -> bool:
        """True when the tip is inside the wall (``x > 0``)."""
        return self.penetration(p_tip_I) > 0.0

    def normal_force(self, p_tip_I: ArrayLike, v_tip_I: ArrayLike) -> float:
        """Normal force magnitude ``f`` [N], >= 0, for the tip at ``p_tip_I`` [m] moving at
        ``v_tip_I`` [m/s] (both in I)."""
        x = self.penetration(p_tip_I)
        if x <= 0.0:
            return 0.0
        xdot = float(as_vector(v_tip_I, 3, "v_tip_I") @ self._normal_I)
        return max(0.0, self._damping * xdot + self._stiffness * x)

    def force_on_robot(self, p_tip_I: ArrayLike, v_tip_I: ArrayLike) -> np.ndarray:
        """Contact force on the tool in I [N], (3,): ``-f n_I`` (out of the wall)."""
        return -self.normal_force(p_tip_I, v_tip_I) * self._normal_I

    def wrench_on_robot(self, p_tip_I: ArrayLike, v_tip_I: ArrayLike) -> np.ndarray:
        """Contact wrench on the robot (6,) = (force [N], moment [N m]) in I, about the tool tip:
        ``(-f n_I, 0)``."""
        w = np.zeros(6)
        w[:3] = self.force_on_robot(p_tip_I, v_tip_I)
        return w

    def wrench_on_robot_about(self, p_tip_I: ArrayLike, v_tip_I: ArrayLike, p_ref_I: ArrayLike) -> np.ndarray:
        """The same wrench referred to another point ``p_ref_I`` (e.g. E's origin) in I:
        ``(F, (p_tip - p_ref) x F)`` [N, N m], components in I (Pinocchio LOCAL_WORLD_ALIGNED
        at that point)."""
        p_tip = as_vector(p_tip_I, 3, "p_tip_I")
        p_ref = as_vector(p_ref_I, 3, "p_ref_I")
        F = self.force_on_robot(p_tip, v_tip_I)
        w = np.zeros(6)
        w[:3] = F
        r = p_tip - p_ref
        w[3:] = (r[1] * F[2] - r[2] * F[1], r[2] * F[0] - r[0] * F[2], r[0] * F[1] - r[1] * F[0])  # r x F
        return w

    def __repr__(self) -> str:
        return (
            f"ContactPlane(point_I={self._point_I.tolist()}, normal_I={self._normal_I.tolist()}, "
            f"stiffness={self._stiffness}, damping={self._damping})"
        )


def _unit(v: ArrayLike) -> np.ndarray:
    n = as_vector(v, 3, "normal_I")
    norm = float(np.linalg.norm(n))
    if norm < 1e-12:
        raise ParameterError("normal_I must be a non-zero vector")
    return n / norm


def _finite(value: float, name: str) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise NonFiniteError(f"{name} must be finite, got {value}")
    return v


def _non_negative(value: float, name: str) -> float:
    v = _finite(value, name)
    if v < 0.0:
        raise ParameterError(f"{name} must be >= 0, got {value}")
    return v
