"""The statistics every report of hmarl shares: the paper's measure, the 95 % interval of a mean, relative
gains with their paired-bootstrap intervals, and the paired comparison a study reports (`compare`).

Section 4 reports the mean reward over the last 1000 episodes (`WINDOW`) and the joint learner's relative
gains (+27 %, +8 %). A mean over seeds, episodes or participants gets a 95 % Student's-t interval (`ci95`); a
relative gain 100 (J - B) / |B| of two learners run with the same seeds gets a 95 % paired-bootstrap interval
(`paired_gain`: the seed fixes the user, so both learners met the same users), and a ratio of their means the
same (`paired_ratio`). The bootstrap draws its resamples from the fixed `bootstrap` stream (`hmarl.seeding`),
so an interval depends only on the two learners' numbers, not on what else was compared before it.

`compare` says what a reader needs to judge a paired comparison of seeds: the difference in reward with its
t interval, the relative gain with its percentile-bootstrap interval and its delta-method t interval side by
side (flagged where they disagree on the sign), paired d_z, the paired t-test's and Wilcoxon's p-values, the
seeds won, and the two one-sided tests (TOST) of equivalence within ±`MARGIN` %. `holm` adjusts a family's
p-values for multiplicity. The tests and the t quantiles are SciPy's; the bootstrap and Holm's step-down are
written here, and tests/test_stats.py holds them to SciPy and statsmodels.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from hmarl.seeding import fixed

WINDOW = 1000
"""Section 4: "Results from the last 1000 episodes"."""

RESAMPLES = 10_000
"""Resamples of every paired bootstrap a study draws."""

MARGIN = 8.0
"""The equivalence margin of a relative gain, in percent: the paper's +8 %, the smaller gain it reports. A
tie is claimed only where the gain's 90 % interval lies inside ±8 % (`compare`'s `tost`)."""

ALPHA = 0.05
"""The level of every test: a Holm-adjusted p below it is a difference; TOST at it is a 90 % interval."""

METHODS = {
    "difference": "mean of the per-seed differences, 95 % Student's t interval (paired)",
    "bootstrap": f"percentile bootstrap of the relative gain of the means, {RESAMPLES} resamples of the "
    "seeds (pairs kept) from the fixed stream `bootstrap`, SeedSequence(0)",
    "t": "delta-method Student's t interval of the relative gain of the means (ratio of paired means)",
    "d_z": "mean of the per-seed differences over their standard deviation (ddof 1)",
    "p_t": "two-sided paired t-test (scipy.stats.ttest_rel)",
    "p_wilcoxon": "two-sided Wilcoxon signed-rank test of the per-seed differences (scipy.stats.wilcoxon)",
    "p_holm": "Holm's step-down adjustment of p_t within the comparison's family",
    "tost": f"two one-sided tests at {ALPHA}: the 90 % percentile-bootstrap interval of the relative gain "
    f"inside ±{MARGIN:g} %",
}
"""What each figure of a comparison is and how it was computed, as study.json and study.md's footer say."""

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
    low, high = _percentiles(resampled_gains(joint, baseline, samples), ALPHA)
    return {"value": float(value), "ci95": (high - low) / 2, "interval": [low, high]}


def resampled_gains(joint: np.ndarray, baseline: np.ndarray, samples: int = RESAMPLES) -> np.ndarray:
    """The relative gain of the means on each of the bootstrap's resamples of the seeds: the same resamples
    for every comparison of as many seeds, so that comparisons of the same seeds are resampled together."""
    picks = _resamples(len(joint), samples)
    means = baseline[picks].mean(axis=1)
    resampled: np.ndarray = 100.0 * (joint[picks].mean(axis=1) - means) / np.abs(means)
    return resampled


def _percentiles(resampled: np.ndarray, alpha: float) -> list[float]:
    """The percentile interval of resampled values leaving `alpha` / 2 out on each side (`ALPHA`: 95 %)."""
    tail = 50 * alpha  # 2.5 exactly for 0.05, as 100 (1 - 0.95) / 2 is not
    return [float(v) for v in np.percentile(resampled, [tail, 100 - tail])]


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


