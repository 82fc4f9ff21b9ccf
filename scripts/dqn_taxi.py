"""A single-file DQN on gymnasium's Taxi, in the style of CleanRL's `dqn.py`: the anchor `scripts/bench.py`
measures hmarl's neural Taxi against (rows `cleanrl_dqn_taxi`).

    python scripts/dqn_taxi.py [--total-timesteps N] [--hidden 120 84] [--eval-every N] ...

The defaults are CleanRL's published `dqn.py` settings (an MLP of [120, 84], Adam at 2.5e-4, a buffer of
10,000, batch 128, gamma 0.99, a hard copy of the target every 500 steps, epsilon from 1 to 0.05 over half the
run, 10,000 steps before learning, an update every 10 steps, the squared TD error). The observation, Taxi's
state number, is fed one-hot (500 inputs). The replay buffer is numpy arrays (CleanRL borrows
Stable-Baselines3's). It prints steps/s and, every `--eval-every` steps, the greedy policy's mean return over
Taxi's 300 start states.
"""

from __future__ import annotations

import argparse
import copy
import itertools
import os
import time
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym
import numpy as np
import torch
from torch import nn

TaxiTables = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def taxi_tables(env: Any) -> TaxiTables:
    """Taxi's start states and its deterministic next state, reward and end by (state, action)."""
    states, actions = env.observation_space.n, env.action_space.n
    follow, reward, done = (np.zeros((states, actions), dtype=kind) for kind in (np.int64, np.float64, bool))
    for state in range(states):
        for action in range(actions):
            ((_, follow[state, action], reward[state, action], done[state, action]),) = env.P[state][action]
    return np.flatnonzero(env.initial_state_distrib), follow, reward, done


def greedy_return(values: Any, tables: TaxiTables, limit: int = 200) -> float:
    """The mean undiscounted return of the greedy policy of `values` (state numbers [N] to Q [N, 6]) from each
    of Taxi's start states once, at most `limit` steps (Taxi's time limit): all 300 episodes stepped together.
    """
    starts, follow, reward, done = tables
    state, total, running = starts.copy(), np.zeros(len(starts)), np.ones(len(starts), dtype=bool)
    for _ in range(limit):
        action = np.asarray(values(state)).argmax(1)
        total += np.where(running, reward[state, action], 0.0)
        running &= ~done[state, action]
        state = follow[state, action]
        if not running.any():
            break
    return float(total.mean())


def train(args: argparse.Namespace) -> dict[str, Any]:
    """One run: its steps/s, its gradient steps, and the greedy returns it was evaluated at."""
    rng = np.random.default_rng(args.seed)
    torch.manual_seed(args.seed)
    env: Any = gym.make("Taxi-v4")
    tables = taxi_tables(env.unwrapped)
    width, actions, sizes = (
        env.observation_space.n,
        env.action_space.n,
        [env.observation_space.n, *args.hidden],
    )
    layers = [part for a, b in itertools.pairwise(sizes) for part in (nn.Linear(a, b), nn.ReLU())]
    q_network = nn.Sequential(*layers, nn.Linear(sizes[-1], actions))
    target = copy.deepcopy(q_network)
    optimizer = torch.optim.Adam(q_network.parameters(), lr=args.learning_rate)
    eye = torch.eye(width)
    size = args.buffer_size
    stored = {
        "s": np.zeros(size, np.int64),
        "a": np.zeros(size, np.int64),
        "r": np.zeros(size, np.float32),
        "next": np.zeros(size, np.int64),
        "done": np.zeros(size, np.float32),
    }
    history, updates = [], 0
    state, _ = env.reset(seed=args.seed)
    start = time.perf_counter()
    for step in range(args.total_timesteps):
        decay = args.exploration_fraction * args.total_timesteps
        epsilon = max(args.end_e, args.start_e + (args.end_e - args.start_e) * step / decay)
        if rng.random() < epsilon:
            action = int(rng.integers(actions))
        else:
            with torch.no_grad():
                action = int(q_network(eye[state]).argmax())
        after, reward, terminated, truncated, _ = env.step(action)
        at = step % size
        for key, value in (("s", state), ("a", action), ("r", reward), ("next", after), ("done", terminated)):
            stored[key][at] = value
        state = env.reset()[0] if terminated or truncated else after
        if step > args.learning_starts and step % args.train_frequency == 0:
            index = torch.from_numpy(rng.integers(min(step + 1, size), size=args.batch_size))
            batch = {key: torch.from_numpy(column)[index] for key, column in stored.items()}
            with torch.no_grad():
                best = target(eye[batch["next"]]).amax(1)
                aim = batch["r"] + args.gamma * best * (1 - batch["done"])
            value = q_network(eye[batch["s"]]).gather(1, batch["a"][:, None]).squeeze(1)
            loss = nn.functional.mse_loss(value, aim)
            optimizer.zero_grad()
            loss.backward()  # type: ignore[no-untyped-call]
            optimizer.step()
            updates += 1
        if step % args.target_network_frequency == 0:
            with torch.no_grad():
                for aimed, learnt in zip(target.parameters(), q_network.parameters(), strict=True):
                    aimed.lerp_(learnt, args.tau)
        if args.eval_every and (step + 1) % args.eval_every == 0:
            with torch.no_grad():
                greedy = greedy_return(lambda s: q_network(eye[torch.from_numpy(s)]).numpy(), tables)
            history.append((step + 1, greedy))
    elapsed = time.perf_counter() - start
    return {"steps_per_s": args.total_timesteps / elapsed, "updates": updates, "history": history}


def arguments(given: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    for name, default in (
        ("seed", 1),
        ("total-timesteps", 500_000),
        ("learning-rate", 2.5e-4),
        ("buffer-size", 10_000),
        ("gamma", 0.99),
        ("tau", 1.0),
        ("target-network-frequency", 500),
        ("batch-size", 128),
        ("start-e", 1.0),
        ("end-e", 0.05),
        ("exploration-fraction", 0.5),
        ("learning-starts", 10_000),
        ("train-frequency", 10),
        ("eval-every", 0),
    ):
        parser.add_argument(f"--{name}", type=type(default), default=default)
    parser.add_argument("--hidden", type=int, nargs="*", default=[120, 84])
    return parser.parse_args(given)


if __name__ == "__main__":
    result = train(arguments())
    print(f"{result['steps_per_s']:,.0f} steps/s, {result['updates']:,} gradient steps")
    for step, greedy in result["history"]:
        print(f"step {step}: greedy return {greedy:.2f}")
