"""The qualitative claims of the paper's Sec. 5, each as a measurable statement: :data:`CLAIMS`.

A :class:`Claim` names the scenario and runs it reads (the runs of one sweep over seeds), the paper's words,
the statement in ours, the per-seed sample it is judged on (a function of the runs' quantities,
:mod:`uvms_wbc.claims.quantities`), how that sample is summarised (median, mean or fraction with a 95 %
interval: :mod:`uvms_wbc.claims.stats`), the comparison and its threshold, and why that threshold. Its verdict
is ``holds``, ``fails`` or ``undecided`` (the interval straddles the threshold).

The thresholds are ours. Where the paper's words are ordinal ("more quickly", "larger", "slow") the threshold is
the tie (a ratio of 1); where they ask for a clear difference ("obviously", "noticeable", "a notable
distinction") or for closeness ("similar", "relatively close"), the margin is named and argued in ``why``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from uvms_wbc.claims.stats import ratio, relative_difference

Runs = Mapping[str, Mapping[int, Mapping[str, float]]]
"""A claim's input: run label (controller or gain case) -> seed -> that run's quantities (finished runs only)."""
Samples = dict[str, list[float]]
"""A claim's sample: group -> one value per seed (group ``""`` for a paired value; a label where each run
is judged on its own, e.g. "both controllers ...")."""

TIMES = ("settling_time", "settling_time_smoothed", "rise_time", "settled_at", "recovery_time",
         "recovery_time_smoothed")
"""Quantities that are times of an event that may never come (NaN): taken as infinitely late in a ratio."""


def _value(run: Mapping[str, float], name: str) -> float:
    """One quantity of a run; a time that never came is +inf, any other missing value NaN."""
    v = run.get(name)
    v = float("nan") if v is None else float(v)
    return float("inf") if math.isnan(v) and name in TIMES else v


def _common(runs: Runs, *labels: str) -> list[int]:
    """The seeds every one of ``labels`` finished."""
    seeds = [set(runs.get(label, {})) for label in labels]
    return sorted(set.intersection(*seeds)) if seeds else []


def paired_ratio(name: str, numerator: str, denominator: str) -> Callable[[Runs], Samples]:
    """Per seed, ``name`` of the ``numerator`` run over that of the ``denominator`` run (same seed)."""

    def sample(runs: Runs) -> Samples:
        return {"": [ratio(_value(runs[numerator][s], name), _value(runs[denominator][s], name))
                     for s in _common(runs, numerator, denominator)]}

    sample.__doc__ = f"{name}: {numerator} / {denominator}, per seed"
    return sample


def paired_difference(name: str, a: str, b: str) -> Callable[[Runs], Samples]:
    """Per seed, ``name`` of run ``a`` minus that of run ``b`` (in the quantity's unit)."""

    def sample(runs: Runs) -> Samples:
        return {"": [_value(runs[a][s], name) - _value(runs[b][s], name) for s in _common(runs, a, b)]}

    sample.__doc__ = f"{name}: {a} - {b}, per seed"
    return sample


def paired_relative(name: str, a: str, b: str) -> Callable[[Runs], Samples]:
    """Per seed, the relative difference of ``name`` between runs ``a`` and ``b``: ``(a - b) / mean(a, b)``."""

    def sample(runs: Runs) -> Samples:
        return {"": [relative_difference(_value(runs[a][s], name), _value(runs[b][s], name))
                     for s in _common(runs, a, b)]}

    sample.__doc__ = f"{name}: ({a} - {b}) / mean, per seed"
    return sample


def paired_geometric_ratio(names: tuple[str, ...], numerator: str, denominator: str) -> Callable[[Runs], Samples]:
    """Per seed, the geometric mean of the ratios of several quantities (e.g. the vehicle's linear and angular
    fluctuations, which have different units: their ratios do not)."""

    def sample(runs: Runs) -> Samples:
        out = []
        for s in _common(runs, numerator, denominator):
            rs = [ratio(_value(runs[numerator][s], n), _value(runs[denominator][s], n)) for n in names]
            out.append(math.prod(rs) ** (1.0 / len(rs)) if all(math.isfinite(r) and r > 0 for r in rs)
                       else float("nan"))
        return {"": out}

    sample.__doc__ = f"geometric mean of {', '.join(names)}: {numerator} / {denominator}, per seed"
    return sample


def ratio_to_best(name: str, label: str, others: tuple[str, ...]) -> Callable[[Runs], Samples]:
    """Per seed, ``name`` of run ``label`` over the smallest of the ``others``' (< 1: ``label`` is the best)."""

    def sample(runs: Runs) -> Samples:
        return {"": [ratio(_value(runs[label][s], name), min(_value(runs[o][s], name) for o in others))
                     for s in _common(runs, label, *others)]}

    sample.__doc__ = f"{name}: {label} / min({', '.join(others)}), per seed"
    return sample


def each(name: str, labels: tuple[str, ...]) -> Callable[[Runs], Samples]:
    """``name`` of every run, per label (each label is judged on its own)."""

    def sample(runs: Runs) -> Samples:
        return {label: [_value(r, name) for _, r in sorted(runs.get(label, {}).items())] for label in labels}

    sample.__doc__ = f"{name} of each run of {', '.join(labels)}"
    return sample


def each_happened(name: str, labels: tuple[str, ...]) -> Callable[[Runs], Samples]:
    """1 where the time ``name`` came in the run (finite), 0 where it never did, per label."""

    def sample(runs: Runs) -> Samples:
        return {label: [1.0 if math.isfinite(_value(r, name)) else 0.0 for _, r in sorted(runs.get(label, {}).items())]
                for label in labels}

    sample.__doc__ = f"whether {name} came, in each run of {', '.join(labels)}"
    return sample


@dataclass(frozen=True)
class Extra:
    """A number reported beside a claim's own, without a verdict: what else the runs say about it."""

    label: str
    samples: Callable[[Runs], Samples]
    summary: str = "median"
    unit: str = ""


@dataclass(frozen=True)
class Claim:
    """One claim of the paper's Sec. 5 as a measurable statement (see the module doc)."""

    name: str
    section: str
    scenario: str
    labels: tuple[str, ...]
    words: str
    statement: str
    samples: Callable[[Runs], Samples]
    summary: str
    test: str
    threshold: float
    why: str
    unit: str = ""
    also: tuple[Extra, ...] = field(default_factory=tuple)


CWBC_OWBC = ("cwbc", "owbc")
CWBC_HWBC = ("cwbc", "hwbc")
GAINS = ("case1", "case2", "case3")

TIE = "ordinal words: the tie (a ratio of 1) is the threshold, and the interval must lie on one side of it"
CLOSE_10 = ("'similar' / 'little difference': the paired difference is within 10 % of the two runs' mean, a "
            "tenth of the quantity itself")
CLOSE_25 = ("'relatively close': the paper calls its own RMSE difference (1.60 vs 1.96 N, 20 %) and ST "
            "difference (5.9 vs 6 s, 2 %; 11 % if HWBC's ST is read as 6.6 s) relatively close and its 4.5x "
            "overshoot difference notable; 25 % keeps the first two inside and the third far outside")
FLUCT = ("vehicle fluctuation = geometric mean of the per-seed ratios of the linear [m/s] and angular [rad/s] "
         "fluctuations (RMS deviation of the vehicle's velocities from their centred 1 s mean, over the run)")


def _vehicle_also(a: str, b: str) -> tuple[Extra, ...]:
    return (Extra(f"linear fluctuation, {a} / {b}", paired_ratio("vehicle_linear_fluctuation", a, b)),
            Extra(f"angular fluctuation, {a} / {b}", paired_ratio("vehicle_angular_fluctuation", a, b)),
            Extra(f"the same from the insertion of L_f on, {a} / {b}",
                  paired_geometric_ratio(("vehicle_linear_fluctuation_in_contact",
                                          "vehicle_angular_fluctuation_in_contact"), a, b)))


def _joint_also(a: str, b: str) -> tuple[Extra, ...]:
    return (Extra(f"the same from the insertion of L_f on, {a} / {b}",
                  paired_ratio("joint_fluctuation_in_contact", a, b)),)


def _section_motion(section: str, scenario: str) -> list[Claim]:
    """The claims Secs. 5.1 and 5.2 share: similar features, vehicle vs joint fluctuations."""
    return [
        Claim(f"{section}-moments-similar", section, scenario, CWBC_OWBC,
              "the tangential image moments exhibit similar performance for the two controllers"
              if section == "5.1" else "little difference in the tangential moments",
              "the RMS over the run of the tangential feature error ||(x_n, y_n) - (x_n*, y_n*)|| differs by less "
              "than 10 % between CWBC and OWBC: (CWBC - OWBC) / mean, median over the seeds",
              paired_relative("tangential_rms", "cwbc", "owbc"), "median", "within", 0.10, CLOSE_10),
        Claim(f"{section}-quaternion-similar", section, scenario, CWBC_OWBC,
              "the end-effector quaternions exhibit similar performance for the two controllers"
              if section == "5.1" else "little difference in the quaternions",
              "the RMS over the run of the end-effector's attitude error (angle between eta and eta*) differs by "
              "less than 10 % between CWBC and OWBC: (CWBC - OWBC) / mean, median over the seeds",
              paired_relative("quaternion_rms", "cwbc", "owbc"), "median", "within", 0.10, CLOSE_10),
        Claim(f"{section}-vehicle-fluctuates-more", section, scenario, CWBC_OWBC,
              "CWBC exhibits greater fluctuations in the velocities of the main vehicle",
              "the vehicle's velocity fluctuation is larger with CWBC than with OWBC: ratio CWBC / OWBC > 1, "
              "median over the seeds",
              paired_geometric_ratio(("vehicle_linear_fluctuation", "vehicle_angular_fluctuation"), "cwbc", "owbc"),
              "median", ">", 1.0, f"{TIE}; {FLUCT}", also=_vehicle_also("cwbc", "owbc")),
        Claim(f"{section}-joints-fluctuate-less", section, scenario, CWBC_OWBC,
              "whereas OWBC shows larger fluctuations in joint motions",
              "the joint rates' fluctuation (RMS deviation from their centred 1 s mean, over the run) is smaller "
              "with CWBC than with OWBC: ratio CWBC / OWBC < 1, median over the seeds",
              paired_ratio("joint_fluctuation", "cwbc", "owbc"), "median", "<", 1.0, TIE,
              also=_joint_also("cwbc", "owbc")),
    ]


CLAIMS: tuple[Claim, ...] = (
    # ------------------------------------------------------------------ 5.1 fixed contact, OWBC vs CWBC
    Claim("5.1-both-reach", "5.1", "fixed-contact", CWBC_OWBC,
          "both controllers drive the end-effector to the contact point",
          "for each controller, the tangential feature error over the last 2 s of the run (RMS) is below 1 cm: "
          "mean over the seeds",
          each("tangential_final", CWBC_OWBC), "mean", "<", 0.01,
          "1 cm is a tenth of the 10 cm target and about a push button's size", unit="m"),
    Claim("5.1-both-hold-force", "5.1", "fixed-contact", CWBC_OWBC,
          "and keep a stable contact force",
          "for each controller, the mean force over the last 2 s is within 0.5 N of f* = 10 N: "
          "|mean f - f*|, mean over the seeds",
          each("final_force_error", CWBC_OWBC), "mean", "<", 0.5,
          "0.5 N is the 5 % band of the settling time (docs/equations.md, Metrics)", unit="N",
          also=(Extra("force ripple after 5 s, CWBC", each("force_ripple", ("cwbc",)), "mean", "N"),
                Extra("force ripple after 5 s, OWBC", each("force_ripple", ("owbc",)), "mean", "N"))),
    *_section_motion("5.1", "fixed-contact")[:2],
    Claim("5.1-force-quicker", "5.1", "fixed-contact", CWBC_OWBC,
          "after L_f enters, the contact force of CWBC converges to the reference value more quickly ... than OWBC",
          "CWBC's settling time from the insertion of L_f (5 % band, strict) is shorter than OWBC's: ratio "
          "CWBC / OWBC < 1, median over the seeds (a force that never settles counts as infinitely slow)",
          paired_ratio("settling_time", "cwbc", "owbc"), "median", "<", 1.0, TIE,
          also=(Extra("settled at (run time), CWBC - OWBC", paired_difference("settled_at", "cwbc", "owbc"),
                      unit="s"),
                Extra("ST on the 1 s mean, CWBC / OWBC", paired_ratio("settling_time_smoothed", "cwbc", "owbc")),
                Extra("rise to 90 %, CWBC / OWBC", paired_ratio("rise_time", "cwbc", "owbc")))),
    Claim("5.1-force-stabler", "5.1", "fixed-contact", CWBC_OWBC,
          "... and more stably than OWBC",
          "CWBC's overshoot of the force over f* after the insertion is smaller than OWBC's: ratio CWBC / OWBC "
          "< 1, median over the seeds",
          paired_ratio("overshoot", "cwbc", "owbc"), "median", "<", 1.0, TIE,
          also=(Extra("transition fluctuation, CWBC / OWBC", paired_ratio("transition_fluctuation", "cwbc", "owbc")),
                Extra("steady ripple, CWBC / OWBC", paired_ratio("force_ripple", "cwbc", "owbc")),
                Extra("steady fluctuation about its own mean, CWBC / OWBC",
                      paired_ratio("force_fluctuation", "cwbc", "owbc")))),
    *_section_motion("5.1", "fixed-contact")[2:],
    # ------------------------------------------------------------------ 5.2 moving contact, OWBC vs CWBC
    *_section_motion("5.2", "moving-contact")[:2],
    Claim("5.2-force-fluctuates-less", "5.2", "moving-contact", CWBC_OWBC,
          "CWBC's contact force is obviously better ... with fewer fluctuations",
          "CWBC's steady force ripple (RMS of f - f* from 5 s after the insertion to the contact change and from "
          "5 s after it to the end) is at least 10 % below OWBC's: ratio CWBC / OWBC < 0.9, median over the seeds",
          paired_ratio("force_ripple", "cwbc", "owbc"), "median", "<", 0.9,
          "'obviously': a difference one sees on the paper's plots, taken as 10 % at least", also=(
              Extra("steady fluctuation about its own mean (no offset), CWBC / OWBC",
                    paired_ratio("force_fluctuation", "cwbc", "owbc")),
              Extra("RMSE from the insertion to the contact change, CWBC / OWBC", paired_ratio("rmse", "cwbc", "owbc")),
              Extra("overshoot, CWBC / OWBC", paired_ratio("overshoot", "cwbc", "owbc")),
              Extra("transition fluctuation, CWBC / OWBC",
                    paired_ratio("transition_fluctuation", "cwbc", "owbc")))),
    Claim("5.2-both-recover", "5.2", "moving-contact", CWBC_OWBC,
          "at about 12 s the contact changes; the forces jump, then gradually stabilize to the expected value "
          "(both controllers)",
          "for each controller, the share of runs whose force (1 s mean) is back within 5 % of f* after the "
          "contact change and stays there to the end is at least 90 % (Clopper-Pearson interval)",
          each_happened("recovery_time_smoothed", CWBC_OWBC), "fraction", ">=", 0.9,
          "'stabilize' is asked of every run; 90 % leaves room for a rare run whose noise-driven ripple "
          "wanders out of the band near the end", also=(
              Extra("peak force after the change, CWBC", each("contact_peak_force", ("cwbc",)), "mean", "N"),
              Extra("peak force after the change, OWBC", each("contact_peak_force", ("owbc",)), "mean", "N"),
              Extra("back within 5 % (1 s mean) after, CWBC", each("recovery_time_smoothed", ("cwbc",)), "mean", "s"),
              Extra("back within 5 % (1 s mean) after, OWBC", each("recovery_time_smoothed", ("owbc",)), "mean", "s"),
              Extra("|mean f - f*| over the last 2 s, CWBC", each("final_force_error", ("cwbc",)), "mean", "N"),
              Extra("|mean f - f*| over the last 2 s, OWBC", each("final_force_error", ("owbc",)), "mean", "N"))),
    *_section_motion("5.2", "moving-contact")[2:],
    # ------------------------------------------------------------------ 5.3 gain study, CWBC
    Claim("5.3-low-gain-slow", "5.3", "gain-study", GAINS,
          "lambda_f / 5: slow tracking performance ...",
          "with lambda_f / 5 the force takes longer to rise to 90 % of f* than with lambda_f: ratio case 2 / "
          "case 1 > 1, median over the seeds",
          paired_ratio("rise_time", "case2", "case1"), "median", ">", 1.0, TIE,
          also=(Extra("ST on the 1 s mean, case 2 / case 1",
                      paired_ratio("settling_time_smoothed", "case2", "case1")),)),
    Claim("5.3-low-gain-drifts", "5.3", "gain-study", GAINS,
          "... accompanied by gradual fluctuations",
          "with lambda_f / 5 the slow part of the steady force ripple (RMS of the 1 s mean of f about f*, from 5 s "
          "after the insertion) is larger than with lambda_f: ratio case 2 / case 1 > 1, median over the seeds",
          paired_ratio("force_ripple_slow", "case2", "case1"), "median", ">", 1.0, TIE,
          also=(Extra("steady ripple, case 2 / case 1", paired_ratio("force_ripple", "case2", "case1")),)),
    Claim("5.3-high-gain-fast", "5.3", "gain-study", GAINS,
          "5 lambda_f: fast tracking ...",
          "with 5 lambda_f the force rises to 90 % of f* sooner than with lambda_f: ratio case 3 / case 1 < 1, "
          "median over the seeds",
          paired_ratio("rise_time", "case3", "case1"), "median", "<", 1.0, TIE),
    Claim("5.3-high-gain-oscillates", "5.3", "gain-study", GAINS,
          "... at the cost of noticeable oscillations",
          "with 5 lambda_f the fast part of the steady force ripple (RMS of f minus its centred 1 s mean, from "
          "5 s after the insertion) is at least 1.5x that with lambda_f: ratio case 3 / case 1 > 1.5",
          paired_ratio("force_ripple_fast", "case3", "case1"), "median", ">", 1.5,
          "'noticeable': half as much again as the balanced gain's ripple, a difference one sees on a plot",
          also=(Extra("overshoot, case 3 / case 1", paired_ratio("overshoot", "case3", "case1")),
                Extra("steady ripple, case 3 / case 1", paired_ratio("force_ripple", "case3", "case1")))),
    Claim("5.3-gain-balanced", "5.3", "gain-study", GAINS,
          "lambda_f: a balanced performance",
          "with lambda_f the force RMSE from the insertion (which counts both slowness and oscillation) is the "
          "lowest of the three gains: RMSE case 1 / min(case 2, case 3) < 1, median over the seeds",
          ratio_to_best("rmse", "case1", ("case2", "case3")), "median", "<", 1.0, TIE,
          also=(Extra("RMSE case 1 / case 3", paired_ratio("rmse", "case1", "case3")),
                Extra("RMSE case 1 / case 2", paired_ratio("rmse", "case1", "case2")))),
    # ------------------------------------------------------------------ 5.4 transition, CWBC vs HWBC
    Claim("5.4-hwbc-fluctuates-more", "5.4", "transition", CWBC_HWBC,
          "during the transition, HWBC's force shows larger fluctuations",
          "HWBC's transition fluctuation (RMS of f - f* from its rise to 90 % of f* to 5 s after the insertion) "
          "is larger than CWBC's: ratio HWBC / CWBC > 1, median over the seeds",
          paired_ratio("transition_fluctuation", "hwbc", "cwbc"), "median", ">", 1.0, TIE,
          also=(Extra("overshoot in the first 5 s, HWBC / CWBC",
                      paired_ratio("transition_overshoot", "hwbc", "cwbc")),)),
    Claim("5.4-cwbc-smoother", "5.4", "transition", CWBC_HWBC,
          "CWBC approaches the desired value more smoothly",
          "CWBC's peak rate of change of the force in the 5 s after the insertion is smaller than HWBC's: ratio "
          "CWBC / HWBC < 1, median over the seeds",
          paired_ratio("transition_peak_rate", "cwbc", "hwbc"), "median", "<", 1.0, TIE),
    Claim("5.4-rmse-close", "5.4", "transition", CWBC_HWBC,
          "the RMSE ... relatively close (Table 3: 1.6 vs 1.96 N)",
          "the force RMSE from the insertion differs by less than 25 % between HWBC and CWBC: (HWBC - CWBC) / "
          "mean, median over the seeds",
          paired_relative("rmse", "hwbc", "cwbc"), "median", "within", 0.25, CLOSE_25),
    Claim("5.4-st-close", "5.4", "transition", CWBC_HWBC,
          "... and the ST are relatively close (Table 3: 5.9 vs 6 s)",
          "the strict settling time from the insertion differs by less than 25 % between HWBC and CWBC: (HWBC - "
          "CWBC) / mean, median over the seeds",
          paired_relative("settling_time", "hwbc", "cwbc"), "median", "within", 0.25, CLOSE_25,
          also=(Extra("ST, HWBC - CWBC", paired_difference("settling_time", "hwbc", "cwbc"), unit="s"),
                Extra("ST on the 1 s mean, (HWBC - CWBC) / mean",
                      paired_relative("settling_time_smoothed", "hwbc", "cwbc")))),
    Claim("5.4-os-far-lower", "5.4", "transition", CWBC_HWBC,
          "a notable distinction between the two controllers in the OS (Table 3: 1.8 vs 8.1 N)",
          "HWBC's overshoot is at least 3x CWBC's: ratio HWBC / CWBC > 3, median over the seeds",
          paired_ratio("overshoot", "hwbc", "cwbc"), "median", ">", 3.0,
          "'notable': the paper's own ratio is 4.5x; 3x is this reproduction's target (README, Results)"),
    Claim("5.4-table3-rmse-lower", "5.4", "transition", CWBC_HWBC,
          "Table 3: CWBC's RMSE 1.6 N, HWBC's 1.96 N",
          "CWBC's force RMSE from the insertion is lower than HWBC's: ratio CWBC / HWBC < 1, median over the seeds",
          paired_ratio("rmse", "cwbc", "hwbc"), "median", "<", 1.0, TIE),
)
"""Every claim, in the paper's order."""

BY_NAME: dict[str, Claim] = {c.name: c for c in CLAIMS}
SCENARIOS: dict[str, tuple[str, ...]] = {c.scenario: c.labels for c in CLAIMS}
"""The sweeps the claims read: scenario -> the runs it makes (its compare list, or its gain cases)."""
