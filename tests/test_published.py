"""The README's and the docs' study and reproduction numbers are the files', to the digit shown: the README's
table against the results.json of the reproductions that made it (docs/reproduce/tabular.json, neural.json),
its sentence on the readings and docs/study.md's tables, figures and prose against docs/study/**/study.json
(the merges of the studies that made them)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
import subprocess
from typing import Any

import numpy as np
import pytest

from hmarl.domain.baselines import gesture_file
from hmarl.envs.quiz import QuizEnv
from hmarl.experiments.study_report import factor_effects
from hmarl.paths import ROOT
from hmarl.runs.restrictions import POPULATION_USERS, population_gestures
from hmarl.seeding import fixed
from hmarl.sim.readings import Reading
from hmarl.stats import compare, paired_difference

STUDY = json.loads((ROOT / "docs" / "study" / "study.json").read_text(encoding="utf-8"))
SWEEP = json.loads((ROOT / "docs" / "study" / "sweep" / "study.json").read_text(encoding="utf-8"))
BUDGET = json.loads((ROOT / "docs" / "study" / "budget" / "study.json").read_text(encoding="utf-8"))
SWEEP_FINE = json.loads((ROOT / "docs" / "study" / "sweep_fine" / "study.json").read_text(encoding="utf-8"))
SENSITIVITY_WIDE = json.loads(
    (ROOT / "docs" / "study" / "sensitivity_wide" / "study.json").read_text(encoding="utf-8")
)
BUDGET_CONSTANT = json.loads(
    (ROOT / "docs" / "study" / "budget_constant" / "study.json").read_text(encoding="utf-8")
)
SEEDS30 = json.loads((ROOT / "docs" / "study" / "seeds30" / "study.json").read_text(encoding="utf-8"))
SWEEP_DOC = (ROOT / "docs" / "study" / "sweep" / "study.md").read_text(encoding="utf-8")
README = (ROOT / "README.md").read_text(encoding="utf-8")
STUDY_DOC = (ROOT / "docs" / "study.md").read_text(encoding="utf-8")
CONFIRM = json.loads((ROOT / "docs" / "study" / "confirm" / "study.json").read_text(encoding="utf-8"))
CONFIRM_DOC = (ROOT / "docs" / "study" / "confirm" / "study.md").read_text(encoding="utf-8")
"""docs/study.md, whose first section ('In brief') the README links to."""
ROWS = {
    "default": "default",
    "response": "response",
    "individual preferences": "individual",
    "+1 for copying the previous gesture": "previous",
    "a new user every episode": "per_episode",
    "gesture-aware state": "aware",
}
"""docs/study.md's label of each reading in its brief table (how its row begins), and its name in
study.json."""


def _table() -> dict[str, list[str]]:
    start = STUDY_DOC.index("| reading (10 seeds x 10,000 episodes) |")
    rows: dict[str, list[str]] = {}
    for line in STUDY_DOC[start:].splitlines()[2:]:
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
            _gain(reading, "oracle"),
            _gain(reading, "neural_joint"),
        ]
        assert cells == expected, name


@pytest.mark.parametrize(
    ("shown", "reading", "path"),
    [
        ("32.82 under `default`", "default", ("learners", "neural_handcoded", "mean")),
        ("is above its 31.28", "default", ("learners", "oracle", "mean")),
        ("-0.9 %, 95 % CI -5.8 % to +4.0 %", "response", ("gains", "tabular_joint", "vs_handcoded")),
        ("+1.6 %, -7.9 % to +10.3 %", "previous", ("gains", "tabular_joint", "vs_handcoded")),
        ("+15.3 %, +6.2 % to +24.8 %", "individual", ("gains", "tabular_joint", "vs_population")),
        ("-14.2 %, -17.2 % to -11.8 %", "response", ("gains", "tabular_joint", "vs_population")),
    ],
)
def test_the_readmes_study_prose_is_study_json(shown: str, reading: str, path: tuple[str, ...]) -> None:
    assert shown in " ".join(STUDY_DOC.split()), f"docs/study.md no longer says {shown!r}: update this test"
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


def test_the_readmes_table_is_the_reproductions_results_json() -> None:
    """The README's one table: the paper's gains beside the tabular and the neural reproduction's, each with
    its 95 % paired-bootstrap interval, as results.json gives them."""
    start = README.index(
        "| the joint learner's gain (95 % paired-bootstrap interval), and the difference in mean"
    )
    rows = [line.strip("|").split("|") for line in README[start:].splitlines()[2:4]]

    def shown(kind: str, baseline: str) -> str:
        gain, learners = REPRODUCED[kind][f"gain_vs_{baseline}"], REPRODUCED[kind]["learners"]
        low, high = gain["interval"]
        difference = np.mean(learners["joint"]["seeds"]) - np.mean(learners[baseline]["seeds"])
        return f"{gain['value']:+.1f} % ({low:+.1f} % to {high:+.1f} %), {difference:+.2f} in reward"

    for (label, paper, table, network), baseline in zip(rows, ("verbal_only", "handcoded"), strict=True):
        assert paper.strip() == f"+{REPRODUCED['tabular'][f'gain_vs_{baseline}']['paper']:.0f} %", label
        assert table.strip() == shown("tabular", baseline), label
        assert network.strip() == shown("neural", baseline), label
    for kind in ("tabular", "neural"):
        assert REPRODUCED[kind]["seeds"] == 10 and REPRODUCED[kind]["episodes"] == 10_000
    assert "10 seeds x 10,000 episodes" in README


def test_the_readmes_sentence_on_the_readings_is_the_studys_json() -> None:
    """No reading gives both of the paper's gains: at 10 seeds and at 30, no reading's intervals of the joint
    table's two gains hold +27 % and +8 % both, but at 10 seeds `previous`, which the README names and gives
    at 30 seeds."""
    paper = STUDY["paper"]
    holding = []
    for seeds, study in ((10, STUDY), (30, SEEDS30)):
        for name, reading in study["readings"].items():
            gains = reading["gains"]["tabular_joint"]
            within = all(
                gains[f"vs_{baseline}"]["interval"][0] <= paper[f"gain_vs_{baseline}"]
                <= gains[f"vs_{baseline}"]["interval"][1]
                for baseline in ("verbal_only", "handcoded")
            )  # fmt: skip
            if within:
                holding.append((seeds, name))
    assert holding == [(10, "previous")]
    gains = SEEDS30["readings"]["previous"]["gains"]["tabular_joint"]
    over, low_high = gains["vs_verbal_only"], gains["vs_verbal_only"]["interval"]
    sentence = (
        f"the nearest, `previous`, gives the table {over['value']:+.1f} % and "
        f"{gains['vs_handcoded']['value']:+.1f} % over 30 seeds, its interval over verbal-only "
        f"({low_high[0]:+.1f} % to {low_high[1]:+.1f} %) short of +{paper['gain_vs_verbal_only']:.0f} %"
    )
    readme = " ".join(README.split())
    assert sentence in readme
    assert len(STUDY["readings"]) == 6 and "measures six readings of it" in readme
    assert (
        "all six exploratory (`default` and `response` defined before any result, the other four after)"
        in readme
    )
    assert "**no reading reproduces both of the paper's numbers**" in readme
    individual = STUDY["readings"]["individual"]["gains"]["tabular_joint"]["vs_handcoded"]
    assert individual["verdict"] == "higher"
    assert (
        f"the table beats the file by {individual['value']:+.1f} % "
        f"({individual['difference']:+.2f} in reward, Holm-adjusted p {individual['p_holm']:.1g})" in readme
    )
    null = SWEEP["readings"]["default~conformity0"]["gains"]["tabular_joint"]["vs_handcoded"]
    assert null["verdict"] == "not distinguished"
    low, high = null["interval"]
    assert (
        f"not distinguished from the file ({null['value']:+.1f} %, {low:+.1f} % to {high:+.1f} %)" in readme
    )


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


def _apart(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two gains' (or ratios') 95 % intervals do not overlap."""
    return bool(a["interval"][1] < b["interval"][0] or b["interval"][1] < a["interval"][0])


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
            _mean(learners["oracle"]),
            _interval(gains["tabular_joint"]["vs_handcoded"], bold=True),
            _interval(gains["tabular_factored"]["vs_handcoded"]),
            _interval(gains["oracle"]["vs_handcoded"]),
            _interval(gains["tabular_joint"]["vs_verbal_only"]),
        ], name
        imitations = " / ".join(
            f"{learners[learner]['per_episode']['imitations']:.2f}"
            for learner in ("neural_joint", "neural_handcoded", "oracle")
        )
        answers = " / ".join(
            f"{learners[learner]['per_episode']['correct_answers']:.2f}"
            for learner in ("neural_joint", "oracle")
        )
        assert network[name] == [
            *(_mean(learners[f"neural_{kind}"]) for kind in ("handcoded", "verbal_only", "joint")),
            _interval(gains["neural_joint"]["vs_handcoded"], bold=True),
            _interval(gains["neural_joint"]["vs_verbal_only"]),
            imitations,
            answers,
        ], name


def test_the_study_docs_networks_population_table_is_study_json_to_the_digit() -> None:
    """The network's fair baseline, where its gestures are not the file's: every reading it ran under."""
    rows = _rows("| reading | hand-coded (network) | population-fixed (network) |")
    expected = {
        name for name, reading in STUDY["readings"].items() if "neural_population" in reading["learners"]
    }
    assert set(rows) == expected == {"individual", "response", "previous", "aware"}
    for name, cells in rows.items():
        learners, gains = STUDY["readings"][name]["learners"], STUDY["readings"][name]["gains"]
        assert cells == [
            *(_mean(learners[f"neural_{kind}"]) for kind in ("handcoded", "population", "joint")),
            _interval(gains["neural_population"]["vs_handcoded"]),
            _interval(gains["neural_joint"]["vs_population"], bold=True),
            gains["neural_joint"]["vs_population"]["verdict"],
        ], name


