"""A user study's file and the order of its games: the shipped study reads, every mistake is one line naming
the file, the key and the value, and the orders are balanced as docs/user-study.md says."""

from __future__ import annotations

import hashlib
from collections import Counter
from itertools import pairwise
from pathlib import Path

import pytest

from hmarl.errors import DomainError
from hmarl.paths import CONFIGS, ROOT
from hmarl.serve.order import game_seed, games_of, williams
from hmarl.serve.studyfile import read_study

SHIPPED = CONFIGS / "studies" / "quiz_pilot.yaml"

MINIMAL = """\
title: A study
consent: You agree.
conditions:
  joint: {run: RUN}
questionnaire:
  points: 7
  source: own items
  items:
    - {name: performance, text: "How well did it play?", low: badly, high: well}
completion_code: DONE-1
"""


def _file(tmp_path: Path, text: str) -> Path:
    run = ROOT / "checkpoints" / "quiz_joint"
    path = tmp_path / "study.yaml"
    path.write_text(text.replace("RUN", str(run)), encoding="utf-8")
    return path


def test_the_shipped_study_reads_with_its_conditions_and_questionnaire() -> None:
    study = read_study(SHIPPED)
    assert [c.name for c in study.conditions] == ["learnt", "handcoded", "verbal_only", "online"]
    assert study.condition("handcoded").gestures == "handcoded"
    assert study.condition("verbal_only").gestures == "verbal_only"
    assert study.condition("online").online and not study.condition("learnt").online
    assert all(c.run == ROOT / "checkpoints" / "quiz_short_joint" for c in study.conditions)
    assert study.games == 4 and study.order == "counterbalanced" and study.practice == "learnt"
    assert study.questionnaire.points == 5 and "Godspeed" in study.questionnaire.source
    assert [i.name for i in study.questionnaire.items][:2] == ["performance", "fit"]
    assert [i.expect for i in study.questionnaire.attention] == [3]
    assert study.digest == hashlib.sha256(SHIPPED.read_bytes()).hexdigest()


def test_a_minimal_study_takes_every_default(tmp_path: Path) -> None:
    study = read_study(_file(tmp_path, MINIMAL))
    assert study.games == 1 and study.practice is None and study.arrival == "token"
    assert study.idle_minutes == 60.0 and study.seed == 0 and study.speech
    assert study.questionnaire.attention == ()


@pytest.mark.parametrize(
    ("change", "key", "words"),
    [
        (("title: A study\n", ""), "title", "missing"),
        (("completion_code: DONE-1", "completion_code: 'no spaces allowed'"), "completion_code", "letters"),
        (("joint: {run: RUN}", "joint: {run: nowhere}"), "conditions.joint.run", "no such run"),
        (("joint: {run: RUN}", "Joint: {run: RUN}"), "conditions.Joint", "lower-case"),
        (("joint: {run: RUN}", "joint: {run: RUN, gestures: wave}"), "conditions.joint.gestures", "'wave'"),
        (
            ("joint: {run: RUN}", "joint: {run: RUN, online: true, gestures: verbal_only}"),
            "conditions.joint.online",
            "drop gestures",
        ),
        (("joint: {run: RUN}", "joint: {run: RUN, speed: 3}"), "conditions.joint.speed", "unknown key"),
        (("points: 7", "points: 1"), "questionnaire.points", "from 2 to 11"),
        (("source: own items", "source: ''"), "questionnaire.source", "non-empty"),
        (
            ("completion_code: DONE-1", "completion_code: DONE-1\npractice: other"),
            "practice",
            "'other' is not",
        ),
        (("completion_code: DONE-1", "completion_code: DONE-1\ngames: 0"), "games", "from 1 to 100"),
        (("completion_code: DONE-1", "completion_code: DONE-1\norder: latin"), "order", "'latin'"),
        (("completion_code: DONE-1", "completion_code: DONE-1\narrival: link"), "link_parameter", "missing"),
        (
            ("completion_code: DONE-1", "completion_code: DONE-1\nlink_parameter: 'a b'"),
            "link_parameter",
            "query parameter",
        ),
        (("completion_code: DONE-1", "completion_code: DONE-1\nidle_minutes: 0"), "idle_minutes", "minutes"),
        (("completion_code: DONE-1", "completion_code: DONE-1\ncolour: red"), "colour", "unknown key"),
        (
            ("high: well}", "high: well}\n    - {name: performance, text: again, low: a, high: b}"),
            "questionnaire",
            "performance twice",
        ),
        (
            (
                "source: own items",
                "source: own items\n  attention: [{name: check, text: t, low: a, high: b, expect: 9}]",
            ),
            "questionnaire.attention[0].expect",
            "from 1 to 7",
        ),
        (("high: well}", "high: well, expect: 3}"), "questionnaire.items[0].expect", "unknown key"),
    ],
)
def test_a_mistake_names_the_file_the_key_and_the_value(
    tmp_path: Path, change: tuple[str, str], key: str, words: str
) -> None:
    old, new = change
    assert old in MINIMAL
    path = _file(tmp_path, MINIMAL.replace(old, new, 1))
    with pytest.raises(DomainError) as raised:
        read_study(path)
    found = [e for e in raised.value.every() if e.key == key]
    assert found, str(raised.value)
    assert found[0].file == str(path) and words in found[0].message, str(raised.value)


