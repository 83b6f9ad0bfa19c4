"""Force sensor model: true force plus Gaussian white noise at a given SNR, optional low-pass.

Noise level. The true contact force starts at zero, so the SNR is referred to a fixed
reference level ``f_ref`` [N] (default 10 N, the paper's desired force f*), not to the
signal itself: with SNR in dB defined on power, ``SNR = 10 log10(f_ref^2 / sigma^2)``, so::

    sigma = |f_ref| / 10^(snr_db / 20)   [N],

i.e. 3.16 N at 10 dB and f_ref = 10 N (docs/equations.md §5). ``snr_db = inf`` gives no noise.

Each sample is ``y_k = f_k + sigma w_k`` with ``w_k`` independent standard normal draws from
a seeded ``numpy.random.Generator`` (PCG64): the same seed gives the same samples, and
:meth:`ForceSensor.reset` replays them from the start.

Optional filter (the paper names none; off by default): a first-order low-pass of cutoff
``f_c`` [Hz] discretised exactly for a constant input over the step ``dt`` [s],
``z_k = z_{k-1} + alpha (y_k - z_{k-1})``, ``alpha = 1 - exp(-2 pi f_c dt)``, started at the
first sample (``z_0 = y_0``). For white noise it divides the variance by ``(2 - alpha)/alpha``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.exceptions import NonFiniteError, ParameterError, ShapeError

#: how many numbers the noise generator is asked for at a time (a second of samples at 4 kHz; 32 kB)
DRAW_BLOCK = 4096
_NO_DRAWS = np.zeros(0)


class ForceSensor:
    """Noisy (and optionally filtered) force measurement.

    Args:
        snr_db: signal-to-noise ratio [dB] w.r.t. ``reference_force`` (``inf``: no noise).
        reference_force: ``f_ref`` [N], the signal level the SNR refers to (default f* = 10 N).
        seed: seed of the noise generator (``None``: fresh OS entropy, not reproducible).
        cutoff_hz: low-pass cutoff [Hz], ``None`` for no filter.
        dt: sample period [s]; required when ``cutoff_hz`` is given.
    """

    def __init__(
        self,
        snr_db: float = 10.0,
        reference_force: float = 10.0,
        seed: int | None = None,
        cutoff_hz: float | None = None,
        dt: float | None = None,
    ) -> None:
        snr = float(snr_db)
        if math.isnan(snr) or snr == -math.inf:
            raise ParameterError(f"snr_db must be a number or +inf, got {snr_db}")
        f_ref = float(reference_force)
        if not math.isfinite(f_ref):
            raise NonFiniteError(f"reference_force must be finite, got {reference_force}")
        self._snr_db = snr
        self._reference_force = f_ref
        self._sigma = 0.0 if snr == math.inf else abs(f_ref) / 10.0 ** (snr / 20.0)
        self._seed = seed
        self._alpha: float | None = None
        if cutoff_hz is not None:
            fc = float(cutoff_hz)
            if not (math.isfinite(fc) and fc > 0.0):
                raise ParameterError(f"cutoff_hz must be > 0 (or None for no filter), got {cutoff_hz}")
            if dt is None:
                raise ParameterError("dt is required when cutoff_hz is given")
            step = float(dt)
            if not (math.isfinite(step) and step > 0.0):
                raise ParameterError(f"dt must be > 0, got {dt}")
            self._alpha = 1.0 - math.exp(-2.0 * math.pi * fc * step)
        elif dt is not None and not (math.isfinite(float(dt)) and float(dt) > 0.0):
            raise ParameterError(f"dt must be > 0, got {dt}")
        self._cutoff_hz = None if cutoff_hz is None else float(cutoff_hz)
        self._dt = None if dt is None else float(dt)
        self._rng = np.random.default_rng(seed)
        self._draws, self._next = _NO_DRAWS, 0       # the stream's numbers drawn ahead, and the first unused
        self._raw: float | np.ndarray = float("nan")
        self._state: np.ndarray | None = None

    @property
    def noise_std(self) -> float:
        """``sigma`` [N] of the white noise added before the filter."""
        return self._sigma

    @property
    def snr_db(self) -> float:
        """SNR [dB] w.r.t. the reference force."""
        return self._snr_db

    @property
    def reference_force(self) -> float:
        """``f_ref`` [N]."""
        return self._reference_force

    @property
    def cutoff_hz(self) -> float | None:
        """Low-pass cutoff [Hz], or ``None``."""
        return self._cutoff_hz

    @property
    def alpha(self) -> float | None:
        """Filter gain per sample, ``1 - exp(-2 pi f_c dt)``, or ``None`` without filter."""
        return self._alpha

    @property
    def raw(self) -> float | np.ndarray:
        """The last sample as the sensor reads it, noise included, before the low-pass [N] (NaN before the first)."""
        return self._raw

    def measure(self, true_force: float | ArrayLike) -> float | np.ndarray:
        """One sample of the measured force [N] for the true force [N] (a scalar, or an array of
        channels, e.g. a 6-D wrench, each with independent noise). Returns the same shape."""
        f = np.asarray(true_force, dtype=float)
        if not np.all(np.isfinite(f)):
            raise NonFiniteError("true_force holds NaN or Inf")
        y = f + self._sigma * self.standard_normals(f.size).reshape(f.shape) if self._sigma > 0.0 else f.copy()
        self._raw = float(y) if y.ndim == 0 else y.copy()
        if self._alpha is not None:
            if self._state is None:
                self._state = np.array(y, dtype=float)
            elif self._state.shape != y.shape:
                raise ShapeError(
                    f"true_force shape {y.shape} differs from earlier samples {self._state.shape}"
                )
            else:
                self._state = self._state + self._alpha * (y - self._state)
            y = self._state.copy()
        return float(y) if y.ndim == 0 else y

    def standard_normals(self, count: int) -> np.ndarray:
        """The next ``count`` draws of the noise generator, as :meth:`measure` would take them one per scalar
        sample (none, and the generator untouched, when the sensor has no noise): for a caller that applies
        ``y = f + sigma w`` itself (the compiled inner loop); read-only. The generator is called for
        :data:`DRAW_BLOCK` numbers at a time, which are the numbers of as many scalar draws."""
        if self._sigma == 0.0:
            return np.zeros(0)
        count = int(count)
        first, draws = self._next, self._draws
        if first + count > draws.size:       # drawn ahead in blocks: one generator call per DRAW_BLOCK numbers
            draws = np.concatenate([draws[first:], self._rng.standard_normal(max(DRAW_BLOCK, count))])
            draws.setflags(write=False)
            self._draws, first = draws, 0
        self._next = first + count
        return draws[first:first + count]

    def reset(self) -> None:
        """Forget the filter state and restart the noise sequence from the seed."""
        self._rng = np.random.default_rng(self._seed)
        self._draws, self._next = _NO_DRAWS, 0
        self._state = None
        self._raw = float("nan")

    def __repr__(self) -> str:
        return (
            f"ForceSensor(snr_db={self._snr_db}, reference_force={self._reference_force}, seed={self._seed}, "
            f"cutoff_hz={self._cutoff_hz}, dt={self._dt})"
        )