def test_the_study_docs_population_table_is_study_json_to_the_digit() -> None:
    rows = _rows("| reading | hand-coded | population-fixed | joint (table) |")
    expected = {
        name for name, reading in STUDY["readings"].items() if "tabular_population" in reading["learners"]
    }
    assert set(rows) == expected == set(STUDY["readings"])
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
    rng = fixed("population")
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
        "conformity 0 (the audit's)": (
            SWEEP["readings"]["default~conformity0"],
            QuizEnv(sim_settings={"users": {"conformity": [0, 0]}}),
        ),
        "individual": (STUDY["readings"]["individual"], QuizEnv(reading=Reading(preferences="individual"))),
    }
    for name, (reading, env) in sources.items():
        learners, gains = reading["learners"], reading["gains"]
        oracle, handcoded = (
            learners["oracle"]["imitation_rate"],
            learners["tabular_handcoded"]["imitation_rate"],
        )
        assert rows[name] == [
            f"{100 * _allowed_share(env):.1f} %".replace("100.0 %", "100 %"),
            *(
                _interval(gains[learner]["vs_handcoded"])
                for learner in ("tabular_joint", "tabular_factored", "oracle", "tabular_population")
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
            for learner in ("tabular_joint", "tabular_factored", "tabular_handcoded", "oracle")
        )
        assert f"{name} {rates}" in imitations, name
        for kind, text in (("tabular", table), ("neural", network)):
            ratio = reading["ratio_interval"][kind]
            low, high = ratio["interval"]
            assert f"{name} {ratio['value']:.2f} ({low:.2f} to {high:.2f})" in text, (name, kind)


def test_the_study_docs_say_how_far_apart_the_correct_answers_lie() -> None:
    """'The same game otherwise': the range of the correct answers' reward over the table's learners and the
    oracle, and its widest spread within one reading."""
    text = _prose("the reward for correct answers lies between", "so the gaps are imitation")
    within = []
    every = []
    for reading in STUDY["readings"].values():
        means = [
            learner["components"]["correct_answer"]["mean"]
            for name, learner in reading["learners"].items()
            if not name.startswith("neural")
        ]
        every += means
        within.append(max(means) - min(means))
    assert f"between {min(every):+.1f} and {max(every):+.1f} per episode" in text, text
    assert f"at most {max(within):.1f} apart within a reading" in text, text


def _support_figures() -> list[str]:
    """What 'What the tables support' must say, each figure formatted from study.json as the text shows it."""
    readings = STUDY["readings"]

    def learner(reading: str, name: str) -> dict[str, Any]:
        found: dict[str, Any] = readings[reading]["learners"][name]
        return found

    def gain(reading: str, name: str, vs: str = "vs_handcoded") -> tuple[float, float, float]:
        found = readings[reading]["gains"][name][vs]
        return found["value"], *found["interval"]

    def bracket(reading: str, name: str, vs: str = "vs_handcoded") -> str:  # +20.5 % (+2.8 to +43.8)
        value, low, high = gain(reading, name, vs)
        return f"{value:+.1f} % ({low:+.1f} to {high:+.1f})"

    def comma(reading: str, name: str, study: dict[str, Any] = STUDY) -> str:  # +1.6 %, -7.9 to +10.3
        found = study["readings"][reading]["gains"][name]["vs_handcoded"]
        return f"{found['value']:+.1f} %, {found['interval'][0]:+.1f} to {found['interval'][1]:+.1f}"

    def whole(reading: str, name: str) -> str:  # +19 % (+14 % to +26 %)
        value, low, high = gain(reading, name)
        return f"{value:+.0f} % ({low:+.0f} % to {high:+.0f} %)"

    def per_episode(reading: str, name: str, measure: str = "imitations") -> float:
        return float(learner(reading, name)["per_episode"][measure])

    def component(reading: str, name: str, part: str) -> float:
        return float(learner(reading, name)["components"][part]["mean"])

    def ratio(reading: str, kind: str, study: dict[str, Any] = STUDY) -> str:
        found = study["readings"][reading]["ratio_interval"][kind]
        return f"{found['value']:.2f}, {found['interval'][0]:.2f} to {found['interval'][1]:.2f}"

    default_net = gain("default", "neural_joint")
    short = {
        r: per_episode(r, "neural_handcoded") - per_episode(r, "neural_joint")
        for r in ("per_episode", "default")
    }
    return [
        f"hand-coded gestures by {whole('individual', 'tabular_joint')}",
        f"on the same network by {whole('individual', 'neural_joint')}",
        f"the factored table's {gain('aware', 'tabular_factored')[0]:+.1f} % "
        f"({comma('aware', 'tabular_factored').split(', ', 1)[1]}, Holm p",
        f"the joint table's {gain('aware', 'tabular_joint')[0]:+.1f} % are not distinguished from zero at 10 "
        "seeds",
        f"the network ({comma('aware', 'neural_joint')}) wins",
        "the joint table is not distinguished from the file at 10 seeds "
        f"({comma('previous', 'tabular_joint')}; the factored table "
        f"{comma('previous', 'tabular_factored')}, Holm p",
        f"over 30 ({comma('previous', 'tabular_joint', SEEDS30).split(',')[0]}, 90 % interval",
        f"the network wins over the file, {bracket('previous', 'neural_joint')}",
        f"(the table {ratio('previous', 'tabular')}, and {ratio('previous', 'tabular', SEEDS30)}, over 30 "
        f"seeds; the network {ratio('previous', 'neural')})",
        f"{gain('previous', 'neural_joint', 'vs_verbal_only')[0]:+.1f} % over verbal-only and "
        f"{gain('previous', 'neural_joint')[0]:+.1f} % over hand-coded",
        f"only {gain('default', 'oracle')[0]:+.1f} % above it",
        f"the neural hand-coded learner ({learner('default', 'neural_handcoded')['mean']:.2f}) is above it "
        f"({learner('default', 'oracle')['mean']:.2f})",
        f"({per_episode('default', 'tabular_joint'):.1f} imitations per episode against "
        f"{per_episode('default', 'tabular_handcoded'):.1f})",
        f"({per_episode('default', 'neural_joint'):.1f} against "
        f"{per_episode('default', 'neural_handcoded'):.1f})",
        f"{default_net[0]:+.1f} % ({default_net[1]:+.1f} % to {default_net[2]:+.1f} %)",
        f"the oracle is {bracket('per_episode', 'oracle')}",
        f"the joint table loses by {bracket('per_episode', 'tabular_joint')}",
        f"the network by {bracket('per_episode', 'neural_joint')}",
        f"imitating {per_episode('per_episode', 'neural_joint'):.2f} times per episode against the file's "
        f"{per_episode('per_episode', 'neural_handcoded'):.2f} and the oracle's "
        f"{per_episode('per_episode', 'oracle'):.2f}",
        f"({short['per_episode']:.1f} imitations short of the file, against {short['default']:.1f} under "
        f"`default`)",
        "the joint table is equivalent to the file within ±8 % "
        f"({comma('response', 'tabular_joint')}, its 90 %",
        f"over 30 seeds {comma('response', 'tabular_joint', SEEDS30)}, 90 %",
        f"the network ({comma('response', 'neural_joint')})",
        f"({per_episode('response', 'neural_joint'):.2f} times per episode against "
        f"{per_episode('response', 'neural_handcoded'):.2f}; the oracle "
        f"{per_episode('response', 'oracle'):.2f})",
        f"({component('response', 'neural_joint', 'repeated_state'):.2f} against "
        f"{component('response', 'neural_handcoded', 'repeated_state'):.2f})",
        f"copies {per_episode('aware', 'neural_joint'):.2f} times per episode, against "
        f"{per_episode('aware', 'neural_handcoded'):.2f} for the hand-coded file and "
        f"{per_episode('aware', 'oracle'):.2f} for the oracle",
        f"(correct answers {component('aware', 'neural_joint', 'correct_answer'):+.1f} per episode against "
        f"{component('aware', 'oracle', 'correct_answer'):+.1f}",
        f"its reward, {learner('aware', 'neural_joint')['mean']:.2f}, is above the oracle's "
        f"{learner('aware', 'oracle')['mean']:.2f}",
        "("
        + ", ".join(f"{gain(r, 'oracle')[0]:+.0f} %" for r in ("individual", "previous", "aware"))
        + " over hand-coded)",
        f"({per_episode('individual', 'neural_joint'):.2f} imitations per episode against the oracle's "
        f"{per_episode('individual', 'oracle'):.2f})",
        f"({per_episode('previous', 'neural_joint'):.2f} against {per_episode('previous', 'oracle'):.2f})",
        f"({default_net[0]:+.1f} % against {gain('default', 'tabular_joint')[0]:+.1f} %)",
        f"(hand-coded {learner('default', 'neural_handcoded')['mean']:.2f} against the table's "
        f"{learner('default', 'tabular_handcoded')['mean']:.2f} under `default`)",
        f"({per_episode('default', 'neural_handcoded', 'correct_answers'):.1f} correct answers against "
        f"{per_episode('default', 'tabular_handcoded', 'correct_answers'):.1f})",
    ]


@pytest.mark.parametrize("figure", _support_figures())
def test_what_the_study_tables_support_says_only_what_study_json_shows(figure: str) -> None:
    assert figure in _prose("## What the tables support", "The default reading stays as argued")


@pytest.mark.parametrize(
    ("shown", "reading", "learner"),
    [
        ("(the joint table {}, the network {};", "default", ("tabular_joint", "neural_joint")),
        ("the oracle is {} above the file", "default", ("oracle",)),
        (
            "(`individual`: the table {}, {} to {}; the network {})",
            "individual",
            ("tabular_joint", "tabular_joint.interval", "neural_joint"),
        ),
        (
            "(`aware`) the network wins ({}), and the joint table's {} is",
            "aware",
            ("neural_joint", "tabular_joint"),
        ),
        ("the network wins ({}); with a new user", "previous", ("neural_joint",)),
        ("it loses ({}, the network {})", "per_episode", ("tabular_joint", "neural_joint")),
    ],
)
def test_the_readmes_rounded_study_figures_are_study_json(
    shown: str, reading: str, learner: tuple[str, ...]
) -> None:
    """The README's prose rounds the gains over hand-coded to whole percents; each is study.json's."""
    gains = STUDY["readings"][reading]["gains"]
    figures: list[str] = []
    for name in learner:  # a learner's gain, or with `.interval` its interval's two ends
        gain = gains[name.removesuffix(".interval")]["vs_handcoded"]
        ends = gain["interval"] if name.endswith(".interval") else [gain["value"]]
        figures += [f"{end:+.0f} %" for end in ends]
    assert shown.format(*figures) in " ".join(STUDY_DOC.split())


def _table_lines(text: str, header: str) -> list[str]:
    """The table under the line `header` of a markdown text, its header and rows."""
    lines = text.splitlines()
    start = lines.index(header)
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append(line)
    return rows


@pytest.mark.parametrize("key", ["conformity", "expressiveness"])
def test_the_study_docs_sweep_tables_are_the_sweeps_report(key: str) -> None:
    """docs/study.md's sweep tables are the ones docs/study/sweep/study.md was written with, from its JSON."""
    header = next(
        line for line in SWEEP_DOC.splitlines() if line.startswith(f"| env.sim_settings.users.{key} |")
    )
    generated = _table_lines(SWEEP_DOC, header)
    assert len(generated) == 2 + {"conformity": 6, "expressiveness": 3}[key]
    assert _table_lines(STUDY_DOC, header) == generated


def test_what_the_sweep_shows_is_its_json() -> None:
    readings = SWEEP["readings"]

    def gain(point: str, learner: str, vs: str = "vs_handcoded") -> dict[str, Any]:
        found: dict[str, Any] = readings[f"default~{point}"]["gains"][learner][vs]
        return found

    text = _prose("What it shows:", "## Which of `aware`'s changes")
    figures = [
        f"falls from {gain('conformity0', 'tabular_joint')['value']:+.1f} % at c = 0",
        f"to {gain('conformity2', 'tabular_joint')['value']:+.1f} % at c = 1",
        f"from {gain('conformity0', 'tabular_factored')['value']:+.1f} % at c = 0",
        f"The oracle is {gain('conformity0', 'oracle')['value']:+.1f} % above the file at c = 0",
        f"is {gain('expressiveness2', 'tabular_joint')['value']:+.1f} % to "
        f"{gain('expressiveness1', 'tabular_joint')['value']:+.1f} %",
        f"(+{gain('conformity0', 'tabular_population')['value']:.1f} % over the file)",
        "({:+.1f} %, {:+.1f} to {:+.1f})".format(
            gain("conformity3", "tabular_population")["value"],
            *gain("conformity3", "tabular_population")["interval"],
        ),
    ]
    for figure in figures:
        assert figure in text, figure
    assert gain("conformity2", "oracle")["value"] == 0.0  # "exactly the file at c = 1"
    for point in ("conformity3", "conformity1", "conformity4", "conformity5", "conformity2"):  # c >= 0.2
        for learner in ("tabular_joint", "tabular_factored"):
            assert gain(point, learner)["interval"][1] < 0.0, (point, learner)
    crossing = re.search(r"tabular_factored: ([0-9.]+) \(", SWEEP_DOC)
    assert crossing is not None and f"crosses at c = {crossing.group(1)}" in text
    network = [gain(f"conformity{i}", "neural_joint") for i in (0, 1, 2)]  # c = 0, 0.4, 1
    assert [readings[f"default~conformity{i}"]["varied"]["value"] for i in (0, 1, 2)] == [
        [0, 0],
        [0.4, 0.4],
        [1, 1],
    ]
    for found in network:  # each as the prose gives it, "+x % (lo to hi)" or "(+x %, lo to hi)"
        low, high = found["interval"]
        value = f"{found['value']:+.1f}"
        assert (
            f"{value} % ({low:+.1f} to {high:+.1f})" in text
            or f"{value} %, {low:+.1f} to {high:+.1f}" in text
        )
    assert network[0]["interval"][0] > 0.0 > network[2]["interval"][1]  # wins at 0, loses at 1
    assert network[1]["interval"][0] < 0.0 < network[1]["interval"][1]  # "ties at c = 0.4"
    neural = re.search(r"neural_joint \(on its 3 points\): ([0-9.]+) \(([0-9.]+) to ([0-9.]+);", SWEEP_DOC)
    assert neural is not None
    assert (
        f"its mean gain crosses zero at c = {neural.group(1)} ({neural.group(2)} to {neural.group(3)}, the "
        "95 % interval of the seeds' bootstrap, on three points only)" in text
    )
    assert "tabular_joint: does not cross zero in this range" in SWEEP_DOC


@pytest.mark.slow
def test_the_population_gestures_are_the_file_from_conformity_0_4() -> None:
    """The sweep's reason for running the population baseline on four values only: its gestures' agreement
    with the file at c = 0, 0.2 and 0.4 and at the three expressivenesses, as docs/study.md gives it."""
    text = _prose("The population-fixed gestures are the file's, for all 80 acts", "The values of c")
    file = gesture_file(QuizEnv().domain, ROOT / "configs" / "baselines" / "quiz_handcoded_gestures.yaml")
    cases = [("conformity", c, agree) for c, agree in ((0, 32), (0.2, 58), (0.4, 80))]
    cases += [("expressiveness", e, 80) for e in (0.6, 0.775, 0.95)]  # at the default conformity
    for key, value, agree in cases:
        env = QuizEnv(sim_settings={"users": {key: [value, value]}})
        found = sum(a == b for a, b in zip(population_gestures(env.simulator), file, strict=True))
        assert found == agree, (key, value)
    assert "They agree with it on 58 acts at c = 0.2 and 32 at c = 0" in text


SENSITIVITY = json.loads((ROOT / "docs" / "study" / "sensitivity" / "study.json").read_text(encoding="utf-8"))


def test_the_study_docs_sensitivity_check_is_its_json() -> None:
    """The sensitivity check's table, row for row, and what the text draws from it."""
    rows = _rows("| setting (5 seeds x 10,000 episodes) |")
    points = SENSITIVITY["readings"].values()
    expected = {}
    for point in points:
        learners, gains = point["learners"], point["gains"]["tabular_joint"]
        name = f"{point['varied']['key'].rsplit('.', 1)[-1]} = {json.dumps(point['varied']['value'])}"
        expected[name] = [
            *(
                _mean(learners[k])
                for k in ("tabular_joint", "tabular_verbal_only", "tabular_handcoded", "oracle")
            ),
            _interval(gains["vs_handcoded"]),
            _interval(gains["vs_verbal_only"]),
        ]
    assert rows == expected
    text = _prose("**No setting closes the gap.**", "## The same on the network")
    joint = [point["gains"]["tabular_joint"]["vs_handcoded"] for point in points]
    assert (
        f"between {max(g['value'] for g in joint):+.1f} % and {min(g['value'] for g in joint):+.1f} %" in text
    )
    assert all(g["interval"][1] < 0.0 for g in joint)  # "each interval below zero"
    best = {
        learner: max(point["learners"][learner]["mean"] for point in points)
        for learner in ("tabular_joint", "tabular_verbal_only", "tabular_handcoded")
    }
    defaults = SENSITIVITY["readings"]["default~alpha_scale1"]["learners"]
    assert best["tabular_handcoded"] == defaults["tabular_handcoded"]["mean"]  # "best at the defaults"
    assert f"the joint table {best['tabular_joint']:.2f} at `alpha_scale = 300`" in text
    assert f"verbal-only {best['tabular_verbal_only']:.2f} at `alpha_scale = 30`" in text
    over_handcoded = 100 * (best["tabular_joint"] / best["tabular_handcoded"] - 1)
    over_verbal = 100 * (best["tabular_joint"] / best["tabular_verbal_only"] - 1)
    assert (
        f"table is {over_handcoded:+.1f} % below hand-coded and {over_verbal:+.1f} % above verbal-only"
        in text
    )


def _budget_rows(track: dict[str, Any]) -> dict[str, list[str]]:
    """A budget's table as docs/study.md shows its trajectory: every other point and the last, each learner's
    mean reward and the joint table's gain over hand-coded."""
    means, joint = track["mean_reward"], track["gain_vs_handcoded"]["tabular_joint"]
    return {
        f"{track['episodes'][i]:,}": [
            *(f"{means[k][i]:.2f}" for k in ("tabular_joint", "tabular_verbal_only", "tabular_handcoded")),
            _interval({"value": joint["value"][i], "interval": joint["interval"][i]}),
        ]
        for i in [*range(0, len(track["episodes"]), 2), len(track["episodes"]) - 1]
    }


def test_the_constant_alpha_budget_is_its_json_and_the_schedules_on_its_seeds() -> None:
    """Its table (every other point and the last), its end against the 1 / n schedule's budget on the same
    five seeds, seed by seed, and its slope, as docs/study.md gives them."""
    reading = BUDGET_CONSTANT["readings"]["default~alpha_schedule0"]
    track = reading["trajectory"]
    joint = track["gain_vs_handcoded"]["tabular_joint"]
    assert _rows("| episodes (5 seeds, alpha = 0.1) |", begins="| ") == _budget_rows(track)
    text = _prose("**The gap is not the vanishing step size's.**", "## The same on the network")
    end = reading["gains"]["tabular_joint"]["vs_handcoded"]
    assert end["verdict"] == "lower" and f"ends {_interval(end)} below hand-coded" in text
    schedule = BUDGET["readings"]["default"]["learners"]
    assert BUDGET_CONSTANT["plan"]["seeds"] == BUDGET["plan"]["seeds"][:5] == [0, 1, 2, 3, 4]
    first = {k: np.array(schedule[k]["seeds"][:5]) for k in ("tabular_joint", "tabular_handcoded")}
    same = compare(first["tabular_joint"], first["tabular_handcoded"])
    assert f"the 1 / n schedule's budget ends {_interval(same)}" in text
    for learner, said in (
        ("tabular_joint", "the joint table"),
        ("tabular_handcoded", "the hand-coded learner"),
    ):
        found = paired_difference(np.array(reading["learners"][learner]["seeds"]), first[learner])
        low, high = found["difference_interval"]
        assert f"{said} {-found['difference']:.2f} below" in text and f"({low:+.2f} to {high:+.2f})" in text
        assert low < 0.0 < high  # "neither distinguished"
    slope = joint["slope"]
    assert slope["interval"][0] < 0.0 < slope["interval"][1]
    assert f"+{slope['value']:.1f} points per tenfold episodes ({slope['interval'][0]:+.1f} to" in text
    later = joint["value"][2:]
    assert f"between {min(later):+.1f} % and {max(later):+.1f} %" in text
    assert all(interval[1] < 0.0 for interval in joint["interval"][2:])


def test_the_widened_sensitivity_check_is_its_json() -> None:
    """Its table, row for row; every setting's joint table below hand-coded after Holm; the decaying epsilon's
    means beside the defaults' (the first check's same seeds)."""
    rows = _rows("| setting, widened (5 seeds x 10,000 episodes) |")
    wide = {}
    for point in SENSITIVITY_WIDE["readings"].values():
        learners, gains = point["learners"], point["gains"]["tabular_joint"]
        name = f"{point['varied']['key'].rsplit('.', 1)[-1]} = {json.dumps(point['varied']['value'])}"
        wide[name] = [
            *(
                _mean(learners[k])
                for k in ("tabular_joint", "tabular_verbal_only", "tabular_handcoded", "oracle")
            ),
            _interval(gains["vs_handcoded"]),
            _interval(gains["vs_verbal_only"]),
        ]
        assert gains["vs_handcoded"]["verdict"] == "lower", name
    assert rows == wide
    text = _prose("**No setting closes the gap either.**", "## Is the table's gap slow learning?")
    decaying = SENSITIVITY_WIDE["readings"]["default~epsilon_decay0"]["learners"]
    defaults = SENSITIVITY["readings"]["default~alpha_scale1"]["learners"]
    assert SENSITIVITY_WIDE["plan"]["seeds"] == SENSITIVITY["plan"]["seeds"]
    for learner in ("tabular_joint", "tabular_handcoded"):
        assert f"{decaying[learner]['mean']:.2f} against {defaults[learner]['mean']:.2f}" in text, learner
    gap = SENSITIVITY["readings"]["default~alpha_scale1"]["gains"]["tabular_joint"]["vs_handcoded"]
    assert f"against {_interval(gap)}" in text
    assert _apart(
        gap, SENSITIVITY_WIDE["readings"]["default~epsilon_decay0"]["gains"]["tabular_joint"]["vs_handcoded"]
    )


def test_the_study_docs_learning_budget_is_its_json() -> None:
    """The learning budget's table (every other point of its trajectory, and the last), what the text draws
    from it, and the README's clause."""
    reading = BUDGET["readings"]["default"]
    track, gains = reading["trajectory"], reading["gains"]["tabular_joint"]
    means, joint = track["mean_reward"], track["gain_vs_handcoded"]["tabular_joint"]
    assert _rows("| episodes (10 seeds) |", begins="| ") == _budget_rows(track)
    assert joint["value"][-1] == gains["vs_handcoded"]["value"]  # the last point is the study's own gain
    text = _prose("**Not shown to have stopped moving.**", "## The same on the network")
    later = joint["value"][2:]
    first = f"{track['episodes'][2]:,}"
    assert f"From {first} episodes on" in text
    assert f"between {min(later):+.1f} % and {max(later):+.1f} %" in text
    assert all(interval[1] < 0.0 for interval in joint["interval"][2:])  # "every interval below zero"
    assert f"at 100,000 episodes it is {_interval(gains['vs_handcoded'])}" in text
    for name, label in (
        ("tabular_joint", "the joint table"),
        ("tabular_handcoded", "hand-coded"),
        ("tabular_verbal_only", "verbal-only"),
    ):
        assert f"{label} goes from" in text or f"{label} from" in text
        assert f"from {means[name][2]:.2f} to {means[name][-1]:.2f}" in text
    assert f"over verbal-only: {_interval(gains['vs_verbal_only'])} at the end" in text
    low, high = gains["vs_handcoded"]["interval"]
    clause = (
        f"nor do ten times the episodes ({gains['vs_handcoded']['value']:+.1f} %, {low:+.1f} % to "
        f"{high:+.1f} %, after 100,000)"
    )
    assert clause in " ".join(STUDY_DOC.split())


def test_the_readmes_sweep_sentence_is_the_sweeps_and_sensitivitys_json() -> None:
    text = " ".join(STUDY_DOC.split())
    sweep = SWEEP["readings"]
    tie = sweep["default~conformity0"]["gains"]["tabular_joint"]["vs_handcoded"]
    full = sweep["default~conformity2"]["gains"]["tabular_joint"]["vs_handcoded"]
    assert sweep["default~conformity2"]["varied"]["value"] == [1, 1]
    low, high = tie["interval"]
    assert (
        f"not distinguished from the file at c = 0 ({tie['value']:+.1f} %, {low:+.1f} % to {high:+.1f} %), "
        f"{full['value']:+.1f} %" in text
    )
    assert all(
        point["gains"]["tabular_joint"]["vs_handcoded"]["value"] < 0.0
        for name, point in sweep.items()
        if "conformity" in name
    )  # "never crosses zero"
    network = [
        sweep[f"default~conformity{i}"]["gains"]["neural_joint"]["vs_handcoded"]["value"] for i in (0, 2)
    ]
    crossing = re.search(r"neural_joint \(on its 3 points\): ([0-9.]+) \(", SWEEP_DOC)
    assert crossing is not None
    assert (
        f"the network's crosses it at c = {crossing.group(1)} ({network[0]:+.1f} % at c = 0, "
        f"{network[1]:+.1f} % at c = 1," in text
    )
    gains = [
        p["gains"]["tabular_joint"]["vs_handcoded"]["value"]
        for study in (SENSITIVITY, SENSITIVITY_WIDE)
        for p in study["readings"].values()
    ]
    assert f"closes the gap ({max(gains):+.1f} % to {min(gains):+.1f} %)" in text


FACTORIAL = json.loads((ROOT / "docs" / "study" / "factorial" / "study.json").read_text(encoding="utf-8"))
FACTORIAL_DOC = (ROOT / "docs" / "study" / "factorial" / "study.md").read_text(encoding="utf-8")
CORNERS = {
    "default~domain0~imitation0~users0": "default",
    "default~domain0~imitation1~users0": "previous",
    "default~domain0~imitation0~users1": "per_episode",
    "default~domain1~imitation1~users1": "aware",
}
"""The factorial's cells that are readings of the study."""


@pytest.mark.parametrize("cell", CORNERS)
def test_the_factorials_cells_that_are_readings_are_the_readings_runs(cell: str) -> None:
    """Same experiments, seeds and code, so the same runs: every learner's every figure, seed by seed."""
    found = FACTORIAL["readings"][cell]["learners"]
    published = STUDY["readings"][CORNERS[cell]]["learners"]
    for learner, measured in found.items():
        assert measured == published[learner], (cell, learner)


def test_the_study_docs_factorial_is_its_json() -> None:
    """The gains table and main effects are the factorial's report; the rewards table and the prose its
    JSON."""
    header = next(line for line in FACTORIAL_DOC.splitlines() if line.startswith("| env.domain |"))
    assert _table_lines(STUDY_DOC, header) == _table_lines(FACTORIAL_DOC, header)
    effects = [
        line
        for line in FACTORIAL_DOC.splitlines()
        if line.startswith("- ") and ": domain " in line and "Holm p" not in line
    ]
    assert len(effects) == 2 and all(line in STUDY_DOC.splitlines() for line in effects)
    cells = {
        tuple(part["varied"]["settings"].values()): part
        for part in FACTORIAL["readings"].values()
        if "env.domain" in part["varied"]["settings"]
    }  # (domain, imitation, users)
    expected = ["| env.domain | env.reading.imitation | env.users | hand-coded | joint (table) | oracle |"]
    expected.append("|---|---|---|---|---|---|")
    for (domain, imitation, users), part in cells.items():
        shown = [_mean(part["learners"][k]) for k in ("tabular_handcoded", "tabular_joint", "oracle")]
        expected.append(
            f"| `{domain.rsplit('/', 1)[-1]}` | {imitation} | {users} | " + " | ".join(shown) + " |"
        )
    assert _table_lines(STUDY_DOC, expected[0]) == expected

    quiz, aware = "../domains/quiz.yaml", "../domains/quiz_gesture_aware.yaml"

    def gain(domain: str, imitation: str, users: str) -> dict[str, Any]:
        found: dict[str, Any] = cells[(domain, imitation, users)]["gains"]["tabular_joint"]["vs_handcoded"]
        return found

    def mean(domain: str, imitation: str, users: str, learner: str) -> float:
        return float(cells[(domain, imitation, users)]["learners"][learner]["mean"])

    text = _prose(
        "**The +1 for copying the previous gesture carries the gain.**", "## Is any learner favoured"
    )
    effect = {
        key.rsplit(".", 1)[-1]: [
            float(np.mean([gain(*c)["value"] for c in cells if c[i] == value])) for value in values
        ]
        for i, (key, values) in enumerate(
            (
                ("domain", (quiz, aware)),
                ("imitation", ("reply", "previous")),
                ("users", ("fixed", "per_episode")),
            )
        )
    }
    assert (
        f"from {effect['imitation'][0]:+.1f} % (the +1 for the reply) to {effect['imitation'][1]:+.1f} %"
        in text
    )
    moved = {key: values[1] - values[0] for key, values in effect.items()}
    assert f"{moved['imitation']:.1f} points" in text
    assert f"the gesture in the state moves it by {moved['domain']:+.1f} points" in text
    assert f"a new user every episode by {moved['users']:+.1f}." in text
    assert max(abs(moved["domain"]), abs(moved["users"])) < moved["imitation"]  # "carries the gain"
    # The gesture in the state, with the +1 for the reply: apart with fixed users, overlapping with new ones.
    for users, said in (("fixed", "the intervals apart"), ("per_episode", "the intervals overlapping")):
        with_it, without = gain(aware, "reply", users), gain(quiz, "reply", users)
        assert f"{with_it['value']:+.1f} %" in text and f"{without['value']:+.1f} % without" in text
        assert _apart(with_it, without) == (said == "the intervals apart"), users
        assert with_it["value"] < without["value"]  # "costs the table against the file"
    for users in ("fixed", "per_episode"):  # with the +1 for a copy: the gain rises, the intervals apart
        low, high = gain(quiz, "previous", users), gain(aware, "previous", users)
        assert f"from {low['value']:+.1f} % to {high['value']:+.1f} %" in text
        assert high["value"] > low["value"] and _apart(low, high), users
    # A new user every episode: every pair of cells overlaps, and one is reversed.
    pairs = [
        (gain(d, i, "fixed"), gain(d, i, "per_episode")) for d in (quiz, aware) for i in ("reply", "previous")
    ]
    assert not any(_apart(a, b) for a, b in pairs)
    assert sum(b["value"] > a["value"] for a, b in pairs) == 1
    assert (
        f"main effect is {effect['users'][0]:+.1f} % with fixed users and {effect['users'][1]:+.1f} %" in text
    )
    assert f"`aware`'s {_interval(gain(aware, 'previous', 'per_episode'))}" in text
    assert _interval(gain(aware, "previous", "fixed")) in text
    # The small base under previous.
    rates = {
        imitation: [
            cells[c]["learners"]["tabular_handcoded"]["imitation_rate"] for c in cells if c[1] == imitation
        ]
        for imitation in ("reply", "previous")
    }
    assert (
        f"an imitation rate of {min(rates['previous']):.2f} to {max(rates['previous']):.2f}, against "
        f"{min(rates['reply']):.2f} to {max(rates['reply']):.2f} for the reply" in text
    )
    for domain in (quiz, aware):
        for learner in ("tabular_handcoded", "tabular_joint"):
            before, after = (
                mean(domain, "reply", "fixed", learner),
                mean(domain, "previous", "fixed", learner),
            )
            assert f"{before:.2f} to {after:.2f}" in text and after < before, (domain, learner)
    ahead = mean(aware, "previous", "fixed", "tabular_joint") - mean(
        aware, "previous", "fixed", "tabular_handcoded"
    )
    assert (
        f"the table is {ahead:.2f} above the file in reward, which is the "
        f"{gain(aware, 'previous', 'fixed')['value']:+.1f} %" in text
    )
    for _, imitation, users in cells:  # "every learner's reward is lower with the gesture in the state"
        for learner in ("tabular_handcoded", "tabular_joint", "oracle"):
            assert mean(aware, imitation, users, learner) < mean(quiz, imitation, users, learner)


def test_the_readmes_factorial_sentence_is_the_factorials_json() -> None:
    cells = [part for part in FACTORIAL["readings"].values() if "env.domain" in part["varied"]["settings"]]
    assert len(cells) == 8

    def effect(imitation: str) -> float:
        return float(
            np.mean(
                [
                    part["gains"]["tabular_joint"]["vs_handcoded"]["value"]
                    for part in cells
                    if part["varied"]["settings"]["env.reading.imitation"] == imitation
                ]
            )
        )

    shown = f"{effect('reply'):+.1f} % with the +1 for the reply, {effect('previous'):+.1f} % for a copy"
    assert shown in " ".join(STUDY_DOC.split())


def test_the_individual_by_previous_grid_is_its_runs_and_its_json() -> None:
    """Its cells with conventional preferences are the factorial's runs, its (individual, reply) cell the
    `individual` reading's; its tables are its report and JSON, and its prose its figures."""
    readings = FACTORIAL["readings"]
    same = {
        "default~preferences0~imitation0": readings["default~domain0~imitation0~users0"],
        "default~preferences0~imitation1": readings["default~domain0~imitation1~users0"],
        "default~preferences1~imitation0": STUDY["readings"]["individual"],
    }
    for cell, other in same.items():
        for learner, measured in readings[cell]["learners"].items():
            assert measured == other["learners"][learner], (cell, learner)
    header = next(
        line for line in FACTORIAL_DOC.splitlines() if line.startswith("| env.reading.preferences |")
    )
    assert _table_lines(STUDY_DOC, header) == _table_lines(FACTORIAL_DOC, header)
    effects = [
        line
        for line in FACTORIAL_DOC.splitlines()
        if line.startswith("- ") and ": preferences " in line and "Holm p" not in line
    ]
    assert len(effects) == 2 and all(line in STUDY_DOC.splitlines() for line in effects)
    cells = {
        tuple(part["varied"]["settings"].values()): part
        for part in readings.values()
        if "env.reading.preferences" in part["varied"]["settings"]
    }
    expected = ["| env.reading.preferences | env.reading.imitation | hand-coded | joint (table) | oracle |"]
    expected.append("|---|---|---|---|---|")
    for (preferences, imitation), part in cells.items():
        shown = [_mean(part["learners"][k]) for k in ("tabular_handcoded", "tabular_joint", "oracle")]
        expected.append(f"| {preferences} | {imitation} | " + " | ".join(shown) + " |")
    assert _table_lines(STUDY_DOC, expected[0]) == expected

    def gain(preferences: str, imitation: str) -> dict[str, Any]:
        found: dict[str, Any] = cells[(preferences, imitation)]["gains"]["tabular_joint"]["vs_handcoded"]
        return found

    text = _prose("**With the +1 for the reply, the users' own", "## Is any learner favoured")
    reply = gain("conventional", "reply"), gain("individual", "reply")
    copy = gain("conventional", "previous"), gain("individual", "previous")
    assert f"({reply[0]['value']:+.1f} % to {reply[1]['value']:+.1f} %, the intervals apart)" in text
    assert _apart(*reply) and reply[0]["value"] < 0.0 < reply[1]["value"]
    assert f"{copy[0]['value']:+.1f} % with conventional preferences, {copy[1]['value']:+.1f} % with" in text
    assert not _apart(*copy)
    handcoded = [
        cells[(p, "previous")]["learners"]["tabular_handcoded"]["mean"]
        for p in ("conventional", "individual")
    ]
    assert "({:.2f} and {:.2f})".format(*handcoded) in text
    assert f"with a copy ({copy[1]['value']:+.1f} %) gain no more on average than" in text
    assert f"alone ({reply[1]['value']:+.1f} %), the intervals overlapping" in text and not _apart(
        copy[1], reply[1]
    )


REPRODUCE_DOC = (ROOT / "docs" / "reproduce.md").read_text(encoding="utf-8")
REPRODUCE_ROWS = ("joint", "verbal_only", "handcoded")
"""The order of docs/reproduce.md's rows: the joint learner, then the two baselines."""


def _doc_table(text: str, header: str) -> list[list[str]]:
    """The cells of the rows of a markdown table whose header line begins with `header`."""
    first = next(line for line in text.splitlines() if line.startswith(header))
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in _table_lines(text, first)[2:]]


