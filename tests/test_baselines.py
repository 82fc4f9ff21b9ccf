"""The paper's baselines: the same learner with the non-verbal slot fixed."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hmarl.domain.analysis import analyse, full_state
from hmarl.domain.baselines import gesture_file, handcoded, verbal_only
from hmarl.domain.spec import Domain, JointAction, Subtask
from hmarl.envs.quiz import QuizEnv
from hmarl.errors import ConfigError, DomainError
from hmarl.paths import CONFIGS
from hmarl.runs.config import load_experiment
from hmarl.runs.factory import make_env, world_restriction
from hmarl.runs.restrictions import population_gestures
from hmarl.sim.readings import Reading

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


def _chances(env: Any, users: int, seed: int) -> np.ndarray:
    """Each verbal act's and gesture's chance of the +1, averaged over users of a stream of its own."""
    rng = np.random.default_rng(seed)
    total = np.zeros((len(env.domain.verbal), len(env.domain.nonverbal)))
    for _ in range(users):
        user = env.simulator.new_user(rng)
        for verbal in range(len(env.domain.verbal)):
            total[verbal] += env.simulator.imitation_chances(user, verbal)
    return total / users


@pytest.mark.parametrize("preferences", ["conventional", "individual"])
def test_population_gestures_are_the_best_fixed_gesture_over_the_users(preferences: str) -> None:
    """The fair baseline's gesture per verbal act is, on users it never saw, within sampling noise of the best
    one fixed gesture; with users who share the file's convention it is the file."""
    env = QuizEnv(reading=Reading(preferences=preferences))  # type: ignore[arg-type]
    chosen = population_gestures(env.simulator)
    assert chosen == population_gestures(env.simulator), "a fixed stream: the same gestures every time"
    fresh = _chances(env, 1000, seed=7)
    none = env.domain.none_gesture
    for verbal, (gesture, allowed) in enumerate(zip(chosen, env.domain.gestures_with, strict=True)):
        assert gesture in allowed and gesture != none
        best = max(fresh[verbal, g] for g in allowed if g != none)
        assert fresh[verbal, gesture] >= best - 0.03, env.domain.verbal[verbal].name
    file = gesture_file(env.domain, CONFIGS / "baselines" / "quiz_handcoded_gestures.yaml")
    agree = sum(a == b for a, b in zip(chosen, file, strict=True))
    if preferences == "conventional":
        assert agree == len(file)
    else:
        assert agree < len(file) // 2  # the users' own preferences are not the file's


def test_population_gestures_refuse_a_copy_of_the_previous_gesture() -> None:
    config = load_experiment(
        CONFIGS / "experiments" / "quiz_handcoded.yaml",
        overrides=[("agent.nonverbal", "population", "test"), ("env.reading.imitation", "previous", "test")],
    )
    with pytest.raises(ConfigError, match=r"agent\.nonverbal") as raised:
        make_env_and_restriction(config)
    assert "previous" in str(raised.value)


def make_env_and_restriction(config: Any) -> Any:
    return world_restriction(config, make_env(config, seed=0))
