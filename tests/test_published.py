"""The README's study and reproduction numbers are the files', to the digit shown: its table of readings and the
oracle's figures against docs/study/study.json (the merge of the studies that made them), its two tables of
Figure 2's learners and their gains against the results.json of the reproductions that made them
(docs/reproduce/tabular.json, neural.json)."""

from __future__ import annotations

import json
import re
from typing import Any

import numpy as np
import pytest

from hmarl.domain.baselines import POPULATION_STREAM, POPULATION_USERS
from hmarl.envs.quiz import QuizEnv
from hmarl.paths import ROOT
from hmarl.sim.readings import Reading

STUDY = json.loads((ROOT / "docs" / "study" / "study.json").read_text(encoding="utf-8"))
CONFORMITY0 = json.loads((ROOT / "docs" / "study" / "conformity0" / "study.json").read_text(encoding="utf-8"))
README = (ROOT / "README.md").read_text(encoding="utf-8")
ROWS = {
    "default": "default",
    "response": "response",
    "individual preferences": "individual",
    "+1 for copying the previous gesture": "previous",
    "a new user every episode": "per_episode",
    "gesture-aware state": "aware",
}
"""The README's label of each reading (how its row begins), and the reading's name in study.json."""


def _table() -> dict[str, list[str]]:
    start = README.index("| reading (10 seeds x 10,000 episodes) |")
    rows: dict[str, list[str]] = {}
    for line in README[start:].splitlines()[2:]:
        if not line.startswith("|"):
            break
        cells = [cell.strip() for cell in re.split(r"(?<!\\)\|", line)[1:-1]]
        (reading,) = [name for label, name in ROWS.items() if cells[0].startswith(label)]
        rows[reading] = cells[1:]
    return rows


def _gain(reading: dict[str, Any], learner: str) -> str:
    return f"{reading['gains'][learner]['vs_handcoded']['value']:+.1f} %"


def test_the_readmes_study_table_is_study_json_to_the_digit() -> None:
    rows = _table()
    assert set(rows) == set(STUDY["readings"]), "every reading of the study has its row, and no other"
    for name, cells in rows.items():
        reading = STUDY["readings"][name]
        learners = reading["learners"]
        expected = [
            f"{learners['tabular_handcoded']['mean']:.2f}",
            f"{learners['tabular_joint']['mean']:.2f}",
            _gain(reading, "tabular_joint"),
            _gain(reading, "ceiling"),
            _gain(reading, "neural_joint"),
        ]
        assert cells == expected, name


@pytest.mark.parametrize(
    ("shown", "reading", "path"),
    [
        ("32.82 under `default`", "default", ("learners", "neural_handcoded", "mean")),
        ("is above its 31.28", "default", ("learners", "ceiling", "mean")),
        ("-0.9 %, 95 % CI -5.8 % to +4.0 %", "response", ("gains", "tabular_joint", "vs_handcoded")),
        ("+1.6 %, -7.9 % to +10.3 %", "previous", ("gains", "tabular_joint", "vs_handcoded")),
        ("is +5.4 % above the baseline in reward", "default", ("gains", "ceiling", "vs_handcoded", "value")),
        ("+15.3 %, +6.2 % to +24.8 %", "individual", ("gains", "tabular_joint", "vs_population")),
        ("-14.2 %, -17.2 % to -11.8 %", "response", ("gains", "tabular_joint", "vs_population")),
    ],
)
def test_the_readmes_study_prose_is_study_json(shown: str, reading: str, path: tuple[str, ...]) -> None:
    assert shown in " ".join(README.split()), f"the README no longer says {shown!r}: update this test with it"
    value: Any = STUDY["readings"][reading]
    for key in path:
        value = value[key]
    written = re.findall(r"[-+]?\d+\.(\d+)", shown)
    numbers = [float(n) for n in re.findall(r"[-+]?\d+\.\d+", shown)]
    # a gain: its value, then its interval's ends; else the one number
    values = [value["value"], *value["interval"]] if isinstance(value, dict) else [value]
    assert numbers == [round(v, len(digits)) for v, digits in zip(values, written, strict=True)]


REPRODUCED = {
    kind: json.loads((ROOT / "docs" / "reproduce" / f"{kind}.json").read_text(encoding="utf-8"))
    for kind in ("tabular", "neural")
}
"""The results.json of `hmarl reproduce --learner tabular` and `--learner neural` that the README shows."""


