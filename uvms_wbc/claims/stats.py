"""The statistics of a claim over the seeds, and its verdict.

- a *paired* per-seed value (a ratio, a relative difference: one number per seed that both runs finished) is
  summarised by its median with a bootstrap percentile 95 % interval (9999 resamples of the seeds, fixed random
  state, as :mod:`uvms_wbc.sim.sweep_stats`; written here so that an infinite ratio, a force that never settled,
  takes part: its median and quantiles are order statistics and need no arithmetic on it);
- a per-run level (an error at the end of the run) by its mean with Student's t interval;
- a fraction of runs (how many recovered) by the share with its Clopper-Pearson (exact binomial) interval.

A verdict compares the *interval* with the threshold: ``holds`` if all of it is on the claim's side,
``fails`` if all of it is on the other side, ``undecided`` if it straddles the threshold.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats

from uvms_wbc.sim.sweep_stats import BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, CONFIDENCE, t_interval

HOLDS, FAILS, UNDECIDED, NO_DATA = "holds", "fails", "undecided", "no data"
TESTS = ("<", ">", "within", ">=")


def ratio(a: float, b: float) -> float:
    """``a / b`` for non-negative quantities, an infinite one (never settled) included: ``inf / x = inf``,
    ``x / inf = 0``, ``0 / 0 = 1`` (equal), ``x / 0 = inf``; NaN if either is NaN or both are infinite."""
    if math.isnan(a) or math.isnan(b) or (math.isinf(a) and math.isinf(b)):
        return float("nan")
    if b == 0.0:
        return 1.0 if a == 0.0 else float("inf")
    return a / b


def relative_difference(a: float, b: float) -> float:
    """``(a - b) / ((a + b) / 2)`` for non-negative quantities, in [-2, 2]: +-2 when one of them is infinite,
    0 when both are 0; NaN if either is NaN or both are infinite."""
    if math.isnan(a) or math.isnan(b) or (math.isinf(a) and math.isinf(b)):
        return float("nan")
    if math.isinf(a) or math.isinf(b):
        return 2.0 if math.isinf(a) else -2.0
    mean = (a + b) / 2.0
    return 0.0 if mean == 0.0 else (a - b) / mean


def median_ci(values: Sequence[float], confidence: float = CONFIDENCE) -> tuple[float, list[float] | None]:
    """The median of ``values`` (NaN dropped, +-inf kept) and its bootstrap percentile interval (None for fewer
    than two values)."""
    x = np.sort(np.asarray([v for v in values if not math.isnan(v)], float))
    if x.size == 0:
        return float("nan"), None
    med = float(np.quantile(x, 0.5, method="inverted_cdf")) if np.isinf(x).any() else float(np.median(x))
    if x.size < 2:
        return med, None
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    idx = rng.integers(0, x.size, size=(BOOTSTRAP_RESAMPLES, x.size))
    samples = np.sort(x[idx], axis=1)
    n = x.size
    if np.isinf(x).any():           # the lower median: no inf - inf
        meds = samples[:, (n - 1) // 2]
    else:
        meds = 0.5 * (samples[:, (n - 1) // 2] + samples[:, n // 2])
    alpha = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(meds, [alpha, 1.0 - alpha], method="inverted_cdf")
    return med, [float(lo), float(hi)]


def mean_ci(values: Sequence[float], confidence: float = CONFIDENCE) -> tuple[float, list[float] | None]:
    """The mean of the finite ``values`` and Student's t interval for it (None for fewer than two)."""
    x = np.asarray([v for v in values if math.isfinite(v)], float)
    if x.size == 0:
        return float("nan"), None
    return float(x.mean()), t_interval(x, confidence)


def fraction_ci(values: Sequence[float], confidence: float = CONFIDENCE) -> tuple[float, list[float] | None]:
    """The share of true (non-zero) ``values`` (NaN dropped) and its Clopper-Pearson interval."""
    x = np.asarray([v for v in values if not math.isnan(v)], float)
    n = int(x.size)
    if n == 0:
        return float("nan"), None
    k = int(np.count_nonzero(x))
    alpha = 1.0 - confidence
    lo = 0.0 if k == 0 else float(stats.beta.ppf(alpha / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1 - alpha / 2, k + 1, n - k))
    return k / n, [lo, hi]


SUMMARIES = {"median": median_ci, "mean": mean_ci, "fraction": fraction_ci}


def verdict(interval: list[float] | None, test: str, threshold: float) -> str:
    """``holds``, ``fails`` or ``undecided`` for the claim ``value <test> threshold`` judged on its interval
    (``within``: ``-threshold < value < threshold``); ``no data`` without an interval."""
    if interval is None or any(math.isnan(v) for v in interval):
        return NO_DATA
    lo, hi = interval
    if test == "<":
        return HOLDS if hi < threshold else FAILS if lo >= threshold else UNDECIDED
    if test == ">":
        return HOLDS if lo > threshold else FAILS if hi <= threshold else UNDECIDED
    if test == ">=":
        return HOLDS if lo >= threshold else FAILS if hi < threshold else UNDECIDED
    if test == "within":
        if -threshold < lo and hi < threshold:
            return HOLDS
        return FAILS if lo >= threshold or hi <= -threshold else UNDECIDED
    raise ValueError(f"unknown test {test!r} (expected one of {', '.join(TESTS)})")


def point_verdict(value: float, test: str, threshold: float) -> str:
    """The verdict of a single value (one seed, one cell of a map): the value as an interval of zero width."""
    if value is None or math.isnan(value):
        return NO_DATA
    return verdict([value, value], test, threshold)