@pytest.mark.parametrize(("kind", "prefix"), [("tabular", "| learner |"), ("neural", "| neural learner |")])
def test_the_reproduction_docs_tables_are_their_results_json(kind: str, prefix: str) -> None:
    """docs/reproduce.md's tables of Figure 2's learners and gains are the results.json that made them, to the
    digit shown: reward with its interval, the per-episode counts, the two gains with their intervals."""
    results = REPRODUCED[kind]
    rows = _doc_table(REPRODUCE_DOC, f"{prefix} mean reward |")
    assert len(rows) == len(REPRODUCE_ROWS)
    for cells, name in zip(rows, REPRODUCE_ROWS, strict=True):
        learner, each = results["learners"][name], results["learners"][name]["per_episode"]
        assert cells[1:] == [
            f"{learner['mean_last_1000']:.2f}",
            f"+- {learner['ci95']:.2f}",
            *(f"{each[key]:.2f}" for key in ("correct_answers", "rounds_completed", "imitations")),
            f"{each['repeated_states']:.2f}",
            f"{each['length']:.1f}",
        ], (kind, name)
    gains = _doc_table(REPRODUCE_DOC, "| joint learner's gain |" if kind == "tabular" else "| neural joint")
    for cells, baseline in zip(gains, ("verbal_only", "handcoded"), strict=True):
        gain = results[f"gain_vs_{baseline}"]
        low, high = gain["interval"]
        assert cells[1:] == [
            f"{gain['value']:+.1f} %",
            f"{low:+.1f} % to {high:+.1f} %",
            f"+{gain['paper']:.0f} %",
        ], (kind, baseline)


