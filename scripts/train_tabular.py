"""Tabular HSMQ-learning on the Quiz, the whole algorithm in one page, in the manner of CleanRL.

The hierarchy is walked by the library's rollout (`Executor.rollout`: which subtask is in control, the model
transitions, which actions in progress completed); everything else is here: one Q-table per subtask over the
allowed joint actions (verbal, non-verbal), epsilon-greedy choice, and the SMDP update of section 2,

    Q(s, a) += alpha * (R + gamma**tau * max_{a' allowed in s'} Q(s', a') - Q(s, a)),  alpha = 100 / (100 + n)

with n the earlier updates of (s, a) and no bootstrap where the subtask ended. It learns exactly what `hmarl
train configs/experiments/quiz_joint_tabular.yaml` learns (a test checks it, Q-value for Q-value), without the
checkpoints, resume and run directory. Copy it to try an idea.

    python scripts/train_tabular.py --episodes 3000 --seed 1 --epsilon 0.05
    tensorboard --logdir runs
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmarl.domain.conditions import State
from hmarl.domain.spec import AllowedActions, JointAction, Subtask
from hmarl.envs.quiz import QuizEnv
from hmarl.executor import EpisodeStats, Executor
from hmarl.learners.base import explore_draw, greedy_position
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS
from hmarl.runs.monitor import Monitor
from hmarl.seeding import RunSeeds


@dataclass(frozen=True)
class Args:
    episodes: int = 3000
    """Episodes to train for."""
    seed: int = 0
    """The run's root seed: the user, the dialogues and exploration each draw from a stream of it."""
    gamma: float = 0.99
    """Discount (Figure 2's)."""
    epsilon: float = 0.01
    """Exploration rate (Figure 2's)."""
    initial_q: float = 0.01
    """Value of a joint action never updated (Figure 2's)."""
    alpha_scale: float = 100.0
    """alpha = alpha_scale / (alpha_scale + n): Figure 2's 100 / (100 + tau), n counted per (s, a)."""
    max_steps: int = 200
    """Cap on exchanges per dialogue."""
    log_every: int = 50
    """At most this many episodes per TensorBoard point."""
    out: str = "runs"
    """Where the run's directory goes."""


class Tables:
    """Per subtask, Q(s, a) and the number of updates of (s, a); a joint action never updated is
    `initial_q`."""

    def __init__(self, args: Args) -> None:
        self.args = args
        self.q: dict[tuple[int, State, JointAction], float] = {}
        self.visits: dict[tuple[int, State, JointAction], int] = defaultdict(int)

    def value(self, subtask: Subtask, state: State, action: JointAction) -> float:
        return self.q.get((subtask.index, state, action), self.args.initial_q)

    def act(
        self,
        subtask: Subtask,
        state: State,
        allowed: AllowedActions,
        rng: np.random.Generator,
        *,
        explore: bool,
    ) -> JointAction:
        """Epsilon-greedy over the allowed joint actions, ties broken at random."""
        pairs = allowed.pairs
        explored = explore_draw(len(pairs), rng, self.args.epsilon) if explore else None
        if explored is not None:
            return pairs[explored]
        return pairs[greedy_position([self.value(subtask, state, a) for a in pairs], rng)]


def main(args: Args) -> Tables:
    run = Path(args.out) / f"quiz__tabular__{args.seed}__{int(time.time())}"
    writer = Monitor(run, log_every=args.log_every, episodes=args.episodes)
    writer.text("config", "|setting|value|\n|-|-|\n" + "\n".join(f"|{k}|{v}|" for k, v in vars(args).items()))

    seeds = RunSeeds(args.seed)  # one root seed, spawned into named streams (hmarl.seeding)
    env = QuizEnv(domain=QUIZ_DOMAIN, sim=QUIZ_USERS, user_seed=seeds.sequence("user"))
    tables = Tables(args)
    executor = Executor(env, tables, gamma=args.gamma, max_steps=args.max_steps)
    rng = seeds.generator("exploration")

    started, rewards = time.perf_counter(), []
    for episode in range(args.episodes):
        rollout = executor.rollout(rng, seed=seeds.integer("dialogues") if episode == 0 else None)
        for step in rollout:
            for subtask, t in step.transitions:  # the SMDP transitions this step completed
                next_values = [tables.value(subtask, t.next_state, a) for a in t.next_allowed.pairs]
                target = t.reward + args.gamma**t.tau * (0.0 if t.terminal else max(next_values))
                key = (subtask.index, t.state, t.action)
                alpha = args.alpha_scale / (args.alpha_scale + tables.visits[key])
                current = tables.value(subtask, t.state, t.action)
                tables.q[key] = current + alpha * (target - current)
                tables.visits[key] += 1
        stats: EpisodeStats = rollout.stats
        rewards.append(stats.reward)
        writer.episode(episode + 1, stats, args.epsilon)
        if (episode + 1) % 500 == 0:
            print(f"episode {episode + 1}: mean reward of the last 500 {np.mean(rewards[-500:]):.2f}")

    writer.close()
    print(f"{args.episodes} episodes in {time.perf_counter() - started:.1f} s; TensorBoard in {run}")
    return tables


def parse() -> Args:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    for field in dataclasses.fields(Args):
        parser.add_argument(
            f"--{field.name.replace('_', '-')}", type=type(field.default), default=field.default
        )
    return Args(**vars(parser.parse_args()))


if __name__ == "__main__":
    main(parse())
