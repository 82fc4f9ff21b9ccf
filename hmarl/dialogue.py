"""Running one dialogue through the hierarchy with a given choice of joint actions, turn by turn.

This walks the call stack of subtasks the way the executor does (a child is entered from its parent's verbal
slot; after each primitive step the model transitions and terminations of `hmarl.domain.hierarchy` apply), but
it learns nothing: it is how `hmarl simulate` and the tests play whole dialogues with a scripted or random
policy.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from hmarl.baselines import GestureRestriction
from hmarl.domain.hierarchy import Stack, settle
from hmarl.domain.spec import Subtask
from hmarl.envs.dialogue import DialogueEnv, RewardComponents
from hmarl.learners.base import Learner
from hmarl.render import DialogueContext, fill

Choose = Callable[[Subtask, tuple[tuple[int, int], ...], np.random.Generator], tuple[int, int]]
"""A policy: from a subtask and its allowed `(verbal_slot, nonverbal_slot)` pairs, pick one."""


@dataclass(frozen=True)
class Turn:
    """One primitive exchange: who was in control, what the robot did and said, what the user did."""

    subtask: str
    verbal: str
    gesture: str
    robot_says: str
    user_act: str
    user_says: str
    user_gesture: str
    recognised_act: str
    recognised_gesture: str
    act_confidence: float
    reward: RewardComponents
    transitions: tuple[str, ...]


def random_choice(
    subtask: Subtask, allowed: tuple[tuple[int, int], ...], rng: np.random.Generator
) -> tuple[int, int]:
    return allowed[int(rng.integers(len(allowed)))]


def greedy_choice(
    learner: Learner, env: DialogueEnv, restriction: GestureRestriction | None = None
) -> Choose:
    """A trained learner's greedy policy, under the baseline's gesture restriction if it was trained with one."""

    def choose(
        subtask: Subtask, allowed: tuple[tuple[int, int], ...], rng: np.random.Generator
    ) -> tuple[int, int]:
        actions = subtask.allowed_actions(env.state)
        if restriction is not None:
            actions = restriction.restrict_actions(subtask, actions)
        return learner.act(subtask, subtask.project(env.state), actions, rng, explore=False)

    return choose


def play_dialogue(
    env: DialogueEnv, choose: Choose, *, seed: int, max_steps: int | None = None
) -> Iterator[Turn]:
    """Play one episode of `env` from `reset(seed=seed)`, choosing with `choose` under the constraints.

    The policy's generator is derived from the seed, apart from the environment's, so that the same seed
    gives the same dialogue.
    """
    domain = env.domain
    env.reset(seed=seed)
    rng = np.random.default_rng([seed, 1])
    stack: Stack = (domain.root,)
    steps = 0
    while stack and (max_steps is None or steps < max_steps):
        subtask = domain.subtasks[stack[-1]]
        allowed = subtask.allowed(env.state)
        if not allowed:
            raise RuntimeError(f"{subtask.label} allows no joint action in {domain.describe(env.state)}")
        verbal_slot, nonverbal_slot = choose(subtask, allowed, rng)
        if (verbal_slot, nonverbal_slot) not in allowed:
            raise ValueError(
                f"{subtask.label}: joint action {(verbal_slot, nonverbal_slot)} is not allowed here"
            )
        child = subtask.slot_child(verbal_slot)
        if child is not None:
            stack = (*stack, child)
            continue
        verbal = subtask.verbal[verbal_slot]
        gesture = subtask.nonverbal[nonverbal_slot]
        question_before = env.question
        _, _, terminated, truncated, info = env.step((verbal, gesture))
        steps += 1
        turn = env.last_turn
        assert turn is not None
        change = settle(domain, stack, env.state)
        stack = change.stack
        context = _context(env, turn.act)
        question = question_before if env.question is None else env.question
        said = domain.verbal[verbal].utterance
        yield Turn(
            subtask=subtask.label,
            verbal=domain.verbal[verbal].name,
            gesture=domain.nonverbal[gesture].name,
            robot_says=fill(said, DialogueContext(**{**context.__dict__, "question": question})),
            user_act=turn.act,
            user_says=fill(domain.user_acts.get(turn.act, turn.act), context),
            user_gesture=info["user_gesture"],
            recognised_act=turn.recognised_act,
            recognised_gesture=info["recognised_gesture"],
            act_confidence=turn.act_confidence,
            reward=info["reward_components"],
            transitions=change.transitions,
        )
        if terminated or truncated:
            break


def _context(env: DialogueEnv, act: str) -> DialogueContext:
    user = env.user
    return DialogueContext(
        name=user.name if user is not None else "friend",
        question=env.question,
        user_correct=act != "answer_incorrect",
    )