def test_the_reproduction_docs_components_are_the_tabular_results_json() -> None:
    rows = _doc_table(REPRODUCE_DOC, "| learner | correct answer |")
    learners = REPRODUCED["tabular"]["learners"]
    for cells, name in zip(rows, REPRODUCE_ROWS, strict=True):
        components = learners[name]["components"]
        expected = [
            "0"
            if components[key]["mean"] == 0
            else f"{components[key]['mean']:+.2f} ({100 * components[key]['share']:.0f} %)"
            for key in ("correct_answer", "terminal", "repeated_state", "imitation")
        ]
        assert cells[1:] == expected, name


def test_the_reproduction_docs_prose_is_its_results_json() -> None:
    text = " ".join(REPRODUCE_DOC.split())
    tabular, neural = (REPRODUCED[kind]["learners"] for kind in ("tabular", "neural"))
    imitations = {
        kind: {name: learners[name]["per_episode"]["imitations"] for name in REPRODUCE_ROWS}
        for kind, learners in (("tabular", tabular), ("neural", neural))
    }
    assert (
        f"({imitations['neural']['joint']:.1f} imitations per dialogue against the table's "
        f"{imitations['tabular']['joint']:.1f}; the hand-coded baseline makes "
        f"{imitations['neural']['handcoded']:.1f})" in text
    )
    handcoded = REPRODUCED["neural"]["gain_vs_handcoded"]["value"]
    table = REPRODUCED["tabular"]["gain_vs_handcoded"]["value"]
    assert f"({handcoded:+.1f} %, where the table stays {-table:.0f} % below)" in text


