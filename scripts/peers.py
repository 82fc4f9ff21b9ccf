"""hmarl's neural Taxi against two flat DQNs on the same machine: Stable-Baselines3's and a CleanRL-style loop
(`scripts/dqn_taxi.py`), with the settings matched where they can be (`scripts/bench.py`'s Taxi rows).

Matched: an MLP of one hidden layer of 64 (ReLU) per network, one-hot inputs; Adam at 1e-3; a buffer of
50,000; batch 64; 500 transitions before learning; one gradient step per 4 transitions; gradient norm clipped
at 10 (the CleanRL-style loop does not clip); epsilon from 1 to 0.05 over 50,000 (SB3 and CleanRL: environment
steps; hmarl: its subtasks' exploring choices, which outnumber the steps); gamma 0.99. Not matched, by design:
- the inputs: a flat DQN sees Taxi's state number one-hot (500 inputs); each of hmarl's seven subtasks sees
  the variables it has (2 to 4) one-hot (10 to 18 inputs);
- the networks: a flat DQN has one; hmarl one per subtask, each updated on its own transitions (a step
  completes one transition, and sometimes a parent's too, so hmarl makes a little more than one update per 4
  steps: the rows count them);
- the target: SB3 and hmarl move it 0.01 of the way after every gradient step (SB3's tau 0.01 every 4 steps);
  the CleanRL-style loop copies it every 500 steps, as CleanRL does;
- the loss: Huber (SB3's, and hmarl's `smooth_l1`); the CleanRL-style loop the squared error.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import dqn_taxi
import gymnasium as gym
import numpy as np
import torch

OPTIMUM = 7.93
"""The mean return of an optimal Taxi policy over the 300 start states (docs/neural.md)."""


@dataclass(frozen=True)
class Matched:
    """The settings the three share."""

    lr: float = 1e-3
    buffer: int = 50_000
    batch: int = 64
    starts: int = 500
    every: int = 4
    decay: int = 50_000
    gamma: float = 0.99


MATCHED = Matched()


def sb3_taxi(steps: int, *, eval_every: int = 0, seed: int = 0) -> dict[str, Any]:
    """Stable-Baselines3's DQN on Taxi-v4 for `steps` steps: steps/s (evaluations excluded), gradient steps,
    and the greedy return every `eval_every` steps."""
    from stable_baselines3 import DQN

    env = gym.make("Taxi-v4")
    tables = dqn_taxi.taxi_tables(env.unwrapped)
    model = DQN(
        "MlpPolicy",
        env,
        learning_rate=MATCHED.lr,
        buffer_size=MATCHED.buffer,
        learning_starts=MATCHED.starts,
        batch_size=MATCHED.batch,
        tau=0.01,
        gamma=MATCHED.gamma,
        train_freq=MATCHED.every,
        gradient_steps=1,
        target_update_interval=MATCHED.every,
        exploration_fraction=min(1.0, MATCHED.decay / steps),
        exploration_initial_eps=1.0,
        exploration_final_eps=0.05,
        max_grad_norm=10.0,
        policy_kwargs={"net_arch": [64]},
        seed=seed,
        device="cpu",
    )
    history: list[tuple[int, float]] = []
    spent = [0.0]

    def evaluate(_locals: dict[str, Any], _globals: dict[str, Any]) -> bool:
        """After every step (SB3 calls a function given as a callback with the loop's variables)."""
        if eval_every and model.num_timesteps % eval_every == 0:
            begun = time.perf_counter()
            with torch.no_grad():
                values = lambda s: model.q_net(torch.from_numpy(s)).numpy()  # noqa: E731
                history.append((model.num_timesteps, dqn_taxi.greedy_return(values, tables)))
            spent[0] += time.perf_counter() - begun
        return True

    start = time.perf_counter()
    model.learn(total_timesteps=steps, callback=evaluate)
    elapsed = time.perf_counter() - start - spent[0]
    return {"steps_per_s": steps / elapsed, "updates": int(model._n_updates), "history": history}


def cleanrl_taxi(steps: int, *, eval_every: int = 0, seed: int = 0) -> dict[str, Any]:
    """The CleanRL-style loop with the matched settings (its own target and loss)."""
    given = {
        "seed": seed,
        "total-timesteps": steps,
        "learning-rate": MATCHED.lr,
        "buffer-size": MATCHED.buffer,
        "batch-size": MATCHED.batch,
        "learning-starts": MATCHED.starts,
        "train-frequency": MATCHED.every,
        "exploration-fraction": min(1.0, MATCHED.decay / steps),
        "gamma": MATCHED.gamma,
        "eval-every": eval_every,
    }
    arguments = [part for key, value in given.items() for part in (f"--{key}", str(value))]
    return dqn_taxi.train(dqn_taxi.arguments([*arguments, "--hidden", "64"]))


def hmarl_taxi(steps: int, *, eval_every: int = 0, seed: int = 0) -> dict[str, Any]:
    """hmarl's neural Taxi (`taxi_neural.yaml` with the matched settings) for at least `steps` primitive steps
    (whole episodes): steps/s (evaluations excluded), gradient steps over all subtasks' networks, and the
    greedy return over the 300 start states at the first episode end after every `eval_every` steps."""
    from hmarl.envs.bound import BoundEnv
    from hmarl.learners.factory import make_learner
    from hmarl.paths import CONFIGS
    from hmarl.runs.config import load_experiment
    from hmarl.runs.factory import make_env, make_executor

    neural = {
        "lr": MATCHED.lr,
        "buffer_size": MATCHED.buffer,
        "batch_size": MATCHED.batch,
        "learning_starts": MATCHED.starts,
        "update_every": MATCHED.every,
        "epsilon": 0.05,
        "epsilon_decay": MATCHED.decay,
        "gamma": MATCHED.gamma,
        "loss": "smooth_l1",
        "hidden": [64],
        "grad_clip": 10.0,
        "target": "soft",
        "target_rate": 0.01,
    }
    overrides = [(f"agent.neural.{key}", value, "scripts/peers.py") for key, value in neural.items()]
    config = load_experiment(CONFIGS / "experiments" / "taxi_neural.yaml", overrides=overrides)
    env = make_env(config, seed=seed)
    assert isinstance(env, BoundEnv)  # Taxi's
    learner = make_learner(env.domain, config, seed=seed)
    executor = make_executor(config, learner, env)
    rng, greedy = (
        np.random.default_rng(seed),
        np.random.default_rng(seed + 1),
    )  # greedy: the evaluations' ties
    done = updates = 0
    history: list[tuple[int, float]] = []
    spent = 0.0
    start = time.perf_counter()
    while done < steps:
        stats = executor.run_episode(rng, seed=seed if done == 0 else None)
        done += stats.steps
        updates += len(stats.measured)
        if eval_every and done // eval_every > len(history):
            begun = time.perf_counter()
            runs = [
                executor.run_episode(greedy, explore=False, learn=False, start=s) for s in env.start_states
            ]
            history.append((done, float(np.mean([run.reward for run in runs]))))
            spent += time.perf_counter() - begun
    elapsed = time.perf_counter() - start - spent
    return {"steps_per_s": done / elapsed, "updates": updates, "steps": done, "history": history}


def first_at_optimum(history: list[tuple[int, float]]) -> int | None:
    """The first evaluated step whose greedy return is the optimum (to rounding), or None."""
    return next((step for step, greedy in history if greedy >= OPTIMUM - 0.005), None)
