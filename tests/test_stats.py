"""hmarl.stats, the one statistics module: its 95 % interval held to SciPy's Student's t, and its bootstrap to
the fixed stream every published interval was drawn from."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from hmarl.stats import T95, ci95, ci95_columns, gain, paired_gain, paired_ratio, t95


@pytest.mark.parametrize("freedom", range(1, 31))
def test_the_critical_values_are_students_t_to_three_decimals(freedom: int) -> None:
    assert t95(freedom) == pytest.approx(stats.t.ppf(0.975, freedom), abs=5e-4)
    assert t95(freedom) == T95[freedom - 1]


@pytest.mark.parametrize("freedom", [31, 40, 120, 499, 999, 10_000])
def test_past_thirty_degrees_of_freedom_the_value_is_the_normal_one(freedom: int) -> None:
    """The normal quantile, and what that costs: the exact t is at most 4 % above it."""
    exact = stats.t.ppf(0.975, freedom)
    assert t95(freedom) == pytest.approx(stats.norm.ppf(0.975), abs=5e-4)
    assert 0.0 < exact - t95(freedom) <= 0.04 * exact


@pytest.mark.parametrize("count", [2, 3, 10, 30, 31, 1000])
def test_the_interval_is_scipys_t_interval(count: int) -> None:
    values = np.random.default_rng(count).normal(3.0, 2.0, size=count)
    low, high = stats.t.interval(0.95, count - 1, loc=values.mean(), scale=stats.sem(values))
    half = ci95(values)
    assert half is not None
    assert half == pytest.approx((high - low) / 2, rel=0.04 if count > 31 else 2e-4)
    assert half == t95(count - 1) * values.std(ddof=1) / math.sqrt(count)
    assert ci95(values[:1]) is None and ci95([]) is None
    assert t95(count - 1) * values.std(ddof=1) / math.sqrt(count) == ci95_columns(values[:, None])[0]


def test_no_interval_without_a_degree_of_freedom() -> None:
    with pytest.raises(ValueError, match="at least 1 degree"):
        t95(0)


def _bootstrap_as_published(joint: np.ndarray, baseline: np.ndarray, samples: int) -> list[float]:
    """The paired bootstrap as every published interval was drawn: resamples from `default_rng(0)`."""
    picks = np.random.default_rng(0).integers(len(joint), size=(samples, len(joint)))
    resampled = (
        100.0
        * (joint[picks].mean(axis=1) - baseline[picks].mean(axis=1))
        / np.abs(baseline[picks].mean(axis=1))
    )
    return [float(v) for v in np.percentile(resampled, [2.5, 97.5])]


@pytest.mark.parametrize("seeds", [2, 10, 30])
def test_the_bootstrap_draws_the_published_resamples(seeds: int) -> None:
    rng = np.random.default_rng(seeds)
    joint, baseline = rng.normal(22.0, 3.0, size=seeds), rng.normal(29.0, 3.0, size=seeds)
    found = paired_gain(joint, baseline, 10_000)
    assert found["value"] == gain(joint.mean(), baseline.mean())
    assert found["interval"] == _bootstrap_as_published(joint, baseline, 10_000)
    assert paired_gain(joint, baseline, 10_000) == found, "every comparison draws the same resamples"
    ratio = paired_ratio(baseline, joint, 10_000)
    assert ratio["value"] == pytest.approx(baseline.mean() / joint.mean())
    low, high = ratio["interval"]
    assert low < ratio["value"] < high


def test_one_seed_has_a_gain_and_no_interval() -> None:
    found = paired_gain(np.array([2.0]), np.array([1.0]), 100)
    assert found == {"value": 100.0, "ci95": None, "interval": None}
    assert paired_ratio(np.array([2.0]), np.array([1.0]), 100) == {"value": 2.0, "interval": None}