def test_the_neural_docs_results_are_the_studys_default_reading() -> None:
    """docs/neural.md's results paragraph: both joint learners' rewards, per seed, their differences and
    imitations, from study.json's `default` reading."""
    text = " ".join((ROOT / "docs" / "neural.md").read_text(encoding="utf-8").split())
    learners = STUDY["readings"]["default"]["learners"]
    neural, table = learners["neural_joint"], learners["tabular_joint"]
    for name, learner in (
        ("the factored neural joint learner", neural),
        ("the tabular joint learner", table),
    ):
        seeds = ", ".join(f"{seed:.1f}" for seed in learner["seeds"])
        assert (
            f"{name} {_mean(learner)} (per seed {seeds}" in text
            or f"{name} {_mean(learner)} ({seeds})" in text
        )
    differences = ", ".join(f"{a - b:+.1f}" for a, b in zip(neural["seeds"], table["seeds"], strict=True))
    assert f"neural minus tabular {differences}: ahead on every seed" in text
    assert all(a > b for a, b in zip(neural["seeds"], table["seeds"], strict=True))
    imitations = [learner["per_episode"]["imitations"] for learner in (neural, table)]
    assert f"({imitations[0]:.1f} per dialogue against {imitations[1]:.1f})" in text


def test_the_learning_docs_alpha_schedule_figures_are_the_reproduction() -> None:
    """docs/learning.md's per-(s, a) counting figures are the tabular reproduction's (its default
    schedule)."""
    text = " ".join((ROOT / "docs" / "learning.md").read_text(encoding="utf-8").split())
    tabular = REPRODUCED["tabular"]
    rows = [tabular["learners"][name] for name in REPRODUCE_ROWS]
    means = ", ".join(_mean({"mean": row["mean_last_1000"], "ci95": row["ci95"]}) for row in rows)
    assert f"per (s, a), {means}" in text
    gains = [tabular[f"gain_vs_{baseline}"]["value"] for baseline in ("verbal_only", "handcoded")]
    assert f"({gains[0]:+.0f} % / {gains[1]:+.0f} % per (s, a)" in text


def test_the_study_docs_say_which_ratios_hold_the_papers() -> None:
    """ "Only `previous` and `aware` hold 1.18, on both learners; their intervals overlap": the readings whose
    hand-coded / verbal-only interval holds 1.27 / 1.08, on the table and on the network, and the overlap."""
    assert "Only `previous` and `aware` hold 1.18, on both learners; their intervals overlap" in _prose(
        "**Consistency: hand-coded / verbal-only.**", "## A fair baseline"
    )
    paper = 1.27 / 1.08
    assert f"{paper:.2f}" == "1.18"
    for kind in ("tabular", "neural"):
        ratios = {name: r["ratio_interval"][kind] for name, r in STUDY["readings"].items()}
        holding = {
            name for name, ratio in ratios.items() if ratio["interval"][0] <= paper <= ratio["interval"][1]
        }
        assert holding == {"previous", "aware"}, kind
        assert not _apart(ratios["previous"], ratios["aware"]), kind


