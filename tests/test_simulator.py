"""The user simulator's statistics match its configuration, and users differ."""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from hmarl.domain.loader import load_domain
from hmarl.domain.spec import Domain
from hmarl.envs.quiz import QuizEnv
from hmarl.errors import DomainError
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS
from hmarl.sim.config import SimConfig, load_sim_config
from hmarl.sim.quiz import QuizUserSimulator
from tests.sims import intuitive_of, quiz_of

SAMPLES = 40_000


@pytest.fixture(scope="module")
def turns(quiz: Domain, quiz_sim: SimConfig) -> list:  # type: ignore[type-arg]
    simulator = QuizUserSimulator(quiz_sim)
    rng = np.random.default_rng(12345)
    user = simulator.new_user(rng)
    state = quiz.verbal[quiz.verbal_index("Request(PlayGame)")].effect.apply(quiz.initial_state())
    verbal, gesture = quiz.verbal_index("Request(PlayGame)"), quiz.nonverbal_index("OpenRightArm")
    return [simulator.respond(user, state, verbal, gesture, rng) for _ in range(SAMPLES)]


def test_speech_recognition_error_rate(turns: list) -> None:  # type: ignore[type-arg]
    error = np.mean([t.recognised_act != t.act for t in turns])
    assert abs(error - 0.20) <= 0.01


def test_gesture_recognition_error_rate(turns: list) -> None:  # type: ignore[type-arg]
    error = np.mean([t.recognised_gesture != t.gesture for t in turns])
    assert abs(error - 0.20) <= 0.01


def test_confidence_means_follow_the_beta_distributions(turns: list) -> None:  # type: ignore[type-arg]
    good = [t.act_confidence for t in turns if t.recognised_act == t.act]
    bad = [t.act_confidence for t in turns if t.recognised_act != t.act]
    assert abs(np.mean(good) - 0.75) <= 0.01  # Beta(6, 2)
    assert abs(np.mean(bad) - 0.25) <= 0.01  # Beta(2, 6)
    good_gesture = [t.gesture_confidence for t in turns if t.recognised_gesture == t.gesture]
    assert abs(np.mean(good_gesture) - 0.75) <= 0.01


def test_discretised_confidence_keeps_the_means(turns: list) -> None:  # type: ignore[type-arg]
    env = QuizEnv()
    values = np.array([float(v) for v in env.domain.variables[env.domain.confidence_variable].values[1:]])  # type: ignore[index]
    good = [values[env.discretise(t.act_confidence) - 1] for t in turns if t.recognised_act == t.act]
    bad = [values[env.discretise(t.act_confidence) - 1] for t in turns if t.recognised_act != t.act]
    assert abs(np.mean(good) - 0.75) <= 0.01
    assert abs(np.mean(bad) - 0.25) <= 0.015  # scores below 0.05 round up to ConfScore's lowest value, 0.1


def test_user_acts_follow_the_response_table(turns: list, quiz_sim: SimConfig) -> None:  # type: ignore[type-arg]
    counts = Counter(t.act for t in turns)
    for act, probability in quiz_sim.verbal_responses["Request(PlayGame)"]:
        assert abs(counts[act] / SAMPLES - probability) <= 0.01, act


def test_users_mostly_share_the_intuitive_gestures_and_differ_individually(
    quiz: Domain, quiz_sim: SimConfig
) -> None:
    """Section 4: the hand-coded policy "relies on intuitive combinations", while "users differ with respect
    to their individually preferred combinations". A user keeps the intuitive gesture of a verbal action with
    its conformity c (uniform over the configured range), else draws one of its own from the situation's
    distribution, which may be the intuitive one again: E[share] = E[c] + (1 - E[c]) * P(own = intuitive)."""
    simulator = QuizUserSimulator(quiz_sim)
    rng = np.random.default_rng(7)
    users = [simulator.new_user(rng) for _ in range(400)]
    intuitive = dict(zip((a.name for a in quiz.verbal), intuitive_of(quiz_sim), strict=True))
    shares = [sum(u.preferred[name] == g for name, g in intuitive.items()) / len(intuitive) for u in users]
    mean_c = sum(quiz_sim.conformity) / 2
    default = dict(quiz_sim.preferred_gestures["default"])
    chance = [
        dict(quiz_sim.preferred_gestures.get(a.speech_act, quiz_sim.preferred_gestures["default"])).get(
            quiz.nonverbal[g].name, 0.0
        )
        for a, g in zip(quiz.verbal, intuitive_of(quiz_sim), strict=True)
    ]
    expected = mean_c + (1 - mean_c) * sum(chance) / len(chance)
    assert abs(np.mean(shares) - expected) <= 0.02, (np.mean(shares), expected, default)
    low, high = quiz_sim.conformity
    assert low - 0.1 <= min(shares) and max(shares) <= high + 0.2
    # No two users alike, and every user departs from the convention somewhere.
    assert len({tuple(sorted(u.preferred.items())) for u in users}) == len(users)
    assert max(shares) < 1.0
    abilities = [float(u.p_correct_with_answers or 0.0) for u in users]
    low, high = quiz_of(quiz_sim).p_correct_with_answers
    assert low <= min(abilities) < max(abilities) <= high


