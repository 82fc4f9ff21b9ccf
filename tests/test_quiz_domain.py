"""The Quiz domain file matches the paper: Table 1's variables, footnote 4's and 5's actions, five
subtasks."""

from __future__ import annotations

import math

from hmarl.domain.analysis import analyse
from hmarl.domain.spec import Domain

TABLE_1 = {
    "Salutation": ["none", "greeting", "withName", "regreeting", "closing"],
    "UserName": ["unknown", "filled", "known"],
    "ConfScore": ["null", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7", "0.8", "0.9", "1.0"],
    "Confirmed": ["null", "no", "yes"],
    "PlayGame": ["unknown", "no", "yes", "ready"],
    "Instructions": ["unprovided", "provided"],
    "Asker": ["unknown", "robot", "user"],
    "QuizGame": ["unplayed", "playing", "semiplayed", "played", "interrupted", "keepPlaying", "stopPlaying"],
    "GameFun": ["unknown", "no", "yes"],
    "GameOver": ["no", "yes"],
    "GameInstructions": ["unprovided", "provided"],
    "QuestionState": [
        "null",
        "unknown",
        "unasked",
        "askedWithAnswers",
        "askedWithoutAnswers",
        "reaskedWithAnswers",
        "reaskedWithoutAnswers",
        "confirmed",
    ],
    "AnswerState": ["unanswered", "unclassified", "correct", "incorrect", "unknown"],
    "MaxQuestions": ["no", "yes"],
    "GameScore": ["unknown", "good", "bad"],
    "GlobalGameScore": ["null", "unprovided", "provided"],
    "ExpressedScore": ["no", "yes"],
}

FOOTNOTE_4_TYPES = {
    "Salutation", "Request", "Apology", "Confirm", "Accept", "SwitchRole", "Acknowledgement", "Provide",
    "Stop",
    "Feedback", "Express", "Classify", "Retrieve",
}  # fmt: skip
FOOTNOTE_4_PARAMETERS = {
    "Greeting", "Closing", "Name", "PlayGame", "Asker", "KeepPlaying", "GameFun", "StopPlaying", "Play",
    "NoPlay",
    "Fun", "NoFun", "GameInstructions", "StartGame", "Question", "Answers", "CorrectAnswer",
    "IncorrectAnswer",
    "GamePerformance", "Answer", "Success", "Failure", "GlobalGameScore", "ContinuePlaying",
}  # fmt: skip
FOOTNOTE_5 = [
    "Hello", "Bye", "HandShake", "NodYes", "NodNo", "Success", "Failure", "OpenRightArm", "OpenLeftArm",
    "SitDown",
    "StandUp", "SeatedWithExtendedLegs", "SeatedWithCrossedLegs", "Thinking", "ScratchingHead",
    "StandingWithCrossedArms", "StandingWithArmsBack", "StandingWithArmsHeadBack", "Wait", "None",
]  # fmt: skip


def test_observed_variables_are_table_1_exactly(quiz: Domain) -> None:
    observed = {quiz.variables[i].name: list(quiz.variables[i].values) for i in quiz.observed}
    assert observed == TABLE_1
    assert [quiz.variables[i].name for i in quiz.observed] == list(TABLE_1)


def test_hidden_variables_are_seen_by_no_subtask(quiz: Domain) -> None:
    hidden = {i for i, v in enumerate(quiz.variables) if v.hidden}
    assert hidden, "the Quiz keeps the simulated world's memory in hidden variables"
    for subtask in quiz.subtasks:
        assert hidden.isdisjoint(subtask.variables), subtask.name


def test_eighty_verbal_actions_from_footnote_4(quiz: Domain) -> None:
    names = [a.name for a in quiz.verbal]
    assert len(names) == 80
    assert len(set(names)) == 80
    for action in quiz.verbal:
        assert action.speech_act in FOOTNOTE_4_TYPES, action.name
        assert action.parameter in FOOTNOTE_4_PARAMETERS, action.name
        assert action.utterance and action.utterance != action.name, action.name


def test_twenty_nonverbal_actions_of_footnote_5(quiz: Domain) -> None:
    assert [g.name for g in quiz.nonverbal] == FOOTNOTE_5
    assert all(g.description for g in quiz.nonverbal)
    assert quiz.nonverbal[quiz.none_gesture].name == "None"


def test_every_verbal_action_belongs_to_a_subtask(quiz: Domain) -> None:
    used = {v for subtask in quiz.subtasks for v in subtask.verbal}
    assert used == set(range(len(quiz.verbal)))


def test_the_five_subtask_hierarchy(quiz: Domain) -> None:
    by_id = {s.id: s for s in quiz.subtasks}
    assert set(by_id) == {(0, 0), (1, 0), (1, 1), (2, 0), (2, 1)}
    children = {s.id: sorted(quiz.subtasks[c].id for c in s.children) for s in quiz.subtasks}
    assert children == {(0, 0): [(1, 0), (1, 1)], (1, 0): [(2, 0)], (1, 1): [(2, 1)], (2, 0): [], (2, 1): []}
    assert quiz.subtasks[quiz.root].id == (0, 0)
    transitions = {t.name: quiz.subtasks[t.target].name for t in quiz.transitions}
    assert transitions == {
        "switch_to_user_asks": "user_asks",
        "switch_to_robot_asks": "robot_asks",
        "stop_playing": "root",
    }


def test_stats_count_the_spaces(quiz: Domain) -> None:
    stats = analyse(quiz)
    assert (stats.variables, stats.verbal_actions, stats.nonverbal_actions, stats.subtasks) == (17, 80, 20, 5)
    propositional = math.prod(len(values) for values in TABLE_1.values()) * 80 * 20
    assert stats.propositional_state_actions == propositional
    assert 1e12 <= propositional < 1e13  # the paper's ~10^12
    assert stats.constrained_state_actions == sum(pairs for _, pairs in stats.per_subtask.values())
    assert 1e4 <= stats.constrained_state_actions < 1e5  # the paper's ~10^4, as counted here