def test_thirty_seeds_begin_with_the_published_ten() -> None:
    """The 30-seed studies' seeds 0-9 are the published study's runs again: every learner's per-seed means are
    study.json's, to the digit, whether its runs were made anew or copied from the factorial."""
    for name, reading in SEEDS30["readings"].items():
        assert SEEDS30["plan"]["seeds"] == list(range(30))
        published = STUDY["readings"][name]["learners"]
        for learner, measured in reading["learners"].items():
            assert len(measured["seeds"]) == 30, (name, learner)
            assert measured["seeds"][:10] == published[learner]["seeds"], (name, learner)


def test_the_study_docs_do_not_rank_per_episode_against_default() -> None:
    """ "by means below `default`'s but with intervals that overlap them": so on both kinds of learner."""
    assert "by means below `default`'s but with intervals that overlap them" in " ".join(STUDY_DOC.split())
    for learner in ("tabular_joint", "neural_joint"):
        gains = [
            STUDY["readings"][name]["gains"][learner]["vs_handcoded"] for name in ("per_episode", "default")
        ]
        assert gains[0]["value"] < gains[1]["value"], learner
        assert not _apart(*gains), learner


def test_the_study_docs_rank_the_two_tables_by_their_paired_test() -> None:
    """The joint table against the factored one, by the verdict of their own paired comparison in each reading
    (at 10 seeds, and `previous` at 30), as "What the factored table changes" states it."""
    verdicts = {
        name: reading["gains"]["tabular_joint"]["vs_factored"]["verdict"]
        for name, reading in STUDY["readings"].items()
    }
    assert verdicts == {
        "default": "equivalent",
        "individual": "higher",
        "response": "equivalent",
        "previous": "not distinguished",
        "per_episode": "not distinguished",
        "aware": "not distinguished",
    }
    assert SEEDS30["readings"]["previous"]["gains"]["tabular_joint"]["vs_factored"]["verdict"] == "equivalent"
    found = STUDY["readings"]["individual"]["gains"]["tabular_joint"]["vs_factored"]
    low, high = found["interval"]
    assert (
        "the two tables are ranked under `individual` only: the joint table earns "
        f"{found['value']:+.1f} % more ({low:+.1f} to {high:+.1f}, Holm p {found['p_holm']:.2g}, "
        f"{found['wins']} of {found['seeds']} seeds)" in " ".join(STUDY_DOC.split())
    )


def test_the_study_docs_thirty_seeds_are_their_json() -> None:
    """The 30-seed table (each reading at 10 seeds from study.json, at 30 from study/seeds30), what the text
    draws from it, and the README's two clauses."""
    rows = _doc_table(STUDY_DOC, "| reading | seeds |")
    expected = []
    for name in ("response", "previous"):
        for seeds, study in ((10, STUDY), (30, SEEDS30)):
            reading = study["readings"][name]
            learners, gains = reading["learners"], reading["gains"]
            population = "tabular_population" in learners
            ratio = reading["ratio_interval"]["tabular"]
            expected.append(
                [
                    f"`{name}`",
                    str(seeds),
                    *(
                        _mean(learners[f"tabular_{kind}"])
                        for kind in ("handcoded", "verbal_only", "joint", "factored")
                    ),
                    _mean(learners["tabular_population"]) if population else "",
                    _mean(learners["oracle"]),
                    _interval(gains["tabular_joint"]["vs_handcoded"], bold=True),
                    _interval(gains["tabular_factored"]["vs_handcoded"]),
                    _interval(gains["tabular_joint"]["vs_population"]) if population else "",
                    f"{ratio['value']:.2f} ({ratio['interval'][0]:.2f} to {ratio['interval'][1]:.2f})",
                ]
            )
    assert rows == expected
    text = _prose("What 30 seeds show:", "## Two meanings")
    thirty = SEEDS30["readings"]

    def said(name: str, learner: str, vs: str = "vs_handcoded", study: dict[str, Any] = SEEDS30) -> str:
        gain = study["readings"][name]["gains"][learner][vs]
        return f"{gain['value']:+.1f} % ({gain['interval'][0]:+.1f} to {gain['interval'][1]:+.1f})"

    intervals = {
        seeds: [
            study["readings"][name]["gains"]["tabular_joint"]["vs_handcoded"]["interval"]
            for name in ("response", "previous")
        ]
        for seeds, study in ((10, STUDY), (30, SEEDS30))
    }
    widths = {seeds: [high - low for low, high in found] for seeds, found in intervals.items()}
    for i, name in enumerate(("response", "previous")):
        low, high = intervals[30][i]
        assert low < 0.0 < high, name  # "each interval still holds zero"
        assert widths[30][i] < widths[10][i], name  # "and is narrower"
    assert (
        f"Under `response` the joint table's gain over hand-coded is {said('response', 'tabular_joint')}"
        in text
    )
    assert f"under `previous` {said('previous', 'tabular_joint')}" in text
    assert (
        f"({widths[10][0]:.1f} and {widths[10][1]:.1f} points wide at 10 seeds, "
        f"{widths[30][0]:.1f} and {widths[30][1]:.1f} at 30)" in text
    )
    assert (
        f"The factored table: {said('response', 'tabular_factored')} and "
        f"{said('previous', 'tabular_factored')}" in text
    )
    assert (
        f"{said('response', 'tabular_joint', 'vs_population')} against the population-fixed gestures" in text
    )
    population, oracle = (
        thirty["response"]["gains"][k]["vs_handcoded"]["value"] for k in ("tabular_population", "oracle")
    )
    assert f"which are {population:+.1f} % above the file (the oracle {oracle:+.1f} %)" in text
    ratios = {name: thirty[name]["ratio_interval"]["tabular"] for name in ("previous", "response")}
    aware = STUDY["readings"]["aware"]["ratio_interval"]["tabular"]
    for name, found in ratios.items():
        assert (
            f"{found['value']:.2f} ({found['interval'][0]:.2f} to {found['interval'][1]:.2f}) under `{name}`"
            in text
        )
    paper = 1.27 / 1.08
    assert ratios["previous"]["interval"][0] <= paper <= ratios["previous"]["interval"][1]
    assert not ratios["response"]["interval"][0] <= paper <= ratios["response"]["interval"][1]
    assert _apart(ratios["previous"], ratios["response"])  # "do not overlap"
    assert not _apart(aware, ratios["previous"])  # "overlaps aware's"
    assert (
        f"overlaps `aware`'s at 10 seeds ({aware['value']:.2f}, {aware['interval'][0]:.2f} to "
        f"{aware['interval'][1]:.2f})" in text
    )
    for name in ("response", "previous"):
        for learner, measured in thirty[name]["learners"].items():
            assert measured["mean"] > STUDY["readings"][name]["learners"][learner]["mean"], (name, learner)
    handcoded = [
        study["readings"][name]["learners"]["tabular_handcoded"]["mean"]
        for name in ("response", "previous")
        for study in (STUDY, SEEDS30)
    ]
    assert (
        f"(hand-coded {handcoded[0]:.2f} -> {handcoded[1]:.2f} under `response`, {handcoded[2]:.2f} -> "
        f"{handcoded[3]:.2f} under `previous`)" in text
    )
    brief = " ".join(STUDY_DOC.split())
    gain = thirty["response"]["gains"]["tabular_joint"]["vs_handcoded"]
    low, high = gain["interval"]
    assert f"+1.6 %; over 30 seeds the table {gain['value']:+.1f} %, {low:+.1f} % to {high:+.1f} %)" in brief
    gain = thirty["previous"]["gains"]["tabular_joint"]["vs_handcoded"]
    low, high = gain["tost"]["interval90"]
    assert f"over 30 ({gain['value']:+.1f} %, 90 % interval {low:+.1f} % to {high:+.1f} %)" in brief


def test_the_factored_tables_thirty_seed_gains_are_as_said() -> None:
    """ "a tie under `response` and under `previous` a small gain whose interval just clears zero, as at 10
    seeds"."""
    for study in (STUDY, SEEDS30):
        response, previous = (
            study["readings"][name]["gains"]["tabular_factored"]["vs_handcoded"]["interval"]
            for name in ("response", "previous")
        )
        assert response[0] < 0.0 < response[1]
        assert 0.0 < previous[0] < 1.0


def test_the_readme_is_a_front_page_whose_links_lead_somewhere() -> None:
    """At most 150 lines, and every file it (or a page of docs/) links to is there."""
    assert len(README.splitlines()) <= 150
    for page in [ROOT / "README.md", *(ROOT / "docs").glob("*.md")]:
        text = page.read_text(encoding="utf-8")
        for target in re.findall(r"\]\(([^)#:\s]+)(?:#[^)]*)?\)", text):
            assert (page.parent / target).exists(), f"{page.name} links to {target}, which is not there"


