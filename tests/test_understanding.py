"""The rule-based understanding of what a person types, case by case, in the robot's situation."""

from __future__ import annotations

import numpy as np
import pytest

from hmarl.play.person import PersonUser
from hmarl.play.understanding import EXPECTED, GUESS, UNEXPECTED, Expecting, understand
from hmarl.sim.config import Question, SimConfig

QUESTION = Question("What is a typical magic instrument?", ("guitar", "drums", "violin", "flute"), "flute")
NAME = Expecting(frozenset({"name", "ack"}))
YES_NO = Expecting(frozenset({"yes", "no"}))
ASKER = Expecting(frozenset({"robot_asks", "user_asks"}))
ANSWER = Expecting(
    frozenset({"answer_correct", "answer_incorrect", "dont_know"}), QUESTION, choices_shown=True
)
OPEN = Expecting(
    frozenset({"answer_correct", "answer_incorrect", "dont_know"}), QUESTION, choices_shown=False
)
IN_GAME = Expecting(frozenset({"ack", "switch_role", "stop"}))
QUESTION_WANTED = Expecting(frozenset({"question_with_answers", "question_without_answers"}))
FEEDBACK = Expecting(frozenset({"feedback_correct", "feedback_incorrect"}))


@pytest.mark.parametrize(
    ("text", "expecting", "act", "value"),
    [
        ("My name is Charles.", NAME, "name", "Charles"),
        ("i'm ana maria", NAME, "name", "Ana Maria"),
        ("Zoë", NAME, "name", "Zoë"),
        ("ok", NAME, "ack", None),
        ("Hello, I'm Ana", NAME, "name", "Ana"),
        ("Hi!", NAME, "ack", None),
        ("hello there, I am Bob", NAME, "name", "Bob"),
        ("Yes!", YES_NO, "yes", None),
        ("yeah sure", YES_NO, "yes", None),
        ("Nope", YES_NO, "no", None),
        ("not really", YES_NO, "no", None),
        ("You ask me", ASKER, "robot_asks", None),
        ("I want to ask you", ASKER, "user_asks", None),
        ("my turn", IN_GAME, "switch_role", None),
        ("Now I want to ask you", IN_GAME, "switch_role", None),
        ("stop", IN_GAME, "stop", None),
        ("I want to stop playing", YES_NO, "no", None),  # "shall we keep playing?" - a stop is a no
        ("4", ANSWER, "answer_correct", "flute"),
        ("two", ANSWER, "answer_incorrect", "drums"),
        ("the third", ANSWER, "answer_incorrect", "violin"),
        ("I think it is the flute", ANSWER, "answer_correct", "flute"),
        ("Drums", ANSWER, "answer_incorrect", "drums"),
        ("I don't know", ANSWER, "dont_know", None),
        ("flute", OPEN, "answer_correct", "flute"),
        ("a piano", OPEN, "answer_incorrect", "a piano"),
        (
            "What is the capital of Italy: Rome, Milan or Turin?",
            QUESTION_WANTED,
            "question_with_answers",
            "What is the capital of Italy",
        ),
        (
            "How many legs does a spider have?",
            QUESTION_WANTED,
            "question_without_answers",
            "How many legs does a spider have?",
        ),
        ("That is correct", FEEDBACK, "feedback_correct", None),
        ("wrong!", FEEDBACK, "feedback_incorrect", None),
        ("No, the answer was Rome", FEEDBACK, "answer_given", "Rome"),
    ],
)
def test_what_is_understood(text: str, expecting: Expecting, act: str, value: str | None) -> None:
    understood = understand(text, expecting)
    assert understood is not None, text
    assert (understood.act, understood.value) == (act, value)


def test_choices_of_the_persons_question() -> None:
    understood = understand("Which is a fruit: apple, car or stone?", QUESTION_WANTED)
    assert understood is not None and understood.choices == ("apple", "car", "stone")


@pytest.mark.parametrize(
    ("text", "expecting"),
    [
        ("", NAME),
        ("   ", YES_NO),
        ("???", YES_NO),
        ("banana", ANSWER),
        ("7", ANSWER),
        ("1234", NAME),
        ("What is 2 plus 2?", NAME),
        ("@@", OPEN),
    ],
)
def test_what_is_not_understood_is_asked_again(text: str, expecting: Expecting) -> None:
    assert understand(text, expecting) is None


def test_confidence_says_how_sure_the_rule_is() -> None:
    expected, unexpected, guess = (
        understand("yes", YES_NO),
        understand("yes", ANSWER),
        understand("Charles", NAME),
    )
    assert expected is not None and expected.confidence == EXPECTED
    assert unexpected is not None and (unexpected.act, unexpected.confidence) == ("yes", UNEXPECTED)
    assert guess is not None and guess.confidence == GUESS


class Silent:
    def say(self, text: str) -> None: ...
    def gesture(self, name: str, description: str) -> None: ...
    def note(self, text: str) -> None: ...


class Nobody:
    def speech(self, prompt: str) -> str:
        return ""

    def gesture(self, prompt: str) -> str:
        return ""


def test_gestures_by_number_name_or_start_of_a_name(quiz_sim: SimConfig) -> None:
    user = PersonUser(quiz_sim, Silent(), Nobody())
    domain = quiz_sim.domain
    assert user.gesture_index("1") == 0
    assert user.gesture_index("handshake") == domain.nonverbal_index("HandShake")
    assert user.gesture_index("Nod yes") == domain.nonverbal_index("NodYes")
    assert user.gesture_index("think") == domain.nonverbal_index("Thinking")
    assert user.gesture_index("") == domain.none_gesture
    assert user.gesture_index("21") is None and user.gesture_index("Seated") is None  # two postures start so


def test_the_robots_total_is_of_every_round_not_the_last(quiz_sim: SimConfig) -> None:
    """Rounds of 2 and then 1 correct answers make "3", though `Correct` counts each round from zero."""
    user = PersonUser(quiz_sim, Silent(), Nobody())
    domain = quiz_sim.domain
    user.begin_dialogue()
    correct = domain.variable("Correct")
    start = domain.initial_state()

    def counting(n: int) -> tuple[int, ...]:
        return tuple(n if i == correct else v for i, v in enumerate(start))

    rng = np.random.default_rng(0)
    user.observe_action(counting(1), counting(2), rng)  # the first round: two right
    user.observe_action(counting(2), counting(0), rng)  # the second round starts counting again
    user.observe_action(counting(0), counting(1), rng)  # and gets one right
    said = user.utterance(domain.verbal_index("Provide(GlobalGameScore)"), counting(1))
    assert said == "Altogether we answered 3 questions correctly."
    user.begin_dialogue()  # a new dialogue starts from none
    assert user.utterance(domain.verbal_index("Provide(GlobalGameScore)"), counting(1)).count("1 questions")
