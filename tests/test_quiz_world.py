"""The Quiz world's fixes, each shown by the behaviour it fixes (docs/quiz-domain.md quotes the paper for
each).

- Only the user moves control across sub-dialogues (section 2: F "allows the user to navigate").
- The replies users give most are understood ("no" to "shall we stop?", "yes" to "so you want to keep
  playing?").
- A role switch continues the round's count of questions, so switching cannot make a game endless.
- The terminal reward is paid where "the user will be prompted to play again": at the end of a game round.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from hmarl.domain import dynamics
from hmarl.domain.hierarchy import settle
from hmarl.domain.spec import Domain
from hmarl.envs.dialogue import DialogueEnv
from hmarl.envs.quiz import QuizEnv
from hmarl.executor import Executor, Step
from hmarl.executor.turns import RandomPolicy
from hmarl.sim.config import SimConfig
from hmarl.sim.quiz import QuizUserSimulator, UserProfile, UserTurn


def state_with(domain: Domain, **values: str) -> tuple[int, ...]:
    state = list(domain.initial_state())
    for name, value in values.items():
        index = domain.variable(name)
        state[index] = domain.variables[index].values.index(value)
    return tuple(state)


def test_only_the_user_moves_control_across_sub_dialogues(quiz: Domain) -> None:
    """In 300 random dialogues, no robot action by itself triggers a model transition: replaying the robot's
    action's own effect never does; every transition taken follows the user's initiative or the user's yes."""
    env = QuizEnv()
    executor = Executor(env, RandomPolicy())
    rng = np.random.default_rng(0)
    taken = 0

    def check(step: Step) -> None:
        nonlocal taken
        assert not settle(quiz, step.stack, dynamics.after_action(quiz, step.state, step.verbal)).transitions
        if step.change.transitions:
            taken += 1
            assert env.last_turn is not None and env.last_turn.recognised_act in (
                "switch_role",
                "stop",
                "yes",
            )

    for episode in range(300):
        executor.run_episode(rng, learn=False, seed=episode, observer=check)
    assert taken > 20


def test_the_robot_cannot_end_or_switch_a_game_by_itself(quiz: Domain) -> None:
    for name in ("robot_asks", "user_asks"):
        game = quiz.subtask(name)
        allowed_anywhere = {quiz.verbal[game.verbal[v]].name for rule in game.rules for v in rule.verbal}
        assert not allowed_anywhere & {"Stop(PlayGame)", "SwitchRole(Question)", "SwitchRole(Answer)"}
    stop = quiz.verbal_index("Stop(PlayGame)")
    playing = state_with(quiz, QuizGame="playing", Asker="robot")
    assert quiz.describe(dynamics.after_action(quiz, playing, stop))["QuizGame"] == "playing"


def test_frequent_replies_are_understood(quiz: Domain, quiz_sim: SimConfig) -> None:
    """Every reply a user gives an action at least 10 % of the time is one the action expects (or a plain
    'okay' to an action that asks nothing); the answers and feedback a user gives count as expected."""
    for action in quiz.verbal:
        expected = {act for act, _ in action.responses}
        expected |= {"answer"} if "answer_correct" in expected else set()
        expected |= {"feedback"} if "feedback_correct" in expected else set()
        table = quiz_sim.verbal_responses.get(action.name, quiz_sim.verbal_responses["default"])
        for act, probability in table:
            if probability >= 0.1 and not (act == "ack" and not action.responses):
                assert act in expected, f"{action.name} does not understand {act!r} ({probability})"


@dataclass
class Saying:
    """A user who says the given acts, recognised perfectly."""

    domain: Domain
    acts: list[str]
    question: object = None
    said: list[str] = field(default_factory=list)

    def new_user(self, rng: np.random.Generator) -> UserProfile:
        return UserProfile("Anna", (0.0, 0.0), 0.0, {}, 1.0, 1.0)

    def respond(
        self, user: UserProfile, state: tuple[int, ...], verbal: int, gesture: int, rng: object
    ) -> UserTurn:
        act = self.acts.pop(0)
        return UserTurn(act, act, 0.95, gesture, self.domain.none_gesture, 0.95)