def compare(learner: np.ndarray, baseline: np.ndarray, resamples: int = RESAMPLES) -> dict[str, Any]:
    """A paired comparison of two learners run with the same seeds (`METHODS` says what each key is): the keys
    of `paired_gain` (`value`, `ci95`, `interval`: the relative gain and its bootstrap interval), and
    `difference` with its `difference_interval`, `t_interval`, `disagree` (one interval excludes 0 and the
    other does not, or they lie on either side of it), `d_z`, `p_t`, `p_wilcoxon`, `wins` (seeds where the
    learner did better), `seeds` and `tost`. With fewer than two seeds only the gain and the difference."""
    from scipy import stats

    differences = learner - baseline
    count = len(differences)
    paired = paired_difference(learner, baseline)
    found: dict[str, Any] = {
        "value": gain(learner.mean(), baseline.mean()),
        "ci95": None,
        "interval": None,
        "difference": paired["difference"],
        "seeds": count,
        "wins": int((differences > 0).sum()),
    }
    if count < 2:
        return found
    resampled = resampled_gains(learner, baseline, resamples)
    low, high = _percentiles(resampled, ALPHA)
    equivalence = _percentiles(resampled, 2 * ALPHA)
    t_interval = _delta_interval(learner, baseline, float(stats.t.ppf(1 - ALPHA / 2, count - 1)))
    found.update(
        ci95=(high - low) / 2,
        interval=[low, high],
        difference_interval=paired["difference_interval"],
        t_interval=t_interval,
        disagree=_side([low, high]) != _side(t_interval),
        d_z=paired["d_z"],
        p_t=paired["p_t"],
        p_wilcoxon=float(stats.wilcoxon(differences).pvalue) if differences.any() else None,
        tost={
            "margin": MARGIN,
            "interval90": equivalence,
            "equivalent": bool(equivalence[0] > -MARGIN and equivalence[1] < MARGIN),
            "p": _tost_p(resampled, MARGIN),
        },
    )
    return found


def paired_difference(after: np.ndarray, before: np.ndarray) -> dict[str, Any]:
    """A paired difference in reward (or in reward differences) over seeds, with no ratio: its mean,
    `difference_interval` (Student t, 95 %), `d_z`, the paired t-test's `p_t` and `seeds` (one seed: the mean
    alone). A factorial's main effect per seed is one (`hmarl.experiments.study_report`)."""
    from scipy import stats

    differences = after - before
    count = len(differences)
    found: dict[str, Any] = {"difference": float(differences.mean()), "seeds": count}
    if count < 2:
        return found
    spread = float(differences.std(ddof=1))
    half = float(stats.t.ppf(1 - ALPHA / 2, count - 1)) * spread / math.sqrt(count)
    found.update(
        difference_interval=[found["difference"] - half, found["difference"] + half],
        d_z=found["difference"] / spread if spread > 0 else None,
        p_t=float(stats.ttest_rel(after, before).pvalue) if spread > 0 else None,
    )
    return found


def _delta_interval(learner: np.ndarray, baseline: np.ndarray, quantile: float) -> list[float]:
    """The relative gain's t interval by the delta method: the ratio of the two means' standard error from the
    paired covariance, times the t quantile."""
    count = len(learner)
    means = np.array([learner.mean(), baseline.mean()])
    covariance = np.cov(np.vstack([learner, baseline])) / count
    ratio = means[0] / means[1]
    slope = np.array([1.0 / means[1], -means[0] / means[1] ** 2])
    error = math.sqrt(max(float(slope @ covariance @ slope), 0.0))
    sign = math.copysign(100.0, means[1])
    return sorted([sign * (ratio - 1 - quantile * error), sign * (ratio - 1 + quantile * error)])


def _side(interval: Sequence[float]) -> int:
    """-1, 0 or 1: an interval wholly below zero, across it, or wholly above it."""
    return -1 if interval[1] < 0 else 1 if interval[0] > 0 else 0


def tost_p(learner: np.ndarray, baseline: np.ndarray, margin: float, resamples: int = RESAMPLES) -> float:
    """The p-value of the two one-sided tests of equivalence within ±`margin` % on the percentile bootstrap
    (`compare`'s resamples): the larger of the shares of resampled gains at or below -margin and at or above
    +margin (below `ALPHA` exactly where the 90 % interval lies inside the margin, up to interpolation)."""
    return _tost_p(resampled_gains(learner, baseline, resamples), margin)


