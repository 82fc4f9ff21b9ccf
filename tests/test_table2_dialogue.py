"""A scripted policy and a scripted user play the paper's Table 2 dialogue end to end on the executor.

Each robot turn is checked against the constraints of the subtask in control (the executor walks the
hierarchy's transitions and terminations), and each step's reward against section 3's function, by hand.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hmarl.domain.conditions import State
from hmarl.domain.spec import AllowedActions, Domain, JointAction, Subtask
from hmarl.envs.dialogue import DialogueEnv
from hmarl.executor import Executor, Step
from hmarl.executor.contract import SubtaskTransition
from hmarl.sim.config import Question
from hmarl.sim.quiz import UserProfile, UserTurn


@dataclass
class ScriptedUser:
    """A simulator that replies with a fixed list of (act, gesture), recognised perfectly with confidence
    0.9."""

    domain: Domain
    replies: list[tuple[str, str]]

    def new_user(self, rng: np.random.Generator) -> UserProfile:
        return UserProfile("Charles", (0.0, 0.0), 1.0, {"default": 0}, 1.0, 1.0)

    def next_question(self, rng: np.random.Generator) -> Question:
        return Question(
            "What is a typical magic instrument?", ("guitar", "drums", "violin", "flute"), "flute"
        )

    def respond(
        self, user: UserProfile, state: tuple[int, ...], verbal: int, gesture: int, rng: object
    ) -> UserTurn:
        act, gesture_name = self.replies.pop(0)
        index = self.domain.nonverbal_index(gesture_name)
        return UserTurn(act, act, 0.9, index, index, 0.9)


# (subtask in control, verbal action or child, robot gesture, user act, user gesture, expected reward)
# Rewards: +1 when the gestures match (and are not None), +10 on a correct answer; the +10 of a terminal state
# is paid at the end of a whole game round, which this dialogue (switched, then stopped) never reaches.
# fmt: off
TABLE_2 = [
    ("root", "Salutation(Greeting)", "Hello", "name", "Hello", 1),           # Hi, my name is NAO, ...
    ("root", "Salutation(Name)", "HandShake", "ack", "HandShake", 1),        # Nice to meet you Charles.
    ("root", "Request(PlayGame)", "OpenRightArm", "yes", "None", 0),         # Do you want to play ...?
    ("root", "Provide(Play)", "None", "ack", "None", 0),                     # One of us asks questions ...
    ("root", "Request(Asker)", "OpenLeftArm", "robot_asks", "OpenLeftArm", 1),  # ... shall I ask you?
    ("root", "Accept(Asker)", "NodYes", "ack", "NodYes", 1),
    ("root", "robot_asks", None, None, None, None),
    ("robot_asks", "Provide(StartGame)", "None", "ack", "None", 0),
    ("robot_asks", "ask_question", None, None, None, None),
    ("ask_question", "Provide(Answers)", "OpenRightArm", "answer_incorrect", "Thinking", 0),
     # magic instrument?
    ("ask_question", "Classify(Answer)", "Thinking", "ack", "Thinking", 1),
    ("ask_question", "Feedback(IncorrectAnswer)", "NodNo", "answer_correct", "None", 0),
     # not quite right ...
    ("ask_question", "Classify(Answer)", "Thinking", "ack", "Wait", 10),
    ("ask_question", "Feedback(CorrectAnswer)", "NodYes", "switch_role", "NodYes", 1),  # Good / Now I ask you
    ("user_asks", "Provide(StartGame)", "OpenRightArm", "ack", "None", 0),   # Let's do it like that.
    ("user_asks", "answer_question", None, None, None, None),
    ("answer_question", "Request(Question)", "OpenLeftArm", "question_with_answers", "None", 0),  # water ...?
    ("answer_question", "Retrieve(Answer)", "Thinking", "ack", "Thinking", 1),
    ("answer_question", "Provide(Answer)", "OpenRightArm", "feedback_correct", "None", 10),
     # That is correct.
    ("answer_question", "Acknowledgement(CorrectAnswer)", "Success", "ack", "Success", 1),
    ("user_asks", "Request(ContinuePlaying)", "OpenLeftArm", "stop", "None", 0),  # I want to stop playing.
    ("root", "Request(GameFun)", "OpenRightArm", "yes", "None", 0),          # Did you like playing ...?
    ("root", "Accept(Fun)", "NodYes", "ack", "NodYes", 1),                   # I am glad to hear that.
    ("root", "Salutation(Closing)", "Bye", "ack", "Bye", 1),                 # ... see you soon. Bye!
]
# fmt: on


@dataclass
class ScriptedRobot:
    """A policy that plays the robot's side of `TABLE_2`, checking that each choice is made by the subtask the
    table says is in control and is allowed by its constraints there."""

    domain: Domain
    script: list[tuple[str, str, str | None]]
    gamma: float = 1.0

    def act(
        self, subtask: Subtask, state: State, allowed: AllowedActions, rng: object, *, explore: bool
    ) -> JointAction:
        expected_subtask, choice, gesture = self.script.pop(0)
        assert subtask.name == expected_subtask, choice
        if gesture is None:
            joint = (subtask.child_slot(self.domain.subtask(choice).index), subtask.none_slot)
        else:
            verbal, nonverbal = self.domain.verbal_index(choice), self.domain.nonverbal_index(gesture)
            joint = (subtask.verbal.index(verbal), subtask.nonverbal.index(nonverbal))
        assert joint in allowed.pairs, f"{choice} with {gesture} is not allowed in {subtask.name}"
        return joint

    def learn(self, subtask: Subtask, transition: SubtaskTransition) -> None:
        return None


def test_table_2_dialogue_end_to_end(quiz: Domain) -> None:
    replies = [
        (act, gesture) for _, _, _, act, gesture, _ in TABLE_2 if act is not None and gesture is not None
    ]
    env = DialogueEnv(ScriptedUser(quiz, replies))
    robot = ScriptedRobot(quiz, [(subtask, choice, gesture) for subtask, choice, gesture, *_ in TABLE_2])
    steps: list[Step] = []
    stats = Executor(env, robot).run_episode(
        np.random.default_rng(0), learn=False, seed=0, observer=steps.append
    )
    assert robot.script == []
    assert stats.terminated and not stats.truncated
    expected = [(choice, r) for _, choice, gesture, _, _, r in TABLE_2 if gesture is not None]
    for step, (choice, reward) in zip(steps, expected, strict=True):
        assert quiz.verbal[step.verbal].name == choice
        assert step.info["reward_components"].repeated_state == 0, choice
        assert step.reward == reward, (choice, step.info["reward_components"])
    assert steps[-1].change.stack == ()
    assert [name for step in steps for name in step.change.transitions] == [
        "switch_to_user_asks",
        "stop_playing",
    ]
    assert stats.reward == sum(r for *_, r in TABLE_2 if r is not None) == 30
    described = quiz.describe(env.state)
    assert described["Salutation"] == "closing" and described["GameFun"] == "yes"


def test_repeating_a_state_costs_ten(quiz: Domain) -> None:
    env = DialogueEnv(ScriptedUser(quiz, [("ack", "None")] * 4))
    env.reset(seed=0)
    greeting, again = (
        quiz.verbal_index("Salutation(Greeting)"),
        quiz.verbal_index("Salutation(ContinuePlaying)"),
    )
    none = quiz.none_gesture
    _, first, *_ = env.step((greeting, none))  # none -> greeting (the user's name is not heard)
    _, same, *_ = env.step((greeting, none))  # greeting -> greeting: s[t+1] = s[t]
    _, away, *_ = env.step((again, none))  # greeting -> regreeting
    _, back, *_ = env.step((greeting, none))  # regreeting -> greeting: s[t+1] = s[t-1]
    assert (first, same, away, back) == (0, -10, 0, -10)