@pytest.mark.parametrize(
    ("action", "reply", "where", "variable", "value"),
    [
        (
            "Request(StopPlaying)",
            "no",
            {"QuizGame": "playing", "QuestionState": "confirmed"},
            "Confirmed",
            "no",
        ),
        (
            "Confirm(KeepPlaying)",
            "yes",
            {"QuizGame": "keepPlaying", "Salutation": "withName"},
            "Confirmed",
            "yes",
        ),
    ],
)
def test_a_common_answer_moves_the_dialogue_on(
    quiz: Domain, action: str, reply: str, where: dict[str, str], variable: str, value: str
) -> None:
    env = DialogueEnv(Saying(quiz, [reply]))
    env.reset(seed=0)
    env.state = state_with(quiz, **where)
    env._history = [env._seen(env.state)]
    _, reward, *_, info = env.step((quiz.verbal_index(action), quiz.none_gesture))
    assert quiz.describe(env.state)[variable] == value
    assert info["reward_components"].repeated_state == 0 and reward == 0


def test_a_role_switch_continues_the_rounds_count(quiz: Domain) -> None:
    """Two questions asked by the robot, then the user's switch: the user's round starts with those two
    counted, so its first question is the round's third and last."""
    start = quiz.verbal_index("Provide(StartGame)")
    interrupted = state_with(quiz, QuizGame="interrupted", Asker="user", Asked="q2", Correct="c1")
    after = quiz.describe(dynamics.after_action(quiz, interrupted, start))
    assert (after["QuizGame"], after["Asked"], after["Correct"]) == ("playing", "q2", "c1")
    fresh = quiz.describe(
        dynamics.after_action(quiz, state_with(quiz, QuizGame="keepPlaying", Asked="q3"), start)
    )
    assert (fresh["Asked"], fresh["MaxQuestions"]) == ("q0", "no")


def test_the_terminal_reward_is_paid_where_the_user_is_asked_to_play_again(quiz: Domain) -> None:
    """+10 on entering the end of a round (semiplayed: the root then asks "Do you want to keep playing?"), and
    nothing more at the closing."""
    env = DialogueEnv(Saying(quiz, ["ack", "ack"]))
    env.reset(seed=0)
    env.state = state_with(quiz, QuizGame="playing", ExpressedScore="yes", Rounds="r0", MaxQuestions="yes")
    env._history = [env._seen(env.state)]
    _, _, _, _, info = env.step((quiz.verbal_index("Stop(Question)"), quiz.none_gesture))
    assert quiz.describe(env.state)["QuizGame"] == "semiplayed"
    assert info["reward_components"].terminal == 10
    env.state = state_with(quiz, GameOver="yes", Salutation="withName")
    _, _, terminated, _, info = env.step((quiz.verbal_index("Salutation(Closing)"), quiz.none_gesture))
    assert terminated and info["reward_components"].terminal == 0


def test_a_switch_happy_user_cannot_make_a_game_endless(quiz: Domain, quiz_sim: SimConfig) -> None:
    """A user who switches roles whenever it may (once a question is done) still plays games of at most three
    questions per round, and cannot switch more often than questions end: over random dialogues with a robot
    choosing at random, no round asks more than three and no episode runs into the step cap."""
    config = SimConfig(
        **{**quiz_sim.__dict__, "initiatives": {"switch_role": (0.6, 0.6), "stop": (0.0, 0.0)}}
    )
    env = DialogueEnv(QuizUserSimulator(config))
    executor = Executor(env, RandomPolicy(), max_steps=400)
    rng = np.random.default_rng(3)
    asked = quiz.variable("Asked")
    for episode in range(60):
        switches = questions = 0

        def count(step: Step) -> None:
            nonlocal switches, questions
            switches += sum(name.startswith("switch") for name in step.change.transitions)
            after = quiz.describe(env.state)["QuestionState"]
            questions += after == "confirmed" != quiz.describe(step.state)["QuestionState"]
            assert env.state[asked] <= 3

        stats = executor.run_episode(rng, learn=False, seed=episode, observer=count)
        assert stats.terminated and not stats.truncated
        assert switches <= questions