@pytest.mark.parametrize(("kind", "header"), [("tabular", "| learner |"), ("neural", "| neural learner |")])
def test_the_readmes_reproduction_tables_are_their_results_json(kind: str, header: str) -> None:
    start = README.index(f"{header} mean reward, last 1000 episodes")
    lines = README[start:].splitlines()[2:5]
    results = REPRODUCED[kind]["learners"]
    for line, learner in zip(lines, ("joint", "verbal_only", "handcoded"), strict=True):
        _, reward, imitations = (cell.strip() for cell in line.strip("|").split("|"))
        measured = results[learner]
        assert reward == f"{measured['mean_last_1000']:.2f} +- {measured['ci95']:.2f}", (kind, learner)
        shown = measured["per_episode"]["imitations"]
        assert imitations == ("0" if shown == 0 else f"{shown:.2f}"), (kind, learner)


def test_the_readmes_reproduction_gains_are_their_results_json() -> None:
    prose = " ".join(README.split())
    tabular, neural = (REPRODUCED[kind] for kind in ("tabular", "neural"))

    def said(gain: dict[str, Any], before: str, after: str, ends: str) -> str:
        low, high = gain["interval"]
        return f"{gain['value']:+.1f} % {before}{ends.format(low, high)}{after}"

    expected = [
        said(
            tabular["gain_vs_verbal_only"],
            "over verbal-only (paired bootstrap 95 % CI ",
            ";",
            "{:+.0f} % to {:+.0f} %",
        ),
        said(tabular["gain_vs_handcoded"], "over hand-coded gestures (", ";", "{:.1f} % to {:.1f} %"),
        said(neural["gain_vs_verbal_only"], "over verbal-only (", ")", "{:+.0f} % to {:+.0f} %"),
        said(neural["gain_vs_handcoded"], "over the hand-coded gestures (", ")", "{:.1f} % to {:.1f} %"),
    ]
    for text in expected:
        assert text in prose, text
    assert tabular["seeds"] == neural["seeds"] == 10
    assert tabular["episodes"] == neural["episodes"] == 10_000


STUDY_DOC = (ROOT / "docs" / "study.md").read_text(encoding="utf-8")


def _rows(header: str, *, begins: str = "| `") -> dict[str, list[str]]:
    """docs/study.md's table under `header`, by its first column (a reading's name, unless a row `begins`
    otherwise)."""
    start = STUDY_DOC.index(header)
    rows: dict[str, list[str]] = {}
    for line in STUDY_DOC[start:].splitlines()[2:]:
        if not line.startswith(begins):
            break
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        rows[cells[0].strip("`")] = cells[1:]
    return rows


def _mean(learner: dict[str, Any]) -> str:
    return f"{learner['mean']:.2f} +- {learner['ci95']:.2f}"


def _interval(gain: dict[str, Any], *, bold: bool = False) -> str:
    low, high = gain["interval"]
    value = f"{gain['value']:+.1f} %"
    return f"{f'**{value}**' if bold else value} ({low:+.1f} to {high:+.1f})"


def test_the_study_docs_tables_are_study_json_to_the_digit() -> None:
    table = _rows("| reading | hand-coded | verbal-only | joint (table) |")
    network = _rows("| reading | hand-coded | verbal-only | joint (network) |")
    assert set(table) == set(network) == set(STUDY["readings"])
    for name, reading in STUDY["readings"].items():
        learners, gains = reading["learners"], reading["gains"]
        assert table[name] == [
            *(
                _mean(learners[f"tabular_{kind}"])
                for kind in ("handcoded", "verbal_only", "joint", "factored")
            ),
            _mean(learners["ceiling"]),
            _interval(gains["tabular_joint"]["vs_handcoded"], bold=True),
            _interval(gains["tabular_factored"]["vs_handcoded"]),
            _interval(gains["ceiling"]["vs_handcoded"]),
            _interval(gains["tabular_joint"]["vs_verbal_only"]),
        ], name
        imitations = " / ".join(
            f"{learners[learner]['per_episode']['imitations']:.2f}"
            for learner in ("neural_joint", "neural_handcoded", "ceiling")
        )
        answers = " / ".join(
            f"{learners[learner]['per_episode']['correct_answers']:.2f}"
            for learner in ("neural_joint", "ceiling")
        )
        assert network[name] == [
            *(_mean(learners[f"neural_{kind}"]) for kind in ("handcoded", "verbal_only", "joint")),
            _interval(gains["neural_joint"]["vs_handcoded"], bold=True),
            _interval(gains["neural_joint"]["vs_verbal_only"]),
            imitations,
            answers,
        ], name