def test_answers_follow_the_users_ability(quiz: Domain, quiz_sim: SimConfig) -> None:
    simulator = QuizUserSimulator(quiz_sim)
    rng = np.random.default_rng(3)
    user = simulator.new_user(rng)
    ask = quiz.verbal_index("Provide(Answers)")
    state = quiz.verbal[ask].effect.apply(
        quiz.verbal[quiz.verbal_index("Provide(StartGame)")].effect.apply(quiz.initial_state())
    )
    acts = Counter(simulator.respond(user, state, ask, quiz.none_gesture, rng).act for _ in range(SAMPLES))
    answered = acts["answer_correct"] + acts["answer_incorrect"]
    assert user.p_correct_with_answers is not None
    assert abs(acts["answer_correct"] / answered - user.p_correct_with_answers) <= 0.015


def test_a_bad_simulator_file_names_the_key(tmp_path: Path, quiz: Domain) -> None:
    raw = yaml.safe_load(QUIZ_USERS.read_text())
    raw["verbal_responses"]["Request(PlayGame)"] = {"yes": 0.9, "no": 0.2}
    raw["quiz"]["questions"] = str(QUIZ_USERS.parent / raw["quiz"]["questions"])
    path = tmp_path / "users.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(DomainError) as caught:
        load_sim_config(path, domain=quiz)
    assert caught.value.key == "verbal_responses.Request(PlayGame)"
    assert "sum to 1.1" in caught.value.message


def test_the_question_bank(quiz_sim: SimConfig) -> None:
    assert len(quiz_of(quiz_sim).questions) >= 40
    for question in quiz_of(quiz_sim).questions:
        assert 3 <= len(question.choices) <= 4 and question.answer in question.choices


def _changed(tmp_path: Path, change: Any) -> tuple[Path, dict[str, Any]]:
    """The Quiz's simulator file with `change` made to it, written where its own files are still found."""
    raw = yaml.safe_load(QUIZ_USERS.read_text())
    raw["quiz"]["questions"] = str(QUIZ_USERS.parent / raw["quiz"]["questions"])
    raw["users"]["intuitive_gestures"] = str(QUIZ_USERS.parent / raw["users"]["intuitive_gestures"])
    change(raw)
    path = tmp_path / "users.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path, raw


def _broken(tmp_path: Path, change: Any) -> DomainError:
    path, raw = _changed(tmp_path, change)
    with pytest.raises(DomainError) as caught:
        load_sim_config(path, domain=load_domain(QUIZ_DOMAIN))
    assert caught.value.file in (str(path), raw["quiz"].get("questions")) and "\n" not in str(caught.value)
    return caught.value


@pytest.mark.parametrize(
    ("change", "key", "naming"),
    [
        (lambda raw: raw.update(recognitoin={}), "recognitoin", "unknown key"),
        (lambda raw: raw["recognition"].update(speech_eror=0.2), "recognition.speech_eror", "unknown key"),
        (lambda raw: raw["users"].update(conformty=[0.5, 0.9]), "users.conformty", "unknown key"),
        (
            lambda raw: raw["quiz"]["robot_accuracy"].update(sometimes=0.5),
            "quiz.robot_accuracy.sometimes",
            "unknown key",
        ),
        (lambda raw: raw["quiz"].pop("questions"), "quiz.questions", "missing"),
        (lambda raw: raw.update(questions="questions.yaml"), "questions", "move it into `quiz:`"),
        (lambda raw: raw["recognition"].update(gesture_error=1.5), "recognition.gesture_error", "1.5"),
        (lambda raw: raw["users"].update(conformity=[0.9, 0.5]), "users.conformity", "low end exceeds"),
        (lambda raw: raw["users"].update(expressiveness=0.7), "users.expressiveness", "range [low, high]"),
        (
            lambda raw: raw["recognition"].update(good_confidence=[6, -2]),
            "recognition.good_confidence",
            "Beta",
        ),
        (lambda raw: raw.update(users=[1, 2]), "users", "expected a mapping"),
        (lambda raw: raw["users"].update(names="Kim"), "users.names", "'Kim'"),
    ],
)
def test_every_mistake_in_a_simulator_file_names_the_key(
    tmp_path: Path, change: Any, key: str, naming: str
) -> None:
    error = _broken(tmp_path, change)
    assert error.key == key and naming in error.message, error


def test_a_bad_question_bank_names_its_file_and_question(tmp_path: Path) -> None:
    bank = tmp_path / "questions.yaml"
    bank.write_text("questions:\n  - {question: What is it, choices: [a, b, c], answer: d}\n")
    error = _broken(tmp_path, lambda raw: raw["quiz"].update(questions=str(bank)))
    assert (error.file, error.key) == (str(bank), "questions[0].answer") and "'d'" in error.message


def test_a_simulator_file_reports_all_its_mistakes_in_one_run(tmp_path: Path) -> None:
    def break_five(raw: dict[str, Any]) -> None:
        raw["recognition"].update(speech_error=1.5, speech_eror=0.2)
        raw["users"].update(conformity=[0.9, 0.5])
        raw["verbal_responses"]["Request(PlayGame)"] = {"yes": 0.9, "no": 0.2}
        raw["quiz"].pop("choices_shown_when")

    path, _ = _changed(tmp_path, break_five)
    with pytest.raises(DomainError) as caught:
        load_sim_config(path, domain=load_domain(QUIZ_DOMAIN))
    found = {(each.file, each.key) for each in caught.value.every()}
    assert found == {
        (str(path), key)
        for key in (
            "quiz.choices_shown_when",
            "recognition.speech_eror",
            "recognition.speech_error",
            "users.conformity",
            "verbal_responses.Request(PlayGame)",
        )
    }
    assert len(str(caught.value).splitlines()) == 5