def _tost_p(resampled: np.ndarray, margin: float) -> float:
    return float(max((resampled <= -margin).mean(), (resampled >= margin).mean()))


def one_sided(learner: np.ndarray, baseline: np.ndarray, direction: str, *, test: str = "paired_t") -> float:
    """The one-sided p-value of the learner's mean above (`greater`) or below (`less`) the baseline's, paired
    by seed: SciPy's paired t-test, or Wilcoxon's signed-rank test (`test="wilcoxon"`)."""
    from scipy import stats

    if test == "wilcoxon":
        return float(stats.wilcoxon(learner, baseline, alternative=direction).pvalue)
    return float(stats.ttest_rel(learner, baseline, alternative=direction).pvalue)


def bonferroni(p_values: Sequence[float]) -> list[float]:
    """Bonferroni's adjustment of a family's p-values: each times their number, at most 1."""
    return [min(1.0, len(p_values) * p) for p in p_values]


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjustment of a family's p-values, in their order: the i-th smallest times
    (m - i + 1), never below the one before it, at most 1."""
    order = sorted(range(len(p_values)), key=lambda i: p_values[i])
    adjusted = [0.0] * len(p_values)
    running = 0.0
    for rank, index in enumerate(order):
        running = max(running, min(1.0, (len(p_values) - rank) * p_values[index]))
        adjusted[index] = running
    return adjusted


# A user study's effect sizes, reliability and power (hmarl.serve.results, docs/user-study.md)


def cohens_dz(first: np.ndarray, second: np.ndarray) -> float:
    """Cohen's d_z of paired numbers: the mean difference over the differences' standard deviation (ddof 1);
    nan with fewer than two pairs or no spread."""
    differences = np.asarray(first, dtype=float) - np.asarray(second, dtype=float)
    if len(differences) < 2:
        return math.nan
    spread = float(differences.std(ddof=1))
    return float(differences.mean()) / spread if spread > 0 else math.nan


def rank_biserial(first: np.ndarray, second: np.ndarray) -> float:
    """The matched-pairs rank-biserial correlation (Kerby 2014): the share of the signed-rank sum on the
    first's side minus the share on the second's, ties (zero differences) dropped as Wilcoxon drops them; from
    -1 to 1, nan where every pair ties."""
    from scipy import stats

    differences = np.asarray(first, dtype=float) - np.asarray(second, dtype=float)
    differences = differences[differences != 0]
    if len(differences) == 0:
        return math.nan
    ranks = stats.rankdata(np.abs(differences))
    total = float(ranks.sum())
    return float(ranks[differences > 0].sum() - ranks[differences < 0].sum()) / total


def cronbach_alpha(items_NK: np.ndarray) -> float:
    """Cronbach's alpha of K items answered by N people (rows): K/(K-1) (1 - sum of the items' variances over
    the variance of their sum); nan with fewer than two people or two items, or no spread in the sums."""
    items = np.asarray(items_NK, dtype=float)
    people, k = items.shape
    if people < 2 or k < 2:
        return math.nan
    total = float(items.sum(axis=1).var(ddof=1))
    if total == 0:
        return math.nan
    return float(k / (k - 1) * (1 - float(items.var(axis=0, ddof=1).sum()) / total))


def paired_power(d: float, n: int, alpha: float) -> float:
    """The power of a one-sided paired t-test at level `alpha` with `n` pairs against a true d_z of `d`:
    P(T > t_{1-alpha, n-1}) where T is noncentral t with n - 1 degrees of freedom and noncentrality
    d sqrt(n)."""
    from scipy import stats

    if n < 2:
        return math.nan
    critical = stats.t.ppf(1 - alpha, n - 1)
    return float(stats.nct.sf(critical, n - 1, d * math.sqrt(n)))


def paired_n(d: float, power: float, alpha: float) -> int:
    """The fewest pairs for which `paired_power(d, n, alpha)` reaches `power`."""
    n = 2
    while paired_power(d, n, alpha) < power:
        n += 1
        if n > 100_000:
            raise ValueError(f"no n up to 100000 reaches power {power} at d {d}")
    return n
