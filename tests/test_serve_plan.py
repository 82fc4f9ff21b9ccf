"""`hmarl results` by a pre-registration (issue 39): the primary tests first with d_z, rank-biserial r and
Holm-adjusted p, a warning below the planned n, intervals inside the scale, Cronbach's alpha, the power table;
the statistics checked against hand computations and statsmodels."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hmarl.paths import CONFIGS
from hmarl.registration import read_registration
from hmarl.serve import results
from hmarl.serve.studyfile import read_study
from hmarl.stats import cohens_dz, cronbach_alpha, paired_n, paired_power, rank_biserial

PILOT = CONFIGS / "studies" / "quiz_pilot.yaml"
PLAN = CONFIGS / "studies" / "quiz_pilot.plan.yaml"
SCALE = ("competent", "knowledgeable", "responsible", "intelligent", "sensible")


def _rows(people: int, effect: float, seed: int) -> list[dict[str, Any]]:
    """Export records of `people` simulated participants who played every condition once and answered every
    item: perceived intelligence is a person's own level, plus `effect` points under hand-coded gestures over
    verbal-only, and again under learnt over hand-coded, plus noise, rounded onto the 5-point scale."""
    rng = np.random.default_rng(seed)
    study = read_study(PILOT)
    shift = {"verbal_only": 0.0, "handcoded": effect, "learnt": 2 * effect, "online": 2 * effect}
    rows: list[dict[str, Any]] = []
    for number in range(people):
        level = rng.normal(3.0, 0.6)
        for game, condition in enumerate(rng.permutation([c.name for c in study.conditions])):
            base = {"number": int(number), "game": game, "condition": str(condition), "practice": False}
            rows.append(
                {"kind": "game", **base, "ended": "finished", "reward": 1.0, "imitations": 0, "turns": 30}
            )
            for item in study.questionnaire.every():
                value = 3 if item.expect else level + shift[str(condition)] + rng.normal(0, 0.7)
                rows.append(
                    {"kind": "answer", **base, "item": item.name, "value": int(np.clip(round(value), 1, 5))}
                )
    return rows


def test_the_report_puts_the_registered_primary_tests_first_and_warns_below_the_planned_n() -> None:
    study, plan = read_study(PILOT), read_registration(PLAN)
    found = results.analyse(study, _rows(12, 0.8, seed=1), plan)
    registered = found["plan"]
    assert (
        registered["below_plan"] and registered["planned_participants"] == 36 and registered["analysed"] == 12
    )
    h1 = registered["hypotheses"]["H1"]
    assert h1["family"] == "primary" and h1["seeds"] == 12 and h1["d_z"] > 0 and 0 < h1["rank_biserial"] <= 1
    assert h1["p_adjusted"] >= h1["p"]
    text = results.report(found)
    assert text.index("pre-registered") < text.index("Paired comparisons of each item")
    assert "below the planned 36" in text and "exploratory" in text and "Cronbach" in text
    for name, condition in found["conditions"].items():
        for item, rated in condition["ratings"].items():
            if rated["interval"] is not None:
                assert 1 <= rated["interval"][0] <= rated["interval"][1] <= 5, (name, item)
    enough = results.analyse(study, _rows(40, 0.8, seed=2), plan)["plan"]
    assert not enough["below_plan"] and enough["hypotheses"]["H1"]["supported"]
    assert all(0.5 < a < 1 for a in enough["reliability"]["perceived_intelligence"].values())


def test_two_participants_give_no_interval_outside_the_scale() -> None:
    found = results.analyse(read_study(PILOT), _rows(2, 0.0, seed=3), read_registration(PLAN))
    for test in found["paired"]:
        if test["difference"]["interval"] is not None:
            low, high = test["difference"]["interval"]
            assert -4 <= low <= high <= 4
    for rated in found["conditions"]["learnt"]["ratings"].values():
        assert rated["interval"] is None or 1 <= rated["interval"][0] <= rated["interval"][1] <= 5


def test_effect_sizes_and_reliability_equal_hand_computations() -> None:
    first, second = np.array([4.0, 5, 3, 4, 2]), np.array([3.0, 3, 3, 5, 1])
    d = first - second  # 1, 2, 0, -1, 1
    assert cohens_dz(first, second) == pytest.approx(d.mean() / d.std(ddof=1))
    # nonzero differences 1, 2, -1, 1: |d| ranks 2, 4, 2, 2 (ties averaged); positive 8, negative 2, of 10
    assert rank_biserial(first, second) == pytest.approx((8 - 2) / 10)
    items = np.array([[1, 2, 2], [2, 3, 3], [3, 3, 4], [4, 5, 4]], dtype=float)
    k, sums = 3, items.sum(axis=1)
    expected = k / (k - 1) * (1 - items.var(axis=0, ddof=1).sum() / sums.var(ddof=1))
    assert cronbach_alpha(items) == pytest.approx(expected)
    assert math.isnan(cohens_dz(np.array([1.0]), np.array([2.0])))


def test_the_power_table_equals_statsmodels() -> None:
    from statsmodels.stats.power import TTestPower

    for d, n, alpha in ((0.5, 34, 0.025), (0.3, 90, 0.05), (0.8, 15, 0.025 / 3)):
        expected = TTestPower().power(effect_size=d, nobs=n, alpha=alpha, alternative="larger")
        assert paired_power(d, n, alpha) == pytest.approx(expected, rel=1e-9)
    n = paired_n(0.5, 0.8, 0.025)
    assert paired_power(0.5, n, 0.025) >= 0.8 > paired_power(0.5, n - 1, 0.025)
    table = results.power_table(read_registration(PLAN))
    row = next(r for r in table if r["d_z"] == 0.5 and r["power"] == 0.8)
    assert row["alpha"] == 0.025 and row["paired_t"] == n == 34 and row["wilcoxon"] == 36


def test_results_power_prints_the_table(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from hmarl.cli import main

    assert main(["results", str(PILOT), "--power"]) == 0
    assert "| 0.5 | 80% | 34 | 36 |" in capsys.readouterr().out


@pytest.mark.slow
def test_simulated_participants_through_the_http_api_reach_the_planned_analysis() -> None:
    """scripts/check_analysis.py in small: two studies of 8 participants through a real server's API, at a
    planted d_z of 2 (the registered test rejects both) and under the null; every interval of a study at the
    effect covers the true difference or not, and the rates are shares of the studies."""
    import importlib.util

    from hmarl.paths import ROOT

    spec = importlib.util.spec_from_file_location("check_analysis", ROOT / "scripts" / "check_analysis.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    rows = module.check(2, 8, 2.0, 0)
    effect = {r["hypothesis"]: r for r in rows if r["scenario"] == "effect"}
    null = {r["hypothesis"]: r for r in rows if r["scenario"] == "null"}
    assert effect["H1"]["rejected"] == effect["H2"]["rejected"] == 1.0
    assert effect["H1"]["true_difference"] > 0 and null["H1"]["true_difference"] == 0
    assert all(r["rejected"] in (0.0, 0.5, 1.0) and r["covered"] in (0.0, 0.5, 1.0) for r in rows)
    assert effect["H1"]["power_analysis"] > 0.9 and null["H1"]["power_analysis"] is None
