"""The statistics every report of hmarl shares: the paper's measure, the 95 % interval of a mean, and relative
gains with their paired-bootstrap intervals.

Section 4 reports the mean reward over the last 1000 episodes (`WINDOW`) and the joint learner's relative
gains (+27 %, +8 %). A mean over seeds, episodes or participants gets a 95 % Student's-t interval (`ci95`); a
relative gain 100 (J - B) / |B| of two learners run with the same seeds gets a 95 % paired-bootstrap interval
(`paired_gain`: the seed fixes the user, so both learners met the same users), and a ratio of their means the
same (`paired_ratio`). The bootstrap draws its resamples from the fixed `bootstrap` stream (`hmarl.seeding`),
so an interval depends only on the two learners' numbers, not on what else was compared before it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from hmarl.seeding import fixed

WINDOW = 1000
"""Section 4: "Results from the last 1000 episodes"."""

T95 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
       2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
       2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042)  # fmt: skip
"""Two-sided 95 % critical values of Student's t for 1 to 30 degrees of freedom, as statistical tables print
them (three decimals); past 30, the normal 1.96 (`t95`)."""


def t95(freedom: int) -> float:
    """The two-sided 95 % critical value of Student's t with `freedom` degrees of freedom: the table's to 30,
    the normal distribution's past it (at most 4 % below the exact value at 31, 0.2 % past 500)."""
    if freedom < 1:
        raise ValueError(f"Student's t needs at least 1 degree of freedom, got {freedom}")
    return T95[freedom - 1] if freedom <= len(T95) else 1.96


def ci95(values: Sequence[float] | np.ndarray) -> float | None:
    """Half-width of the 95 % confidence interval of the mean (Student's t, `t95`); None for fewer than two
    values."""
    count = len(values)
    if count < 2:
        return None
    return t95(count - 1) * float(np.std(values, ddof=1)) / math.sqrt(count)


def ci95_columns(values_NT: np.ndarray) -> np.ndarray:
    """`ci95` of each column of `values_NT` (N >= 2 rows: a curve's points over seeds, say)."""
    count = values_NT.shape[0]
    half: np.ndarray = t95(count - 1) * values_NT.std(axis=0, ddof=1) / math.sqrt(count)
    return half


def gain(learner: float, baseline: float) -> float:
    """The relative gain of a mean reward over a baseline's in percent, as the paper's +27 % and +8 %."""
    return 100.0 * (learner - baseline) / abs(baseline)


def _resamples(count: int, samples: int) -> np.ndarray:
    """`samples` resamples of `count` paired seeds (their positions), drawn with replacement: the same for
    every comparison of `count` seeds."""
    return fixed("bootstrap").integers(count, size=(samples, count))


def paired_gain(joint: np.ndarray, baseline: np.ndarray, samples: int) -> dict[str, Any]:
    """The relative gain 100 (J - B) / |B| of the mean rewards, and its 95 % paired-bootstrap interval: seeds
    are resampled with replacement, the same seeds for both learners (`hmarl reproduce` and `hmarl study` give
    one interval for the same runs, and studies merge)."""
    value = gain(joint.mean(), baseline.mean())
    if len(joint) < 2:
        return {"value": float(value), "ci95": None, "interval": None}
    picks = _resamples(len(joint), samples)
    resampled = (
        100.0
        * (joint[picks].mean(axis=1) - baseline[picks].mean(axis=1))
        / np.abs(baseline[picks].mean(axis=1))
    )
    low, high = np.percentile(resampled, [2.5, 97.5])
    return {"value": float(value), "ci95": float((high - low) / 2), "interval": [float(low), float(high)]}


def paired_ratio(numerator: np.ndarray, denominator: np.ndarray, samples: int) -> dict[str, Any]:
    """The ratio of two learners' mean rewards (hand-coded / verbal-only beside the paper's implied 1.18) and
    its 95 % paired-bootstrap interval, on the resamples `paired_gain` draws."""
    value = float(numerator.mean() / denominator.mean())
    if len(numerator) < 2:
        return {"value": value, "interval": None}
    picks = _resamples(len(numerator), samples)
    resampled = numerator[picks].mean(axis=1) / denominator[picks].mean(axis=1)
    low, high = np.percentile(resampled, [2.5, 97.5])
    return {"value": value, "interval": [float(low), float(high)]}
