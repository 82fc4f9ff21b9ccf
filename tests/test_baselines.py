"""The paper's baselines: the same learner with the non-verbal slot fixed."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from hmarl.domain.analysis import analyse, full_state
from hmarl.domain.baselines import handcoded, verbal_only
from hmarl.domain.spec import Domain, JointAction, Subtask
from hmarl.errors import DomainError
from hmarl.paths import CONFIGS

MAPPING = CONFIGS / "baselines" / "quiz_handcoded_gestures.yaml"


def every_allowed_set(quiz: Domain) -> Iterator[tuple[Subtask, tuple[JointAction, ...]]]:
    """Every reachable subtask state's allowed joint actions."""
    stats = analyse(quiz)
    for subtask in quiz.subtasks:
        for projected in stats.states[subtask.name]:
            yield subtask, subtask.allowed(full_state(quiz, subtask.variables, projected))


def test_verbal_only_never_gestures_in_the_quiz(quiz: Domain) -> None:
    restriction = verbal_only(quiz)
    for subtask, allowed in every_allowed_set(quiz):
        restricted = restriction.restrict(subtask, allowed)
        assert {v for v, _ in restricted} == {v for v, _ in allowed}
        assert all(subtask.nonverbal[n] == quiz.none_gesture for _, n in restricted)


def test_handcoded_gestures_are_allowed_wherever_their_verbal_action_is(quiz: Domain) -> None:
    restriction = handcoded(quiz, MAPPING)
    assert quiz.nonverbal[restriction.gestures[quiz.verbal_index("Salutation(Greeting)")]].name == "Hello"
    assert quiz.nonverbal[restriction.gestures[quiz.verbal_index("Feedback(CorrectAnswer)")]].name == "NodYes"
    for subtask, allowed in every_allowed_set(quiz):
        restricted = restriction.restrict(subtask, allowed)
        assert {v for v, _ in restricted} == {v for v, _ in allowed}
        for verbal_slot, nonverbal_slot in restricted:
            if verbal_slot < len(subtask.verbal):
                wanted = restriction.gestures[subtask.verbal[verbal_slot]]
                assert subtask.nonverbal[nonverbal_slot] == wanted, quiz.verbal[
                    subtask.verbal[verbal_slot]
                ].name


def test_a_mapping_that_misses_a_verbal_action_is_refused(tmp_path: Path, quiz: Domain) -> None:
    text = MAPPING.read_text().replace("  Classify(Answer): Thinking\n", "")
    path = tmp_path / "mapping.yaml"
    path.write_text(text)
    with pytest.raises(DomainError) as caught:
        handcoded(quiz, path)
    assert caught.value.key == "gestures.Classify(Answer)"


def test_a_mapping_to_an_unknown_gesture_is_refused(tmp_path: Path, quiz: Domain) -> None:
    path = tmp_path / "mapping.yaml"
    path.write_text(MAPPING.read_text().replace("Classify(Answer): Thinking", "Classify(Answer): Juggling"))
    with pytest.raises(DomainError, match="'Juggling'"):
        handcoded(quiz, path)


@pytest.mark.parametrize(
    ("text", "key", "naming"),
    [
        ("- a list\n", "<document>", "expected a mapping"),
        ("gestures: [Hello]\n", "gestures", "expected a mapping"),
        ("gestures: {}\ncomment: none\n", "comment", "unknown key"),
    ],
)
def test_a_mapping_file_of_the_wrong_shape_is_refused(
    tmp_path: Path, quiz: Domain, text: str, key: str, naming: str
) -> None:
    path = tmp_path / "mapping.yaml"
    path.write_text(text)
    with pytest.raises(DomainError) as caught:
        handcoded(quiz, path)
    assert (caught.value.file, caught.value.key) == (str(path), key) and naming in caught.value.message


def test_a_mapping_with_an_unknown_verbal_action_is_refused(tmp_path: Path, quiz: Domain) -> None:
    path = tmp_path / "mapping.yaml"
    path.write_text(MAPPING.read_text() + "  Juggle(Balls): Hello\n")
    with pytest.raises(DomainError) as caught:
        handcoded(quiz, path)
    assert caught.value.key == "gestures.Juggle(Balls)" and "unknown verbal action" in caught.value.message
