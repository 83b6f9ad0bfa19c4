"""The paper's end-effector disturbance (Sec. 5): ``f_d(t) = [0, A sin(w t), A cos(w t), 0, 0, 0]`` in I."""

from __future__ import annotations

import numpy as np


def paper_disturbance(t: float, amplitude: float = 10.0, frequency: float = 0.6) -> np.ndarray:
    """(6,) wrench on E in I [N, N m]: force ``A sin(w t)`` along y and ``A cos(w t)`` along z, no moment."""
    return np.array([0.0, amplitude * np.sin(frequency * t), amplitude * np.cos(frequency * t), 0.0, 0.0, 0.0])
