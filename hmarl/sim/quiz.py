"""The Quiz user simulator: the core simulator (`hmarl.sim.users`) with the simulator file's `quiz:`
extension.

A question is drawn from the bank when the robot starts one; a user's ability to answer (with and without the
choices shown) is drawn with the user; the tables' pseudo-acts resolve per user and question: `answer` to a
correct or incorrect answer by the user's ability, `feedback` to correct or incorrect feedback by the robot's
own accuracy.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hmarl.domain.conditions import State
from hmarl.sim.config import Question, QuizExtension, SimConfig
from hmarl.sim.readings import Reading
from hmarl.sim.users import UserProfile, UserSimulator, UserTurn

__all__ = ["QuizUserSimulator", "UserProfile", "UserTurn"]


class QuizUserSimulator(UserSimulator):
    """Replies to the robot's joint actions in the Quiz domain of `config.domain` (`UserSimulator`), with the
    questions, answers and accuracies of `config.quiz`."""

    def __init__(self, config: SimConfig, reading: Reading | None = None) -> None:
        if config.quiz is None:
            raise ValueError(f"{config.file}: quiz: missing: the Quiz simulator needs the `quiz:` extension")
        super().__init__(config, reading)
        self.quiz: QuizExtension = config.quiz
        self.question: Question | None = None
        """The question of the bank being asked now (None before the first)."""

    def _ability(self, uniform: Callable[[tuple[float, float]], float]) -> dict[str, float]:
        return {
            "p_correct_with_answers": uniform(self.quiz.p_correct_with_answers),
            "p_correct_without_answers": uniform(self.quiz.p_correct_without_answers),
        }

    def next_question(self, rng: np.random.Generator) -> Question:
        return self.quiz.questions[int(rng.integers(len(self.quiz.questions)))]

    def begin_dialogue(self) -> None:
        self.question = None

    def observe_action(self, before: State, after: State, rng: np.random.Generator) -> None:
        """Draw the next question from the bank when the robot's action starts one."""
        started = self.quiz.new_question_when
        if started.holds(after) and not started.holds(before):
            self.question = self.next_question(rng)

    def _resolve(self, act: str, user: UserProfile, state: State) -> str:
        if act not in ("answer", "feedback"):
            return act
        uniform = self._draws.uniform
        quiz = self.quiz
        with_answers = quiz.choices_shown_when.holds(state)
        if act == "answer":
            p = user.p_correct_with_answers if with_answers else user.p_correct_without_answers
            assert p is not None
            return "answer_correct" if uniform() < p else "answer_incorrect"
        p = quiz.robot_accuracy_with_answers if with_answers else quiz.robot_accuracy_without_answers
        return "feedback_correct" if uniform() < p else "feedback_incorrect"
