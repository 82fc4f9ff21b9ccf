"""Tabular HSMQ-learning on the Quiz, in one page: the domain, the user simulator, the executor, the learner,
TensorBoard, and the loop. Copy it to try an idea; `hmarl train` does the same with checkpoints and resume.

    python scripts/train_tabular.py --episodes 3000 --seed 1 --epsilon 0.05
    tensorboard --logdir runs
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmarl.envs.quiz import QuizEnv
from hmarl.executor import Executor
from hmarl.learners import TabularConfig, TabularLearner
from hmarl.monitor import Monitor
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS
from hmarl.seeding import RunSeeds


@dataclass(frozen=True)
class Args:
    episodes: int = 3000
    """Episodes to train for."""
    seed: int = 0
    """Seeds the user, the dialogues and exploration."""
    gamma: float = 0.99
    """Discount (Figure 2's)."""
    epsilon: float = 0.01
    """Exploration rate (Figure 2's)."""
    alpha_scale: float = 100.0
    """alpha = alpha_scale / (alpha_scale + the subtask's updates): Figure 2's 100 / (100 + tau)."""
    max_steps: int = 200
    """Cap on exchanges per dialogue."""
    log_every: int = 50
    """Episodes per TensorBoard point."""
    out: str = "runs"
    """Where the run's directory goes."""


def parse() -> Args:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    for field in dataclasses.fields(Args):
        parser.add_argument(
            f"--{field.name.replace('_', '-')}", type=type(field.default), default=field.default
        )
    return Args(**vars(parser.parse_args()))


def main() -> None:
    args = parse()
    run = Path(args.out) / f"quiz__tabular__{args.seed}__{int(time.time())}"
    writer = Monitor(run, log_every=args.log_every)
    writer.text("config", "|setting|value|\n|-|-|\n" + "\n".join(f"|{k}|{v}|" for k, v in vars(args).items()))

    seeds = RunSeeds(args.seed)  # one root seed, spawned into named streams (hmarl.seeding)
    env = QuizEnv(domain=QUIZ_DOMAIN, sim=QUIZ_USERS, user_seed=seeds.sequence("user"))
    learner = TabularLearner(
        env.domain, TabularConfig(gamma=args.gamma, epsilon=args.epsilon, alpha_scale=args.alpha_scale)
    )
    executor = Executor(env, learner, max_steps=args.max_steps)
    rng = seeds.generator("exploration")

    started, rewards = time.perf_counter(), []
    for episode in range(args.episodes):
        stats = executor.run_episode(rng, seed=seeds.integer("dialogues") if episode == 0 else None)
        rewards.append(stats.reward)
        writer.episode(episode + 1, stats, learner.epsilon)
        if (episode + 1) % 500 == 0:
            print(f"episode {episode + 1}: mean reward of the last 500 {np.mean(rewards[-500:]):.2f}")

    writer.close()
    learner.save(run)
    print(f"{args.episodes} episodes in {time.perf_counter() - started:.1f} s; run in {run}")


if __name__ == "__main__":
    main()
