"""hmarl.stats, the one statistics module: its 95 % interval held to SciPy's Student's t, its bootstrap to the
fixed stream every published interval was drawn from, and a study's paired comparison to SciPy's tests and
bootstrap and to statsmodels' Holm."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import stats

from hmarl.paths import ROOT
from hmarl.stats import (
    MARGIN,
    RESAMPLES,
    T95,
    ci95,
    ci95_columns,
    compare,
    gain,
    holm,
    paired_difference,
    paired_gain,
    paired_ratio,
    t95,
)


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


def _pair(seeds: int, shift: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Two learners' per-seed means, paired by seed (a shared user effect), the first `shift` above."""
    rng = np.random.default_rng(seed)
    users = rng.normal(20.0, 4.0, size=seeds)
    return users + shift + rng.normal(0.0, 1.5, size=seeds), users + rng.normal(0.0, 1.5, size=seeds)


@pytest.mark.parametrize(("seeds", "shift"), [(5, 0.0), (10, 2.0), (30, 1.0), (30, -3.0)])
def test_a_comparison_is_scipys_paired_tests_and_intervals(seeds: int, shift: float) -> None:
    learner, baseline = _pair(seeds, shift, seed=seeds)
    found = compare(learner, baseline)
    differences = learner - baseline
    assert found["value"] == paired_gain(learner, baseline, RESAMPLES)["value"]
    assert found["interval"] == paired_gain(learner, baseline, RESAMPLES)["interval"]
    assert found["difference"] == pytest.approx(differences.mean())
    low, high = stats.t.interval(0.95, seeds - 1, loc=differences.mean(), scale=stats.sem(differences))
    assert found["difference_interval"] == pytest.approx([low, high])
    assert found["p_t"] == pytest.approx(stats.ttest_1samp(differences, 0.0).pvalue)
    assert found["p_wilcoxon"] == pytest.approx(stats.wilcoxon(learner, baseline).pvalue)
    assert found["d_z"] == pytest.approx(differences.mean() / differences.std(ddof=1))
    assert found["wins"] == int((differences > 0).sum()) and found["seeds"] == seeds
    json.dumps(found, allow_nan=False)  # study.json holds it as it is


def test_the_bootstrap_interval_is_scipys_percentile_bootstrap_within_its_resampling() -> None:
    """SciPy draws other resamples: the two percentile intervals agree within a tenth of their width."""
    learner, baseline = _pair(30, 1.0)
    found = compare(learner, baseline)
    theirs = stats.bootstrap(
        (learner, baseline),
        lambda j, b: gain(j.mean(), b.mean()),
        paired=True,
        vectorized=False,
        n_resamples=10_000,
        method="percentile",
        rng=np.random.default_rng(1),
    ).confidence_interval
    width = found["interval"][1] - found["interval"][0]
    assert found["interval"] == pytest.approx([theirs.low, theirs.high], abs=0.1 * width)


def test_the_t_interval_of_a_gain_is_the_delta_method_on_the_ratio_of_means() -> None:
    learner, baseline = _pair(10, 2.0)
    ratio = learner.mean() / baseline.mean()
    variance = (
        learner.var(ddof=1) + ratio**2 * baseline.var(ddof=1) - 2 * ratio * np.cov(learner, baseline)[0, 1]
    ) / (len(learner) * baseline.mean() ** 2)
    half = 100 * stats.t.ppf(0.975, len(learner) - 1) * math.sqrt(variance)
    found = compare(learner, baseline)
    assert found["t_interval"] == pytest.approx([100 * (ratio - 1) - half, 100 * (ratio - 1) + half])
    flipped = compare(-learner, -baseline)  # a negative baseline: the gain is over |B|
    assert flipped["value"] == pytest.approx(-found["value"])
    assert flipped["t_interval"] == pytest.approx([-found["t_interval"][1], -found["t_interval"][0]])


def test_the_two_intervals_are_flagged_where_they_disagree_on_the_sign() -> None:
    """The `aware` reading's table over hand-coded gestures (the published per-seed means): the bootstrap's
    interval excludes 0 and the t interval does not."""
    published = json.loads((ROOT / "docs" / "study" / "study.json").read_text())
    learners = published["readings"]["aware"]["learners"]
    found = compare(
        np.array(learners["tabular_joint"]["seeds"]), np.array(learners["tabular_handcoded"]["seeds"])
    )
    assert found["interval"][0] > 0 > found["t_interval"][0] and found["disagree"]
    assert round(found["t_interval"][0], 1) == -4.2 and round(found["t_interval"][1], 1) == 45.2
    assert found["wins"] == 7 and round(found["p_wilcoxon"], 2) == 0.13
    learner, baseline = _pair(30, 3.0)
    assert not compare(learner, baseline)["disagree"]


def test_equivalence_is_the_90_percent_interval_inside_the_margin() -> None:
    learner, baseline = _pair(30, 0.0, seed=3)
    tost = compare(learner, baseline)["tost"]
    picks = np.random.default_rng(0).integers(30, size=(RESAMPLES, 30))
    means = baseline[picks].mean(axis=1)
    resampled = 100 * (learner[picks].mean(axis=1) - means) / np.abs(means)
    assert tost["interval90"] == [float(v) for v in np.percentile(resampled, [5, 95])]
    assert tost["margin"] == MARGIN == 8.0 and tost["equivalent"]
    assert not compare(*_pair(30, 3.0, seed=3))["tost"]["equivalent"]  # a gain of about 15 %
    spread = compare(np.array([10.0, 30.0, 20.0]), np.array([20.0, 20.0, 20.0]))  # no gain, and no tie shown
    assert spread["value"] == 0.0 and not spread["tost"]["equivalent"]


def test_a_comparison_of_one_seed_has_its_differences_and_no_test() -> None:
    found = compare(np.array([2.0]), np.array([1.0]))
    assert found == {"value": 100.0, "ci95": None, "interval": None, "difference": 1.0, "seeds": 1, "wins": 1}
    same = compare(np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, 3.0]))
    assert same["p_t"] is None and same["p_wilcoxon"] is None and same["d_z"] is None


@pytest.mark.parametrize("seed", range(5))
def test_holm_is_statsmodels_holm(seed: int) -> None:
    from statsmodels.stats.multitest import multipletests  # the dev extra's

    p_values = list(np.random.default_rng(seed).uniform(0, 0.2, size=3 + seed) ** 2)
    p_values[0] = p_values[-1]  # a tie
    assert holm(p_values) == pytest.approx(list(multipletests(p_values, method="holm")[1]))
    assert holm([]) == [] and holm([0.3]) == [0.3]


def test_a_paired_difference_is_scipys_and_compare_holds_it() -> None:
    """A difference without a ratio (a factorial's main effect per seed): SciPy's paired t interval and test;
    `compare` reports the same figures beside its gains; one seed has the mean alone."""
    after, before = _pair(12, 0.8, seed=3)
    found = paired_difference(after, before)
    differences = after - before
    low, high = stats.t.interval(0.95, 11, loc=differences.mean(), scale=stats.sem(differences))
    assert found["difference_interval"] == pytest.approx([low, high])
    assert found["p_t"] == pytest.approx(stats.ttest_rel(after, before).pvalue)
    assert found["d_z"] == pytest.approx(differences.mean() / differences.std(ddof=1))
    compared = compare(after, before)
    assert all(compared[key] == found[key] for key in ("difference", "difference_interval", "d_z", "p_t"))
    assert paired_difference(after[:1], before[:1]) == {"difference": float(differences[0]), "seeds": 1}
