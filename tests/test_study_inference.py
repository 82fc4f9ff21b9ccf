"""A study's inferences (issue: the study's inferences to a statistician's standard): every comparison of
study.json carries its tests, its family and its Holm-adjusted p, and what it supports follows from them."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from hmarl.experiments.study_results import FAMILIES, adjust, compared, verdict
from hmarl.paths import ROOT
from hmarl.stats import ALPHA, compare, holm

PUBLISHED = ["study", "study/seeds30", "study/sweep", "study/factorial", "study/budget", "study/sensitivity"]


def _learners(seed: int, **shifts: float) -> dict[str, Any]:
    """Per-seed means of learners paired by seed: a shared user effect, each learner `shift` above it."""
    rng = np.random.default_rng(seed)
    users = rng.normal(20.0, 3.0, size=10)
    return {
        name: {"seeds": list(users + shift + rng.normal(0, 1, size=10))} for name, shift in shifts.items()
    }


def _comparisons(results: dict[str, Any]) -> list[tuple[str, str, str, dict[str, Any]]]:
    return [
        (reading, learner, key, found)
        for reading, part in results["readings"].items()
        for learner, gains in part["gains"].items()
        for key, found in gains.items()
    ]


def test_holm_runs_within_each_family_of_the_study() -> None:
    readings = {
        name: compared(
            _learners(
                seed,
                tabular_joint=2.0,
                tabular_factored=1.0,
                tabular_verbal_only=-3.0,
                tabular_handcoded=0.0,
                oracle=0.5,
            )
        )
        for seed, name in enumerate(["individual", "default~conformity0", "default~conformity1"])
    }
    adjust(readings)
    found = _comparisons({"readings": readings})
    families: dict[str, list[dict[str, Any]]] = {}
    for _, _, _, comparison in found:
        families.setdefault(comparison["family"], []).append(comparison)
    assert set(families) == {
        f"{group}: {kind}" for group in ("individual", "default~conformity") for kind in FAMILIES
    }
    assert len(families["default~conformity: baselines"]) == 8  # a sweep's points are one family
    for members in families.values():
        assert [m["p_holm"] for m in members] == holm([m["p_t"] for m in members])
        for member in members:
            assert member["verdict"] == verdict(member)
            assert member["p_holm"] >= member["p_t"]
    joint = readings["individual"]["gains"]["tabular_joint"]
    assert set(joint) == {"vs_verbal_only", "vs_handcoded", "vs_factored"}
    assert joint["vs_factored"]["family"] == "individual: factored"


def test_the_same_baseline_twice_is_one_test() -> None:
    """Where the population-fixed gestures are the file (the same runs' numbers), the joint learner's
    comparison with them is its comparison with the file, counted once in its family."""
    learners = _learners(3, tabular_joint=1.0, tabular_verbal_only=-2.0, tabular_handcoded=0.0)
    learners["tabular_population"] = learners["tabular_handcoded"]
    readings = {"default": compared(learners)}
    adjust(readings)
    gains = readings["default"]["gains"]["tabular_joint"]
    assert gains["vs_population"]["same_as"] == "vs_handcoded"
    assert gains["vs_population"]["p_holm"] == gains["vs_handcoded"]["p_holm"]
    tested = [gains["vs_verbal_only"]["p_t"], gains["vs_handcoded"]["p_t"]]
    assert sorted([gains["vs_verbal_only"]["p_holm"], gains["vs_handcoded"]["p_holm"]]) == sorted(
        holm(tested)
    )


@pytest.mark.parametrize(
    ("p_holm", "difference", "equivalent", "expected"),
    [
        (0.01, 1.0, False, "higher"),
        (0.01, -1.0, True, "lower"),
        (0.2, 1.0, True, "equivalent"),
        (0.2, 1.0, False, "not distinguished"),
        (None, 0.0, False, "not distinguished"),
    ],
)
def test_a_verdict_is_the_adjusted_test_then_the_equivalence_test(
    p_holm: float | None, difference: float, equivalent: bool, expected: str
) -> None:
    found = {"p_holm": p_holm, "difference": difference, "tost": {"equivalent": equivalent}}
    assert verdict(found) == expected


@pytest.mark.parametrize("published", PUBLISHED)
def test_every_published_comparison_holds_its_tests(published: str) -> None:
    """study.json has, per comparison, the absolute and the relative effect, d_z, both intervals with their
    method, the two p-values, the Holm-adjusted p with its family and the equivalence test; each recomputes
    from the learners' per-seed means."""
    results = json.loads((ROOT / "docs" / published / "study.json").read_text(encoding="utf-8"))
    assert results["statistics"]["alpha"] == ALPHA
    assert {"bootstrap", "t", "p_t", "p_wilcoxon", "p_holm", "tost", "d_z"} <= set(
        results["statistics"]["methods"]
    )
    found = _comparisons(results)
    assert found
    for reading, learner, key, comparison in found:
        part = results["readings"][reading]
        seeds = {name: np.array(row["seeds"]) for name, row in part["learners"].items()}
        kind = "tabular" if learner in ("oracle", "tabular_population") else learner.split("_")[0]
        baseline = f"{kind}_{key.removeprefix('vs_')}"
        again = compare(seeds[learner], seeds[baseline])
        for name in ("value", "interval", "difference", "t_interval", "d_z", "p_t", "p_wilcoxon", "tost"):
            assert comparison.get(name) == again.get(name), (reading, learner, key, name)
        assert comparison["family"].startswith(reading.split("~")[0])
        assert comparison["verdict"] == verdict(comparison)
