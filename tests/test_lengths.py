"""A domain's lengths (issue 39): the Quiz declares its rounds and questions, and a file that extends it sets
a shorter game; the counters count from a later value, and nothing else of the domain changes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hmarl.domain.loader import load_domain
from hmarl.errors import DomainError
from hmarl.paths import CONFIGS

DOMAINS = CONFIGS / "domains"


def test_the_short_quiz_counts_its_round_and_questions_from_later_values() -> None:
    quiz, short = load_domain(DOMAINS / "quiz.yaml"), load_domain(DOMAINS / "quiz_short.yaml")
    rounds, asked = quiz.variable("Rounds"), quiz.variable("Asked")
    assert quiz.lengths == {"rounds": (rounds, 2), "questions": (asked, 3)} and not quiz.shortened
    assert short.lengths == {"rounds": (rounds, 1), "questions": (asked, 1)} and short.shortened
    assert short.initial_state()[rounds] == 1 and quiz.initial_state()[rounds] == 0
    start = quiz.verbal_index("Provide(StartGame)")
    state = quiz.initial_state()
    assert quiz.verbal[start].effect.apply(state)[asked] == 0
    assert short.verbal[start].effect.apply(short.initial_state())[asked] == 2  # one question left
    for a, b in zip(quiz.verbal, short.verbal, strict=True):  # only the counters' first values moved
        assert (a.name, a.utterance) == (b.name, b.utterance)
    assert [s.name for s in quiz.subtasks] == [s.name for s in short.subtasks]
    assert [(v.name, v.values) for v in quiz.variables] == [(v.name, v.values) for v in short.variables]


def test_a_short_quiz_game_takes_fewer_steps_with_the_simulated_user(tmp_path: Path) -> None:
    """The same learner trained 300 episodes on each: the short Quiz's dialogues are shorter."""
    import csv

    from hmarl.cli import main

    lengths = {}
    for name in ("quiz_joint_tabular", "quiz_short_joint_tabular"):
        out = tmp_path / name
        config = str(CONFIGS / "experiments" / f"{name}.yaml")
        assert main(["train", config, "--episodes", "300", "--out", str(out)]) == 0
        with open(out / "episodes.csv", encoding="utf-8") as stream:
            rows = list(csv.DictReader(stream))
        lengths[name] = float(np.mean([float(r["length"]) for r in rows[-100:]]))
    assert lengths["quiz_short_joint_tabular"] < 0.9 * lengths["quiz_joint_tabular"], lengths


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("length: {rounds: 3}\n", "length.rounds"),
        ("length: {rounds: 0}\n", "length.rounds"),
        ("length: {laps: 1}\n", "length.laps"),
        ("lengths: {rounds: QuizGame}\n", "lengths.rounds"),
    ],
)
def test_a_length_the_domain_has_not_is_refused_naming_the_key(tmp_path: Path, text: str, key: str) -> None:
    path = tmp_path / "short.yaml"
    path.write_text(f"extends: {DOMAINS / 'quiz.yaml'}\ndomain: short\n{text}", encoding="utf-8")
    with pytest.raises(DomainError) as raised:
        load_domain(path)
    assert any(m.key == key for m in raised.value.every()), raised.value
