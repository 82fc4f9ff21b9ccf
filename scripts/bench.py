"""Speed benchmarks: a table of rates measured side by side in one run (not a test; machines are noisy).

    python scripts/bench.py [--steps N] [--repeats R]

Two pairs, each a measurement of hmarl and an anchor taken in the same run, with their ratio:

- environment: QuizEnv.step with random joint actions, against gymnasium Taxi's raw `env.step` (the
  unwrapped environment, no wrappers);
- learning: primitive steps/s of hierarchical tabular HSMQ training on the Quiz (executor, simulator and
  learning together), against plain-Python flat tabular Q-learning on Taxi (the simplest thing a user could
  write: a numpy Q-table, epsilon-greedy, one update per step).

Each rate is the best of R interleaved repeats, so that a burst of load on a shared machine does not decide it.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from hmarl.envs.quiz import QuizEnv
from hmarl.executor import Executor
from hmarl.learners.tabular import TabularLearner


def stepping(env: gym.Env[Any, Any], actions: list[Any]) -> Callable[[], float]:
    """Steps/s of `env.step` over a fixed list of actions, resetting at episode ends."""
    env.reset(seed=0)

    def run() -> float:
        start = time.perf_counter()
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        return len(actions) / (time.perf_counter() - start)

    return run


def quiz_steps(steps: int) -> Callable[[], float]:
    rng = np.random.default_rng(0)
    verbal, gestures = rng.integers(80, size=steps), rng.integers(20, size=steps)
    return stepping(QuizEnv(max_steps=200), [(int(v), int(g)) for v, g in zip(verbal, gestures, strict=True)])


def taxi_steps(steps: int) -> Callable[[], float]:
    rng = np.random.default_rng(0)
    return stepping(gym.make("Taxi-v4").unwrapped, [int(a) for a in rng.integers(6, size=steps)])


def quiz_training(steps: int) -> Callable[[], float]:
    env = QuizEnv(max_steps=200)
    learner = TabularLearner(env.domain)
    executor = Executor(env, learner, max_steps=200)
    rng = np.random.default_rng(0)
    executor.run_episode(rng, seed=0)

    def run() -> float:
        done = 0
        start = time.perf_counter()
        while done < steps:
            done += executor.run_episode(rng).steps
        return done / (time.perf_counter() - start)

    return run


def taxi_flat_q_learning(steps: int) -> Callable[[], float]:
    env = gym.make("Taxi-v4").unwrapped
    q = np.zeros((500, 6))
    rng = np.random.default_rng(0)
    alpha, gamma, epsilon = 0.1, 0.99, 0.1

    def run() -> float:
        state, _ = env.reset(seed=int(rng.integers(2**31)))
        start = time.perf_counter()
        for _ in range(steps):
            action = int(rng.integers(6)) if rng.random() < epsilon else int(np.argmax(q[state]))
            next_state, reward, terminated, truncated, _ = env.step(action)
            future = 0.0 if terminated else gamma * q[next_state].max()
            q[state, action] += alpha * (float(reward) + future - q[state, action])
            state = next_state
            if terminated or truncated:
                state, _ = env.reset()
        return steps / (time.perf_counter() - start)

    return run


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    pairs = [
        ("QuizEnv.step", quiz_steps(args.steps), "Taxi-v4 env.step", taxi_steps(args.steps)),
        (
            "Quiz HSMQ training",
            quiz_training(args.steps),
            "Taxi flat Q-learning",
            taxi_flat_q_learning(args.steps),
        ),
    ]
    print(
        f"{'measured':<22} {'steps/s':>10} {'us/step':>8}   {'anchor, same run':<22} {'steps/s':>10} {'ratio':>6}"
    )
    for name, run, anchor_name, anchor in pairs:
        best = anchor_best = 0.0
        for _ in range(args.repeats):
            best = max(best, run())
            anchor_best = max(anchor_best, anchor())
        print(
            f"{name:<22} {best:>10,.0f} {1e6 / best:>8.1f}   {anchor_name:<22} {anchor_best:>10,.0f}"
            f" {best / anchor_best:>6.2f}"
        )


if __name__ == "__main__":
    main()