CLAIMS = [
    # (what docs/study.md says, in which study, reading, learner, comparison, the verdict it needs)
    ("under `response` it is equivalent to the file within ±8 %", "study", "response", "tabular_joint",
     "vs_handcoded", "equivalent"),
    ("(+1.6 %, -3.2 to +6.3)", "study", "response", "neural_joint", "vs_handcoded", "equivalent"),
    ("over 30 seeds -2.5 %, -6.2 to +1.0, 90 % -5.6 to +0.5", "seeds30", "response", "tabular_joint",
     "vs_handcoded", "equivalent"),
    ("it wins (`individual`: the table +19 %", "study", "individual", "tabular_joint", "vs_handcoded",
     "higher"),
    ("the network +43 %), but that reading", "study", "individual", "neural_joint", "vs_handcoded", "higher"),
    ("the joint table wins under `individual` (+15.3 %, +6.2 % to +24.8 %, Holm p 0.029)", "study",
     "individual", "tabular_joint", "vs_population", "higher"),
    ("loses under `response` (-14.2 %, -17.2 % to -11.8 %)", "study", "response", "tabular_joint",
     "vs_population", "lower"),
    ("the joint table's +20 % is not distinguished at 10 seeds", "study", "aware", "tabular_joint",
     "vs_handcoded", "not distinguished"),
    ("the factored table's +29.1 % (+10.5 to +52.7, Holm p 0.064)", "study", "aware", "tabular_factored",
     "vs_handcoded", "not distinguished"),
    ("is no longer distinguished (0.064)", "study", "aware", "tabular_factored", "vs_handcoded",
     "not distinguished"),
    ("beat the file by +23.0 % under `previous` (+3.66 in reward, Holm p 0.0026)", "study", "previous",
     "tabular_population", "vs_handcoded", "higher"),
    ("and +44.4 % under `aware` (+3.80, Holm p 0.001)", "study", "aware", "tabular_population",
     "vs_handcoded", "higher"),
    ("Under `previous` the joint table loses to them, -17.4 % (-21.9 to -13.8, Holm p 0.0001)", "study",
     "previous", "tabular_joint", "vs_population", "lower"),
    ("and so does the factored table (-14.0 %, Holm p 0.024)", "study", "previous", "tabular_factored",
     "vs_population", "lower"),
    ("its tie with the file was a weak file again", "seeds30", "previous", "tabular_joint", "vs_handcoded",
     "equivalent"),
    ("Under `aware` the joint table's -16.6 % (-27.0 to -4.7) is not distinguished after Holm (p 0.096)",
     "study", "aware", "tabular_joint", "vs_population", "not distinguished"),
    ("loses to the gestures searched for a copy (-17.4 %)", "study", "previous", "tabular_joint",
     "vs_population", "lower"),
    ("the network wins over the file, +21.4 % (+16.6 to +26.9)", "study", "previous", "neural_joint",
     "vs_handcoded", "higher"),
    ("the network (+44.1 %, +37.1 to +51.1) wins", "study", "aware", "neural_joint", "vs_handcoded",
     "higher"),
    ("the table is not distinguished from the file at 10 seeds (+1.6 %, -7.9 % to +10.3 %)", "study",
     "previous", "tabular_joint", "vs_handcoded", "not distinguished"),
    ("equivalent to it over 30 (+2.9 %, 90 % interval -1.5 % to +7.2 %)", "seeds30", "previous",
     "tabular_joint", "vs_handcoded", "equivalent"),
    ("the factored table +5.7 %, +0.4 to +12.8, Holm p 0.18", "study", "previous", "tabular_factored",
     "vs_handcoded", "not distinguished"),
    ("(`per_episode`) it loses (-29 %, the network -11 %)", "study", "per_episode", "tabular_joint",
     "vs_handcoded", "lower"),
    ("the network -11 %)", "study", "per_episode", "neural_joint", "vs_handcoded", "lower"),
    ("Under `default` learnt coordination loses to the hand-coded gestures (the joint table -24 %", "study",
     "default", "tabular_joint", "vs_handcoded", "lower"),
    ("the network -7 %;", "study", "default", "neural_joint", "vs_handcoded", "lower"),
    ("had found the table not distinguished from the file (-0.7 %, -14.3 % to +12.0 %)", "sweep",
     "default~conformity0", "tabular_joint", "vs_handcoded", "not distinguished"),
    ("which after Holm over the sweep's comparisons is not distinguished either, p 0.058", "sweep",
     "default~conformity0", "tabular_joint", "vs_population", "not distinguished"),
    ("The joint table still beats them by +15.3 % (+6.2 to +24.8)", "study", "individual", "tabular_joint",
     "vs_population", "higher"),
    ("The joint table tied with the file (-0.9 %)", "study", "response", "tabular_joint", "vs_handcoded",
     "equivalent"),
    ("but loses to this baseline by -14.2 % (-17.2 to -11.8)", "study", "response", "tabular_joint",
     "vs_population", "lower"),
    ("Its tie was a weak file", "study", "response", "tabular_joint", "vs_handcoded", "equivalent"),
    ("Both are ties over 30 seeds.", "seeds30", "response", "tabular_joint", "vs_handcoded", "equivalent"),
    ("Both are ties over 30 seeds.", "seeds30", "previous", "tabular_joint", "vs_handcoded", "equivalent"),
    ("equivalent to the file within ±8 % under both;", "seeds30", "response", "tabular_factored",
     "vs_handcoded", "equivalent"),
    ("equivalent to the file within ±8 % under both;", "seeds30", "previous", "tabular_factored",
     "vs_handcoded", "equivalent"),
    ("The fair baseline still beats the joint table under `response`", "seeds30", "response",
     "tabular_joint", "vs_population", "lower"),
    ("the population-fixed gestures beat the file there (+12.8 %, Holm p 0.023)", "sweep",
     "default~conformity0", "tabular_population", "vs_handcoded", "higher"),
    ("the joint table's -11.9 % (-19.9 to -5.3) below them is not distinguished after Holm", "sweep",
     "default~conformity0", "tabular_joint", "vs_population", "not distinguished"),
    ("from +1.3 % at c = 0, a tie by TOST (90 % interval -5.3 to +8.0)", "sweep", "default~conformity0",
     "tabular_factored", "vs_handcoded", "equivalent"),
    *(("From c = 0.2 on, both tables' intervals lie below zero: the file wins.", "sweep", f"default~{point}",
       table, "vs_handcoded", "lower")
      for point in ("conformity3", "conformity1", "conformity4", "conformity5", "conformity2")
      for table in ("tabular_joint", "tabular_factored")),
    ("network is +26.7 % (+19.8 to +35.3) at c = 0", "sweep", "default~conformity0", "neural_joint",
     "vs_handcoded", "higher"),
    ("is not distinguished from it at c = 0.4 (+3.7 %, -2.2 to +10.1)", "sweep", "default~conformity1",
     "neural_joint", "vs_handcoded", "not distinguished"),
    ("and loses at c = 1, -12.5 % (-15.2 to -10.3)", "sweep", "default~conformity2", "neural_joint",
     "vs_handcoded", "lower"),
    ("(the table is not distinguished from the file at c = 0)", "sweep", "default~conformity0",
     "tabular_joint", "vs_handcoded", "not distinguished"),
    ("it learns the users' own and wins, as the table does not", "sweep", "default~conformity0",
     "neural_joint", "vs_handcoded", "higher"),
    ("and the joint table wins, +19.4 % (the section above)", "study", "individual", "tabular_joint",
     "vs_handcoded", "higher"),
    ("the joint table beats the hand-coded gestures by +19 % (+14 % to +26 %)", "study", "individual",
     "tabular_joint", "vs_handcoded", "higher"),
    ("and the joint network beats them on the same network by +43 % (+36 % to +52 %)", "study", "individual",
     "neural_joint", "vs_handcoded", "higher"),
    ("the network recovers most of it (15.4 against 17.4) and still loses, -7.3 %", "study", "default",
     "neural_joint", "vs_handcoded", "lower"),
    ("the joint table loses by -29.2 % (-37.1 to -21.4)", "study", "per_episode", "tabular_joint",
     "vs_handcoded", "lower"),
    ("and the network by -11.2 % (-13.1 to -9.2)", "study", "per_episode", "neural_joint", "vs_handcoded",
     "lower"),
    ("the two tables are ranked under `individual` only", "study", "individual", "tabular_joint",
     "vs_factored", "higher"),
    ("They are equivalent within ±8 % under `default` and `response`", "study", "default", "tabular_joint",
     "vs_factored", "equivalent"),
    ("They are equivalent within ±8 % under `default` and `response`", "study", "response", "tabular_joint",
     "vs_factored", "equivalent"),
    ("(and under `previous` over 30 seeds)", "seeds30", "previous", "tabular_joint", "vs_factored",
     "equivalent"),
    ("The gap is not the vanishing step size's.", "budget_constant", "default~alpha_schedule0",
     "tabular_joint", "vs_handcoded", "lower"),
    ("Under `individual` the network beats its fair baseline", "study", "individual", "neural_joint",
     "vs_population", "higher"),
    ("Under `response` it loses to it", "study", "response", "neural_joint", "vs_population", "lower"),
    ("Under `previous` it is equivalent to it", "study", "previous", "neural_joint", "vs_population",
     "equivalent"),
    ("Under `aware` it beats it", "study", "aware", "neural_joint", "vs_population", "higher"),
    ("the network is equivalent to its own under `previous` (+1.9 %)", "study", "previous", "neural_joint",
     "vs_population", "equivalent"),
    ("and beats it under `aware` (+19.9 %)", "study", "aware", "neural_joint", "vs_population", "higher"),
    ("but it loses: over 10 seeds its interval lies below zero, Holm p 0.0003", "study", "default",
     "neural_joint", "vs_handcoded", "lower"),
    *(("at 0.6 and 0.7 it is equivalent to the file within ±8 % (TOST)", "sweep_fine", f"default~{point}",
       "neural_joint", "vs_handcoded", "equivalent") for point in ("conformity2", "conformity3")),
    *(("at 0.4 and 0.5 not shown to be", "sweep_fine", f"default~{point}", "neural_joint", "vs_handcoded",
       "not distinguished") for point in ("conformity0", "conformity1")),
    ("Under `individual` the joint table beats the population-fixed gestures by +8.2 %", "confirm", "H1", "",
     "", "supported"),
    ("and the hand-coded file by +13.0 % (+2.64)", "confirm", "H2", "", "", "supported"),
    ("Under `response` the table is equivalent to the file within ±8 % (+3.4 %", "confirm", "H3", "", "",
     "supported"),
    ("H3, under `response` the joint table equivalent to the file within ±8 %", "confirm", "H3", "", "",
     "supported"),
    ("and below the population-fixed gestures (-14.9 %)", "confirm", "H4", "", "", "supported"),
]  # fmt: skip
"""The study's claims as docs/study.md states them, each with the verdict of its test (`hmarl.stats`, Holm
within its family, TOST for a tie) that the sentence needs; for the confirmation, the hypothesis its plan's
test supports."""

NOT_CLAIMS = {
    "**The study**: when learnt coordination beats hand-coded gestures": "the study's question",
    "resume from their checkpoints when a node is lost": "no comparison",
    "The paper's central claim is that the jointly learnt robot beats": "the paper's claim, quoted",
    "A win, a loss or a ranking is stated only where": "the rule, not a claim",
    "Wilcoxon's signed-rank p": "a method",
    "**equivalent** where TOST shows the gain within ±8 %": "the rule, not a claim",
    "The pages state a win, a loss, a ranking or a tie only with that verdict": "the rule, not a claim",
    "table wins (`individual`), the network's mean gain over its own file is larger": "the wins are CLAIMS'; "
    "the two gains are said to be untested against each other",
    "Against the fair fixed baselines the copy readings' tables lose or are not distinguished": "a summary "
    "of the population section's claims, each in CLAIMS",
}
"""Sentences with a word of winning, losing, tying or ranking that claim no comparison, each with why."""

CLAIM_WORDS = re.compile(
    r"\b(wins?|won|loses?|lost|beats?|beaten|ties?|tied|equivalent|ranks?|ranked)\b", re.I
)
"""What a sentence that states a win, a loss, a tie or a ranking says it with."""


def _sentences(text: str) -> list[str]:
    """A page's prose, sentence by sentence (code blocks, tables, headings and figures left out)."""
    text = re.sub(r"```.*?```", " ", text, flags=re.S)
    kept = [line for line in text.splitlines() if not line.lstrip().startswith(("|", "#", "!["))]
    flat = " ".join(" ".join(kept).split())
    return [s for s in re.split(r"(?<=[.;:!?])\s+(?=[-*(`A-Z])", flat) if s]


