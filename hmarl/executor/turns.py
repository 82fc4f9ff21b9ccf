"""One dialogue through the hierarchy, turn by turn, in the manner of the paper's Table 2.

`play_dialogue` runs one episode on the executor (the one walker of the call stack) without learning, and
turns each primitive step it observes into a `Turn`: who was in control, what the robot said and did, what the
user said and did, what was recognised, the reward's parts and the control changes. `hmarl simulate` prints
them (`render`); the tests play whole dialogues with scripted or random policies.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from hmarl.domain.baselines import Restriction
from hmarl.domain.conditions import State
from hmarl.domain.spec import AllowedActions, JointAction, Subtask
from hmarl.envs.dialogue import DialogueEnv, RewardComponents
from hmarl.executor import Executor, Step
from hmarl.executor.contract import Policy
from hmarl.seeding import RunSeeds
from hmarl.sim.render import DialogueContext, fill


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
    """The reward's parts (the domain's: `hmarl.envs.dialogue.components_type`)."""
    transitions: tuple[str, ...]


_LABELS = {"correct_answer": "answer", "repeated_state": "repeat"}
"""The shorter names a turn's line gives the Quiz's reward parts."""


class RandomPolicy:
    """Picks one of the allowed joint actions uniformly (the `hmarl simulate` robot without a policy)."""

    def act(
        self,
        subtask: Subtask,
        state: State,
        allowed: AllowedActions,
        rng: np.random.Generator,
        *,
        explore: bool,
    ) -> JointAction:
        return allowed.pairs[int(rng.integers(len(allowed.pairs)))]


class TurnRecorder:
    """An executor observer that writes each step of a dialogue as a `Turn`."""

    def __init__(self, env: DialogueEnv) -> None:
        self.env = env
        self.turns: list[Turn] = []

    def __call__(self, step: Step) -> None:
        env, domain, info = self.env, self.env.domain, step.info
        turn = env.last_turn
        assert turn is not None
        user = env.user
        context = DialogueContext(
            name=user.name if user is not None else "friend",
            question=env.question,
            user_correct=turn.act != "answer_incorrect",
        )
        self.turns.append(
            Turn(
                subtask=step.subtask.label,
                verbal=domain.verbal[step.verbal].name,
                gesture=domain.nonverbal[step.nonverbal].name,
                robot_says=fill(domain.verbal[step.verbal].utterance, context),
                user_act=turn.act,
                user_says=fill(domain.user_acts.get(turn.act, turn.act), context),
                user_gesture=info["user_gesture"],
                recognised_act=turn.recognised_act,
                recognised_gesture=info["recognised_gesture"],
                act_confidence=turn.act_confidence,
                reward=info["reward_components"],
                transitions=step.change.transitions,
            )
        )


def play_dialogue(
    env: DialogueEnv,
    policy: Policy,
    *,
    seed: int,
    max_steps: int = 200,
    restriction: Restriction | None = None,
) -> list[Turn]:
    """Play one episode of `env` from `reset(seed=seed)` with `policy`'s greedy choices under the constraints
    (and the baseline's gesture restriction, if any); at most `max_steps` exchanges.

    The dialogue and the policy's ties come from the `dialogues` and `exploration` streams of `seed`
    (`hmarl.seeding`), so that the same seed gives the same dialogue.
    """
    recorder = TurnRecorder(env)
    executor = Executor(env, policy, max_steps=max_steps, restriction=restriction)
    streams = RunSeeds(seed)
    executor.run_episode(
        streams.generator("exploration"),
        explore=False,
        learn=False,
        seed=streams.integer("dialogues"),
        observer=recorder,
    )
    return recorder.turns


def render(turns: Sequence[Turn]) -> Iterator[str]:
    """The dialogue as `hmarl simulate` prints it: per turn the subtask in control, the robot's utterance and
    gesture, the user's (with what was misrecognised) and the reward's parts, then the total reward."""
    total = 0.0
    for number, turn in enumerate(turns, start=1):
        total += turn.reward.total
        heard = "" if turn.recognised_act == turn.user_act else f" [heard as {turn.recognised_act}]"
        if turn.recognised_gesture != turn.user_gesture:
            heard += f" [seen as <{turn.recognised_gesture}>]"
        yield f"{number:3d} {turn.subtask}"
        yield f"    robot: {turn.robot_says}  <{turn.gesture}>"
        confidence = f"(confidence {turn.act_confidence:.2f})"
        yield f"    user:  {turn.user_says}  <{turn.user_gesture}>{heard} {confidence}"
        parts = turn.reward
        named = ", ".join(f"{_LABELS.get(n, n)} {v:+g}" for n, v in zip(parts._fields, parts, strict=True))
        yield (
            f"    reward {parts.total:+g} ({named})"
            + (f"  -> {', '.join(turn.transitions)}" if turn.transitions else "")
        )
    yield f"total reward {total:+g}"
