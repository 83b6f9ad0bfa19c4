"""Interleaved (round-robin) timing of several methods on the same inputs, and robust statistics.

On a loaded 2-core machine a method timed alone for a minute and another timed the next minute see
different loads. Here every round runs each method once over the whole input sequence, the methods in a
fresh random order each round, so a burst of load hits them all alike. One *sample* is the mean time of
one call over one sweep of the inputs [s]; a method's figure is the median of its samples with the
inter-quartile range, and a ratio between two methods is the median of the per-round ratios (paired
samples), which cancels most of the load that the two shared.
"""

from __future__ import annotations

import gc
import random
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

Call = Callable[[Any], Any]
"""A method under test: one call on one input (the method keeps its own warm-start state)."""


@dataclass
class Stats:
    """Median and quartiles of a method's samples, per call [s]."""

    median: float
    q25: float
    q75: float
    samples: int

    @property
    def iqr(self) -> float:
        """Inter-quartile range [s]."""
        return self.q75 - self.q25

    def as_dict(self) -> dict[str, float | int]:
        """Microseconds, for the JSON report."""
        return {"median_us": self.median * 1e6, "q25_us": self.q25 * 1e6, "q75_us": self.q75 * 1e6,
                "iqr_us": self.iqr * 1e6, "samples": self.samples}


def stats(samples: Sequence[float]) -> Stats:
    """Median and quartiles of ``samples`` (NaN if empty)."""
    arr = np.asarray(samples, dtype=float)
    if arr.size == 0:
        return Stats(float("nan"), float("nan"), float("nan"), 0)
    q25, q50, q75 = np.percentile(arr, [25.0, 50.0, 75.0])
    return Stats(float(q50), float(q25), float(q75), int(arr.size))


@dataclass
class Timing:
    """Per-round samples of every method [s per call], and the failures seen (by method)."""

    samples: dict[str, list[float]] = field(default_factory=dict)
    failures: dict[str, str] = field(default_factory=dict)

    def stats(self, name: str) -> Stats:
        """:class:`Stats` of method ``name``."""
        return stats(self.samples.get(name, []))

    def ratio(self, slow: str, fast: str) -> Stats:
        """Per-round ratios ``slow / fast`` (paired samples): median and quartiles (no unit)."""
        a, b = self.samples.get(slow, []), self.samples.get(fast, [])
        k = min(len(a), len(b))
        return stats([a[i] / b[i] for i in range(k) if b[i] > 0.0])


def interleaved(methods: dict[str, Call], inputs: Sequence[Any], rounds: int, *, warmup: int = 1,
                seed: int = 0, budget_s: float | None = None) -> Timing:
    """Time every method over ``inputs``, ``rounds`` times, round-robin in a shuffled order per round.

    A method that raises is dropped from later rounds with its error recorded in ``failures`` (its
    samples so far are kept). ``warmup`` sweeps per method are run first and not recorded (warm starts,
    caches, lazy imports). Sweeps alternate in direction (forward, backward, ...), so each call's input
    is a neighbour of the one before, as in a control loop (no jump from the last input to the first,
    which a hot-started active-set solver can fail on). ``budget_s`` stops after the round in which the
    wall time passes it (at least three rounds are kept).
    """
    out = Timing({name: [] for name in methods})
    live = dict(methods)
    forward, backward = list(inputs), list(inputs)[::-1]
    for name, call in list(live.items()):
        try:
            for w in range(warmup):
                for x in forward if w % 2 == 0 else backward:
                    call(x)
        except Exception as exc:  # a peer's failure is a result, not a crash of the report
            out.failures[name] = f"{type(exc).__name__}: {exc}"
            live.pop(name)
    rng = random.Random(seed)
    t_start = time.perf_counter()
    n = max(1, len(inputs))
    for r in range(rounds):
        order = list(live)
        rng.shuffle(order)
        sweep = backward if (warmup + r) % 2 else forward
        for name in order:
            call = live[name]
            gc.collect()
            gc.disable()
            try:
                t0 = time.perf_counter()
                for x in sweep:
                    call(x)
                dt = time.perf_counter() - t0
            except Exception as exc:
                out.failures[name] = f"{type(exc).__name__}: {exc}"
                live.pop(name)
                continue
            finally:
                gc.enable()
            out.samples[name].append(dt / n)
        if budget_s is not None and r >= 2 and time.perf_counter() - t_start > budget_s:
            break
    return out


def fit_power_law(x: Sequence[float], y: Sequence[float]) -> dict[str, float]:
    """Least-squares fit of ``y = a x^b`` in log-log: the exponent b, the prefactor a and R^2."""
    lx = np.log(np.asarray(x, dtype=float))
    ly = np.log(np.asarray(y, dtype=float))
    ok = np.isfinite(lx) & np.isfinite(ly)
    lx, ly = lx[ok], ly[ok]
    if lx.size < 2:
        return {"exponent": float("nan"), "prefactor": float("nan"), "r2": float("nan")}
    b, loga = np.polyfit(lx, ly, 1)
    pred = loga + b * lx
    ss_res = float(((ly - pred) ** 2).sum())
    ss_tot = float(((ly - ly.mean()) ** 2).sum())
    return {"exponent": float(b), "prefactor": float(np.exp(loga)),
            "r2": 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0}


def fit_affine(x: Sequence[float], y: Sequence[float]) -> dict[str, float]:
    """Least-squares fit of ``y = c + s x``: the fixed cost c and the cost per unit s (units of y)."""
    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(xa) & np.isfinite(ya)
    if ok.sum() < 2:
        return {"intercept": float("nan"), "slope": float("nan")}
    s, c = np.polyfit(xa[ok], ya[ok], 1)
    return {"intercept": float(c), "slope": float(s)}
