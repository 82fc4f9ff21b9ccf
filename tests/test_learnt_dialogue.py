"""A learnt policy, talking with a user it understands perfectly, plays the dialogue of the paper's Table 2.

The user replies as the robot's action asks (its name, yes, the choice of who asks, right answers, a question
with its choices), says "Now I want to ask you" after the robot's first feedback on an answer and "I want to
stop playing" after the robot's first answer has been confirmed, and liked the game; every reply is recognised
with confidence 0.95. The greedy policy learnt by the joint tabular learner must then take the dialogue
through Table 2's phases in order.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from hmarl.domain.spec import Domain
from hmarl.envs.dialogue import DialogueEnv
from hmarl.executor.turns import Turn, play_dialogue
from hmarl.paths import CONFIGS
from hmarl.runs.config import load_experiment
from hmarl.runs.restrictions import make_restriction
from hmarl.runs.training import train
from hmarl.sim.config import Question
from hmarl.sim.quiz import UserProfile, UserTurn

REPLIES = {
    "name": "name",
    "answer_correct": "answer_correct",
    "question_with_answers": "question_with_answers",
    "feedback_correct": "feedback_correct",
    "answers_given": "answers_given",
    "answer_given": "answer_given",
}


@dataclass
class PerfectUser:
    domain: Domain
    switched: bool = False
    stopped: bool = False
    question: Question | None = None
    acts: list[str] = field(default_factory=list)

    def new_user(self, rng: np.random.Generator) -> UserProfile:
        return UserProfile("Charles", (0.0, 0.0), 0.0, {}, 1.0, 1.0)

    def begin_dialogue(self) -> None:
        self.switched = self.stopped = False
        self.question = Question(
            "What does water become at zero degrees?", ("condensation", "ice", "steam"), "ice"
        )

    def respond(
        self, user: UserProfile, state: tuple[int, ...], verbal: int, gesture: int, rng: object
    ) -> UserTurn:
        action = self.domain.verbal[verbal]
        expected = [act for act, _ in action.responses]
        described = self.domain.describe(state)
        if not self.switched and action.name.startswith("Feedback(") and described["QuizGame"] == "playing":
            act, self.switched = "switch_role", True
        elif self.switched and not self.stopped and action.name == "Acknowledgement(CorrectAnswer)":
            act, self.stopped = "stop", True
        elif action.name == "Request(Asker)":
            act = "robot_asks"
        elif "yes" in expected:
            act = "yes"
        else:
            act = next((REPLIES[a] for a in expected if a in REPLIES), "ack")
        self.acts.append(act)
        return UserTurn(act, act, 0.95, self.domain.none_gesture, self.domain.none_gesture, 0.95)


Phase = tuple[str, Callable[[Turn], bool]]
PHASES: list[Phase] = [
    ("greeting", lambda t: t.verbal == "Salutation(Greeting)"),
    ("name", lambda t: t.verbal in ("Salutation(Name)", "Acknowledgement(Name)", "Confirm(Name)")),
    ("offer to play", lambda t: t.verbal in ("Request(PlayGame)", "Apology(PlayGame)")),
    ("instructions", lambda t: t.verbal in ("Provide(Play)", "Accept(Play)")),
    ("choice of asker", lambda t: t.verbal == "Request(Asker)"),
    ("a question", lambda t: t.verbal in ("Provide(Question)", "Provide(Answers)")),
    ("feedback", lambda t: t.verbal.startswith("Feedback(") and "Answer" in t.verbal),
    ("the user's role switch", lambda t: "switch_to_user_asks" in t.transitions),
    ("the user's question", lambda t: t.verbal == "Request(Question)"),
    ("the user's stop", lambda t: "stop_playing" in t.transitions),
    ("game fun", lambda t: t.verbal == "Request(GameFun)"),
    ("closing", lambda t: t.verbal == "Salutation(Closing)"),
]


@pytest.mark.slow
def test_the_learnt_policy_plays_table_2_with_a_user_it_understands(quiz: Domain, tmp_path: Path) -> None:
    config = load_experiment(CONFIGS / "experiments" / "quiz_joint_tabular.yaml")
    result = train(config, out=tmp_path / "run", episodes=10_000, seed=0)
    user = PerfectUser(quiz)
    env = DialogueEnv(user)
    turns = play_dialogue(env, result.learner, seed=0, restriction=make_restriction(config, quiz))
    position = 0
    for turn in turns:
        while position < len(PHASES) and PHASES[position][1](turn):
            position += 1
    reached = [name for name, _ in PHASES[:position]]
    shown = [(t.verbal, t.user_act, t.transitions) for t in turns]
    assert position == len(PHASES), f"stopped after {reached}: {shown}"
    assert turns[-1].verbal == "Salutation(Closing)"