def test_the_study_docs_population_table_is_study_json_to_the_digit() -> None:
    rows = _rows("| reading | hand-coded | population-fixed | joint (table) |")
    expected = {
        name for name, reading in STUDY["readings"].items() if "tabular_population" in reading["learners"]
    }
    assert set(rows) == expected == {"default", "individual", "response", "per_episode"}
    for name, cells in rows.items():
        learners, gains = STUDY["readings"][name]["learners"], STUDY["readings"][name]["gains"]
        assert cells == [
            *(_mean(learners[f"tabular_{kind}"]) for kind in ("handcoded", "population", "joint")),
            _interval(gains["tabular_population"]["vs_handcoded"]),
            _interval(gains["tabular_joint"]["vs_population"], bold=True),
            _interval(gains["tabular_factored"]["vs_population"]),
        ], name


def _allowed_share(env: Any) -> float:
    """The share of users' preferences that the robot may make with their verbal act, over the population
    baseline's 2,000 users."""
    rng = np.random.default_rng(POPULATION_STREAM)
    names = [action.name for action in env.domain.verbal]
    allowed = total = 0
    for _ in range(POPULATION_USERS):
        user = env.simulator.new_user(rng)
        for verbal, name in enumerate(names):
            allowed += user.preferred[name] in env.domain.gestures_with[verbal]
            total += 1
    return allowed / total


def test_the_study_docs_two_meanings_of_unrelated_are_their_json_and_simulator() -> None:
    """The table of the two meanings of "unrelated preferences": conformity 0's gains from its study's JSON,
    `individual`'s from study.json, and the share of preferences allowed with their act from the simulator."""
    rows = _rows("| preferences (10 seeds x 10,000 episodes) | allowed with their act |", begins="| ")
    assert set(rows) == {"conformity 0 (the audit's)", "individual"}
    sources = {
        "conformity 0 (the audit's)": (CONFORMITY0["readings"]["default~conformity0"], QuizEnv(
            sim_settings={"users": {"conformity": [0, 0]}})),
        "individual": (STUDY["readings"]["individual"], QuizEnv(reading=Reading(preferences="individual"))),
    }  # fmt: skip
    for name, (reading, env) in sources.items():
        learners, gains = reading["learners"], reading["gains"]
        oracle, handcoded = (
            learners["ceiling"]["imitation_rate"],
            learners["tabular_handcoded"]["imitation_rate"],
        )
        assert rows[name] == [
            f"{100 * _allowed_share(env):.1f} %".replace("100.0 %", "100 %"),
            *(
                _interval(gains[learner]["vs_handcoded"])
                for learner in ("tabular_joint", "tabular_factored", "ceiling", "tabular_population")
            ),
            _interval(gains["tabular_joint"]["vs_population"]),
            f"{oracle:.2f} - {handcoded:.2f} = {oracle - handcoded:.2f}",
        ], name


def _prose(start: str, end: str) -> str:
    """docs/study.md's text from `start` to `end`, its line breaks read as spaces."""
    text = " ".join(STUDY_DOC.split())
    begin = text.index(start)
    return text[begin : text.index(end, begin)]


def test_the_study_docs_imitations_and_ratios_are_study_json() -> None:
    """The prose under the table: each reading's imitations per exchange and each ratio hand-coded /
    verbal-only with its interval, to the digit shown."""
    imitations = _prose("Imitations per exchange (joint / factored / hand-coded / oracle):", "The learners")
    ratios = _prose("the table gives:", "Only `previous`")
    table, network = ratios.split("; the network:")
    for name, reading in STUDY["readings"].items():
        learners = reading["learners"]
        rates = " / ".join(
            f"{learners[learner]['imitation_rate']:.2f}"
            for learner in ("tabular_joint", "tabular_factored", "tabular_handcoded", "ceiling")
        )
        assert f"{name} {rates}" in imitations, name
        for kind, text in (("tabular", table), ("neural", network)):
            ratio = reading["ratio_interval"][kind]
            low, high = ratio["interval"]
            assert f"{name} {ratio['value']:.2f} ({low:.2f} to {high:.2f})" in text, (name, kind)
