"""Speed benchmarks: a table of rates measured side by side in one run (not a test; machines are noisy).

    python scripts/bench.py [--steps N] [--repeats R]

Rows: QuizEnv.step with random joint actions, and, as the anchor measured in the same run, gymnasium Taxi's
raw `env.step` (the unwrapped environment, no wrappers), with the ratio of the two. Each rate is the best of
R interleaved repeats, so that a burst of load on a shared machine does not decide the figure.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

from hmarl.envs.quiz import QuizEnv


def quiz_steps(steps: int) -> Callable[[], float]:
    env = QuizEnv(max_steps=200)
    rng = np.random.default_rng(0)
    actions = [
        (int(v), int(g))
        for v, g in zip(rng.integers(80, size=steps), rng.integers(20, size=steps), strict=True)
    ]
    env.reset(seed=0)

    def run() -> float:
        start = time.perf_counter()
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        return steps / (time.perf_counter() - start)

    return run


def taxi_steps(steps: int) -> Callable[[], float]:
    env = gym.make("Taxi-v4").unwrapped
    rng = np.random.default_rng(0)
    actions = [int(a) for a in rng.integers(6, size=steps)]
    env.reset(seed=0)

    def run() -> float:
        start = time.perf_counter()
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        return steps / (time.perf_counter() - start)

    return run


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    benches = {"QuizEnv.step": quiz_steps(args.steps), "Taxi-v4 env.step (anchor)": taxi_steps(args.steps)}
    best = dict.fromkeys(benches, 0.0)
    for _ in range(args.repeats):
        for name, run in benches.items():
            best[name] = max(best[name], run())
    quiz, taxi = best["QuizEnv.step"], best["Taxi-v4 env.step (anchor)"]
    print(f"{'benchmark':<28} {'steps/s':>12} {'us/step':>9}")
    for name, rate in best.items():
        print(f"{name:<28} {rate:>12,.0f} {1e6 / rate:>9.1f}")
    print(f"{'ratio QuizEnv / Taxi':<28} {quiz / taxi:>12.2f}")


if __name__ == "__main__":
    main()
