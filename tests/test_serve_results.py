"""A user study's results: the analysis of hand-made records held to hand-computed means, intervals and
scipy's tests, who is left out and why; `hmarl results` on a study that was played writes every file."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import stats

from hmarl.cli import main
from hmarl.serve.results import analyse
from hmarl.serve.studyfile import read_study
from tests.serving import RUN, study_text
from tests.test_serve_conduct import Clock, _conductor, _play


def _study(tmp_path: Path, conditions: str) -> Any:
    path = tmp_path / "study.yaml"
    path.write_text(study_text(conditions, "order: fixed\n"), encoding="utf-8")
    return read_study(path)


def _records(
    ratings: dict[int, dict[str, int]], *, check: dict[int, int], unfinished: set[int]
) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for number, by_condition in ratings.items():
        for position, (condition, value) in enumerate(by_condition.items()):
            base = {
                "participant": f"p{number}",
                "number": number,
                "game": position,
                "condition": condition,
                "practice": False,
            }
            ended = None if number in unfinished and position == len(by_condition) - 1 else "finished"
            rows.append(
                {
                    "kind": "game",
                    **base,
                    "ended": ended,
                    "reward": 10.0 * value,
                    "imitations": value,
                    "turns": 20 + value,
                }
            )
            if ended:
                rows.append({"kind": "answer", **base, "item": "performance", "value": value})
                rows.append({"kind": "answer", **base, "item": "check", "value": check.get(number, 3)})
    return rows


def test_the_analysis_holds_to_hand_computed_numbers_and_leaves_out_whom_it_says(tmp_path: Path) -> None:
    study = _study(tmp_path, f"  a: {{run: {RUN}}}\n  b: {{run: {RUN}}}\n  c: {{run: {RUN}}}\n")
    ratings = {
        0: {"a": 5, "b": 3, "c": 1},
        1: {"a": 4, "b": 4, "c": 2},
        2: {"a": 5, "b": 2, "c": 2},
        3: {"a": 4, "b": 3, "c": 1},
        4: {"a": 1, "b": 5, "c": 5},
        5: {"a": 2, "b": 2, "c": 2},
    }
    found = analyse(study, _records(ratings, check={4: 1}, unfinished={5}))
    assert found["participants"] == {"in_data": 6, "analysed": 4, "failed_attention": [4], "unfinished": [5]}
    kept = [0, 1, 2, 3]
    a = np.array([ratings[p]["a"] for p in kept], dtype=float)
    b = np.array([ratings[p]["b"] for p in kept], dtype=float)
    c = np.array([ratings[p]["c"] for p in kept], dtype=float)
    shown = found["conditions"]["a"]["ratings"]["performance"]
    half = (
        3.182 * a.std(ddof=1) / 2.0
    )  # Student's t at 3 degrees of freedom, as tables print it (hmarl.stats)
    assert shown["mean"] == pytest.approx(4.5) and shown["interval"] == pytest.approx(
        [4.5 - half, min(5.0, 4.5 + half)]  # clipped to the 5-point scale
    )
    assert found["conditions"]["b"]["measures"]["reward"]["mean"] == pytest.approx(10.0 * b.mean())
    assert found["conditions"]["c"]["measures"]["turns"]["mean"] == pytest.approx(20 + c.mean())
    pair = next(t for t in found["paired"] if (t["first"], t["second"]) == ("a", "b"))
    assert pair["n"] == 4 and pair["difference"]["mean"] == pytest.approx((a - b).mean())
    assert pair["wilcoxon"]["p"] == pytest.approx(stats.wilcoxon(a, b).pvalue)
    assert found["friedman"][0]["p"] == pytest.approx(stats.friedmanchisquare(a, b, c).pvalue)


def test_hmarl_results_writes_the_data_the_report_and_the_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    study_path = tmp_path / "study.yaml"
    text = study_text(f"  learnt: {{run: {RUN}}}\n  silent: {{run: {RUN}, gestures: verbal_only}}\n")
    conductor = _conductor(tmp_path, Clock(), text)
    for _ in range(2):
        token = conductor.arrive()
        for game in range(2):
            view, _ = _play(conductor, token)
            assert view["phase"] == "questionnaire"
            conductor.answer(token, {"performance": 4 - game, "check": 3})
    out = tmp_path / "results"
    assert (
        main(["results", str(study_path), "--db", f"sqlite:///{tmp_path / 'study.db'}", "--out", str(out)])
        == 0
    )
    assert "2 participants" in capsys.readouterr().out
    records = [json.loads(line) for line in (out / "records.jsonl").read_text(encoding="utf-8").splitlines()]
    for kind in ("game", "exchange", "answer"):
        with (out / f"{kind}s.csv").open(encoding="utf-8") as stream:
            assert len(list(csv.DictReader(stream))) == sum(1 for r in records if r["kind"] == kind) > 0
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert report["participants"]["analysed"] == 2
    assert report["conditions"]["learnt"]["ratings"]["performance"]["n"] == 2
    assert "| learnt | 2 |" in (out / "report.md").read_text(encoding="utf-8")
    assert (out / "ratings.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (
        main(["results", str(study_path), "--db", f"sqlite:///{tmp_path / 'none.db'}", "--out", str(out)])
        == 2
    )