def test_every_mistake_is_found_in_one_reading(tmp_path: Path) -> None:
    text = MINIMAL.replace("points: 7", "points: 99").replace(
        "completion_code: DONE-1", "completion_code: 'a b'"
    )
    with pytest.raises(DomainError) as raised:
        read_study(_file(tmp_path, text))
    assert {e.key for e in raised.value.every()} == {"questionnaire.points", "completion_code"}
    assert all(str(tmp_path / "study.yaml") in line for line in str(raised.value).splitlines())


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_the_latin_square_is_balanced_in_position_and_in_carry_over(n: int) -> None:
    rows = williams(n)
    assert len(rows) == (2 * n if n % 2 else n)
    assert all(sorted(row) == list(range(n)) for row in rows)
    for position in range(n):  # every condition equally often in every position
        assert set(Counter(row[position] for row in rows).values()) == {len(rows) // n}
    follows = Counter(pair for row in rows for pair in pairwise(row))
    if n > 1:  # every condition follows every other equally often
        assert len(follows) == n * (n - 1) and len(set(follows.values())) == 1


def test_one_game_per_condition_follows_the_square_participant_by_participant() -> None:
    conditions = ["a", "b", "c", "d"]
    rows = williams(4)
    for k in range(9):
        assert games_of(conditions, 4, "counterbalanced", k, seed=0) == [conditions[i] for i in rows[k % 4]]
    assert games_of(conditions, 6, "fixed", 3, seed=0) == ["a", "b", "c", "d", "a", "b"]


@pytest.mark.parametrize(("n", "games"), [(3, 5), (4, 2), (2, 7), (3, 1)])
def test_other_numbers_of_games_are_balanced_within_and_across_participants(n: int, games: int) -> None:
    conditions = [f"c{i}" for i in range(n)]
    played = [games_of(conditions, games, "counterbalanced", k, seed=7) for k in range(2 * n)]
    for order in played:  # within a participant: each condition as often as any other, to one game
        counts = Counter(order)
        assert len(order) == games and max(counts.values()) - min(counts.get(c, 0) for c in conditions) <= 1
    total = Counter(c for order in played for c in order)  # across every n participants: equally often
    assert len(set(total[c] for c in conditions)) == 1
    assert played == [games_of(conditions, games, "counterbalanced", k, seed=7) for k in range(2 * n)]
    assert (
        played != [games_of(conditions, games, "counterbalanced", k, seed=8) for k in range(2 * n)] or n == 1
    )


def test_a_games_seed_is_fixed_by_the_study_participant_and_game() -> None:
    seeds = {game_seed(0, participant, game) for participant in range(20) for game in range(5)}
    assert len(seeds) == 100 and all(0 <= s < 2**31 for s in seeds)
    assert game_seed(3, 1, 2) == game_seed(3, 1, 2) != game_seed(4, 1, 2)
