"""Neural HSMQ-learning on the Quiz, in one page: the domain, the user simulator, the executor, a network per
subtask (factored verbal and non-verbal heads, on TorchRL), TensorBoard, and the loop. Copy it to try an idea;
`hmarl train` does the same with checkpoints and resume.

    python scripts/train_neural.py --episodes 3000 --seed 1 --head factored_lowrank
    tensorboard --logdir runs
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # small networks: one thread is fastest
os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")

import numpy as np

from hmarl.envs.quiz import QuizEnv
from hmarl.executor import Executor
from hmarl.learners import NeuralConfig, NeuralLearner
from hmarl.monitor import Monitor
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS
from hmarl.seeding import RunSeeds


@dataclass(frozen=True)
class Args:
    episodes: int = 3000
    """Episodes to train for."""
    seed: int = 0
    """Seeds the user, the dialogues, exploration, the initial weights and replay sampling."""
    head: str = "factored"
    """factored (Q_v + Q_nv), factored_lowrank (plus a rank-k interaction) or joint."""
    hidden: int = 64
    """Width of the one hidden layer."""
    lr: float = 1e-3
    """Adam's learning rate."""
    batch_size: int = 64
    """Transitions per update."""
    epsilon: float = 0.01
    """Exploration rate (Figure 2's)."""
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
    run = Path(args.out) / f"quiz__neural__{args.seed}__{int(time.time())}"
    writer = Monitor(run, log_every=args.log_every)
    writer.text("config", "|setting|value|\n|-|-|\n" + "\n".join(f"|{k}|{v}|" for k, v in vars(args).items()))

    seeds = RunSeeds(args.seed)  # one root seed, spawned into named streams (hmarl.seeding)
    env = QuizEnv(domain=QUIZ_DOMAIN, sim=QUIZ_USERS, user_seed=seeds.sequence("user"))
    config = NeuralConfig(
        head=args.head,  # type: ignore[arg-type]
        hidden=(args.hidden,),
        lr=args.lr,
        batch_size=args.batch_size,
        epsilon=args.epsilon,
    )
    learner = NeuralLearner(env.domain, config, seed=args.seed)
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