@pytest.mark.parametrize("page", ["README.md", "docs/study.md"])
def test_every_sentence_that_wins_loses_ties_or_ranks_is_read_against_its_test(page: str) -> None:
    """Each sentence of the page that states a win, a loss, a tie or a ranking holds a claim of `CLAIMS`
    (whose verdicts `test_the_study_docs_claims_are_their_verdicts` checks against study.json), or is one of
    `NOT_CLAIMS`, which claim no comparison: a new claim cannot go unread."""
    shown = [claim[0] for claim in CLAIMS]
    unread = [
        sentence
        for sentence in _sentences((ROOT / page).read_text(encoding="utf-8"))
        if CLAIM_WORDS.search(sentence) and not any(text in sentence for text in [*shown, *NOT_CLAIMS])
    ]
    assert not unread, "\n".join(unread)


@pytest.mark.parametrize(("shown", "study", "reading", "learner", "key", "verdict"), CLAIMS)
def test_the_study_docs_claims_are_their_verdicts(
    shown: str, study: str, reading: str, learner: str, key: str, verdict: str
) -> None:
    """A win, a loss, a tie or "not distinguished" stated where study.json's verdict says so: the sentence is
    on the page, and its comparison's verdict is the one it states."""
    assert shown in " ".join(STUDY_DOC.split())
    if study == "confirm":  # a hypothesis of the confirmation, by its plan's test
        assert CONFIRM["confirmation"]["hypotheses"][reading]["supported"] == (verdict == "supported")
        return
    results = {
        "study": STUDY,
        "seeds30": SEEDS30,
        "sweep": SWEEP,
        "sweep_fine": SWEEP_FINE,
        "budget_constant": BUDGET_CONSTANT,
    }[study]
    assert results["readings"][reading]["gains"][learner][key]["verdict"] == verdict


def test_the_budgets_slope_is_its_json() -> None:
    """ "Not shown to have stopped moving": the slope over the last tenfold of training, its interval holding
    zero, as the budget's study.json has it."""
    slope = BUDGET["readings"]["default"]["trajectory"]["gain_vs_handcoded"]["tabular_joint"]["slope"]
    low, high = slope["interval"]
    assert low < 0.0 < high and slope["from"] == 11_421
    assert (
        f"tenfold is {slope['value']:+.1f} percentage points per tenfold episodes ({low:+.1f} to "
        f"{high:+.1f}, the seeds' bootstrap)" in " ".join(STUDY_DOC.split())
    )


def test_the_finer_sweep_is_its_json_and_its_first_point_the_first_sweeps_runs() -> None:
    """The finer sweep's table, row for row; its c = 0.4 runs are the first sweep's seeds 0-4, every seed's
    mean to the digit; "between -2.9 % and -0.3 %, none distinguished" is its verdicts'."""
    rows = _rows("| c (5 seeds x 10,000 episodes) |", begins="| 0.")
    expected = {}
    for point in SWEEP_FINE["readings"].values():
        learners, gain = point["learners"], point["gains"]["neural_joint"]["vs_handcoded"]
        low, high = gain["tost"]["interval90"]
        expected[str(point["varied"]["value"][0])] = [
            _mean(learners["neural_handcoded"]),
            _mean(learners["neural_joint"]),
            f"{_interval(gain)} [{gain['difference']:+.2f}]",
            f"{low:+.1f} to {high:+.1f}",
            f"{gain['p_holm']:.2g}",
            gain["verdict"],
        ]
    assert rows == expected
    first = SWEEP["readings"]["default~conformity1"]
    again = SWEEP_FINE["readings"]["default~conformity0"]
    assert first["varied"]["value"] == again["varied"]["value"] == [0.4, 0.4]
    for learner in ("neural_joint", "neural_handcoded"):
        assert again["learners"][learner]["seeds"] == first["learners"][learner]["seeds"][:5], learner
    gains = [p["gains"]["neural_joint"]["vs_handcoded"] for p in SWEEP_FINE["readings"].values()]
    text = " ".join(STUDY_DOC.split())
    assert (
        f"between {min(g['value'] for g in gains):+.1f} % and {max(g['value'] for g in gains):+.1f} %" in text
    )
    assert all(g["verdict"] in ("not distinguished", "equivalent") for g in gains)  # "none distinguished"


def test_the_factorials_tested_main_effects_are_its_reports_and_its_prose() -> None:
    """The main effects tested seed by seed: the report's lines, copied into docs/study.md, and the prose's
    figures and verdicts (distinguished: Holm p below 0.05) recomputed from the cells' per-seed means."""
    tested = [line for line in FACTORIAL_DOC.splitlines() if line.startswith("- ") and "Holm p" in line]
    assert len(tested) == 4 and all(line in STUDY_DOC.splitlines() for line in tested)
    text = " ".join(STUDY_DOC.split())
    said = {  # the factors crossed: each factor's sentence, and whether the prose calls it distinguished
        ("env.domain", "env.reading.imitation", "env.users"): {
            "env.reading.imitation": ("distinguished: {d} points over the file ({i}, Holm p {p})", True),
            "env.domain": ("against {d} for the gesture in the state (Holm p {p})", False),
            "env.users": ("is {d} points of reward ({i}, Holm p {p})", False),
        },
        ("env.reading.preferences", "env.reading.imitation"): {
            "env.reading.preferences": ("preferences {d} points of reward over the file (Holm p {p})", True),
            "env.reading.imitation": ("the +1 for a copy {d} (Holm p {p})", True),
        },
    }  # fmt: skip
    for keys, sentences in said.items():
        cells = [
            (name, part["varied"]["settings"])
            for name, part in FACTORIAL["readings"].items()
            if tuple(part["varied"]["settings"]) == keys
        ]
        effects = factor_effects(FACTORIAL, cells, "tabular_joint")
        for key, (pattern, distinguished) in sentences.items():
            effect = effects[key]
            low, high = effect["difference_interval"]
            shown = pattern.format(
                d=f"{effect['difference']:+.2f}", i=f"{low:+.2f} to {high:+.2f}", p=f"{effect['p_holm']:.2g}"
            )
            assert shown in text, shown
            assert (effect["p_holm"] < 0.05) == distinguished, key


def test_the_factorials_percentages_say_their_bases_and_points() -> None:
    """In brief's clause on the factorial: the range of the hand-coded rewards its mean gains are percentages
    of, and the main effect of what earns the +1 in points of reward, as the factorial's report gives it."""
    cells = [part for part in FACTORIAL["readings"].values() if "env.domain" in part["varied"]["settings"]]
    bases = [part["learners"]["tabular_handcoded"]["mean"] for part in cells]
    effects = next(line for line in FACTORIAL_DOC.splitlines() if line.startswith("- tabular_joint: domain "))
    found = re.search(r'imitation "reply" [^[]*\[([^]]+)\] -> "previous" [^[]*\[([^]]+)\]', effects)
    assert found is not None
    reply, copy = found.groups()
    assert (
        f"a mean of percentages over hand-coded rewards from {min(bases):.1f} to {max(bases):.1f}; in reward "
        f"{reply} and {copy} points" in " ".join(STUDY_DOC.split())
    )


def _git(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=False)


def test_the_confirmation_ran_its_committed_plan_unchanged() -> None:
    """docs/study/confirm was run by `hmarl study --plan` from the plan committed before it: the recorded
    sha256 is the plan file's, the plan's commit is an ancestor of the commit the runs started from and of the
    results' commit, and the runs are the plan's."""
    from hmarl.registration import read_registration

    record = CONFIRM["confirmation"]["record"]
    plan = ROOT / record["file"]
    assert hashlib.sha256(plan.read_bytes()).hexdigest() == record["sha256"] == read_registration(plan).sha256
    if _git("rev-parse", "--git-dir").returncode != 0:
        pytest.skip("not a git checkout: the commits cannot be read")
    # the commit that published the results (HEAD while they are not committed yet)
    results = _git("log", "-1", "--format=%H", "--", "docs/study/confirm/study.json").stdout.strip() or "HEAD"
    if _git("cat-file", "-e", f"{record['plan_commit']}^{{commit}}").returncode != 0:
        shallow = _git("rev-parse", "--is-shallow-repository").stdout.strip()
        assert shallow == "true", "the plan's commit is not in the repository"
        pytest.skip("a shallow clone: the plan's commit is not in it")
    for earlier, later in ((record["plan_commit"], record["commit"]), (record["commit"], results)):
        assert _git("merge-base", "--is-ancestor", earlier, later).returncode == 0, (earlier, later)
    where = f"{record['plan_commit']}:{record['file']}"
    held = subprocess.run(["git", "show", where], cwd=ROOT, capture_output=True, check=True).stdout
    assert hashlib.sha256(held).hexdigest() == record["sha256"]
    run, ran = read_registration(plan).run, CONFIRM["plan"]
    assert ran["readings"] == run["readings"] and ran["learners"] == run["learners"]
    assert ran["seeds"] == list(range(100, 130)) and ran["episodes"] == run["episodes"]


def test_the_confirmations_tests_recompute_from_its_runs() -> None:
    from hmarl.experiments.study import confirmed
    from hmarl.registration import read_registration

    record = CONFIRM["confirmation"]["record"]
    registration = read_registration(ROOT / record["file"])
    registration = dataclasses.replace(registration, record=record)
    assert confirmed(registration, CONFIRM) == CONFIRM["confirmation"]


def test_the_docs_report_the_confirmation_as_it_came() -> None:
    """docs/study.md's table is the confirmation's report, and the README's and the page's sentences its
    numbers, every hypothesis as supported or not as study.json says."""
    found = CONFIRM["confirmation"]["hypotheses"]
    header = next(line for line in CONFIRM_DOC.splitlines() if line.startswith("| hypothesis | claim |"))
    assert _table_lines(STUDY_DOC, header) == _table_lines(CONFIRM_DOC, header)
    supported = all(h["supported"] for h in found.values())
    assert ("**The confirmatory result: every hypothesis is supported**" in STUDY_DOC) == supported
    readme = " ".join(README.split())
    assert ("supports all four of its hypotheses" in readme) == supported
    h1, h2, h3, h4 = (found[name] for name in ("H1", "H2", "H3", "H4"))
    assert (
        f"gestures ({h1['gain']:+.1f} %, {h1['difference']:+.2f} in reward) and the file "
        f"({h2['gain']:+.1f} %, {h2['difference']:+.2f}); under `response` it is equivalent to the file "
        f"within ±8 % ({h3['gain']:+.1f} %) and below the population-fixed gestures ({h4['gain']:+.1f} %)"
        in readme
    )
    tost = CONFIRM["readings"]["response"]["gains"]["tabular_joint"]["vs_handcoded"]["tost"]
    low, high = tost["interval90"]
    assert (
        f"({h3['gain']:+.1f} %, the 90 % interval {low:+.1f} % to {high:+.1f} %; the TOST p, {h3['p']:.4f}"
        in " ".join(STUDY_DOC.split())
    )
