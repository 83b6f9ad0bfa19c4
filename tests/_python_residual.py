"""A level's residual ``||w||``, ``w = J zeta - clip(J zeta, lower, upper)``, in numpy, as
:meth:`uvms_wbc.solvers.Level.residual_norm` computed it before the compiled kernel (cpp/level_residual.hpp)
took it over: the oracle of ``_core.level_residual_norm``, ``_sim.level_residuals`` and the cascade's."""

from __future__ import annotations

import numpy as np


def python_residual_norm(level, zeta) -> float:  # type: ignore[no-untyped-def]
    """``||w||_2`` of ``level`` (J (m, n), lower, upper (m,)) at ``zeta`` (n,), in the rows' units."""
    v = level.J @ np.asarray(zeta, dtype=float)
    return float(np.linalg.norm(v - np.clip(v, level.lower, level.upper)))
