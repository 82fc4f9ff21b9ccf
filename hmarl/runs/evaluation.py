"""Evaluating a trained policy: greedily, without learning, from a run directory or a checkpoint file.

A run directory gives its configuration (run.json) and its learner (the learner's file, or its latest
checkpoint if training was stopped before the end); the learner must have been trained under that configuration
(domain, kind, gestures allowed), else it is an error, not a number. A checkpoint file carries its own
configuration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hmarl.envs.bound import BoundEnv
from hmarl.errors import ConfigError
from hmarl.learners import Learner, make_learner
from hmarl.runs import checkpoints
from hmarl.runs.config import ExperimentConfig, parse_saved
from hmarl.runs.directory import holds_learner, read_run_info
from hmarl.runs.factory import make_env, make_executor, stamp
from hmarl.seeding import RunSeeds

DEFAULT_SEED = 1_000_003
"""Evaluation dialogues' seed: apart from any training seed, so that a policy meets dialogues it did not learn on."""


@dataclass(frozen=True)
class Evaluation:
    mean_reward: float
    ci95: float | None
    """Half-width of the 95 % interval of the mean (normal approximation); None for a single episode."""
    episodes: int
    components: dict[str, float] = field(default_factory=dict)
    """Mean per episode of each reward component the domain defines."""

    def as_json(self) -> dict[str, Any]:
        return {
            "mean_reward": self.mean_reward,
            "ci95": self.ci95,
            "episodes": self.episodes,
            "components": self.components,
        }


def load_run(path: Path) -> tuple[ExperimentConfig, int, Learner]:
    """The configuration, seed and learner of a run directory, or of a checkpoint file."""
    if path.is_file() and path.suffix in (".yaml", ".yml"):
        raise ConfigError(
            str(path), "RUN", f"is an experiment file, not a run: train it first (hmarl train {path} --out DIR), "
            "then give DIR or one of its checkpoints",
        )  # fmt: skip
    if path.is_file():
        return _from_checkpoint(path)
    config, seed = read_run_info(path)
    learner = make_learner(make_env(config, seed=seed).domain, config, seed=seed)
    try:
        learner.load(path, stamp=stamp(config))
    except ValueError as error:
        latest = checkpoints.latest(path)
        if latest is None or holds_learner(path):
            raise ConfigError(str(path), f"agent ({config.agent.kind})", str(error)) from None
        return _from_checkpoint(latest)
    return config, seed, learner


def _from_checkpoint(path: Path) -> tuple[ExperimentConfig, int, Learner]:
    payload = checkpoints.read(path)
    config = parse_saved(payload["experiment"], file=str(path), base=path.parent.parent)
    seed = int(payload["seed"])
    learner = make_learner(make_env(config, seed=seed).domain, config, seed=seed)
    try:
        learner.load_state_dict(payload["learner"])
    except ValueError as error:
        raise ConfigError(str(path), "learner", str(error)) from None
    return config, seed, learner


def evaluate(path: Path, *, episodes: int | None = None, seed: int = DEFAULT_SEED) -> Evaluation:
    """The greedy policy's mean reward with its 95 % interval, and each reward component's mean.

    On a bound domain with known start states (Taxi), every start state once unless `episodes` is given;
    otherwise `episodes` (default 1000) episodes from `seed`, with the run's own user.
    """
    if episodes is not None and episodes < 1:
        raise ConfigError(
            "command line", "--episodes", f"expected a whole number of at least 1, got {episodes}"
        )
    config, train_seed, learner = load_run(path)
    env = make_env(config, seed=train_seed)
    executor = make_executor(config, learner, env)
    streams = RunSeeds(seed)  # the evaluation's own dialogues and ties; the user is the run's
    rng = streams.generator("exploration")
    if isinstance(env, BoundEnv) and episodes is None:
        runs = [executor.run_episode(rng, explore=False, learn=False, start=s) for s in env.start_states]
    else:
        count = 1000 if episodes is None else episodes
        runs = [
            executor.run_episode(
                rng, explore=False, learn=False, seed=streams.integer("dialogues") if n == 0 else None
            )
            for n in range(count)
        ]
    values = np.array([run.reward for run in runs])
    spread = 1.96 * float(values.std(ddof=1)) / math.sqrt(len(values)) if len(values) > 1 else None
    names = getattr(env, "reward_components", ())
    components = {name: float(np.mean([run.components.get(name, 0.0) for run in runs])) for name in names}
    return Evaluation(
        mean_reward=float(values.mean()), ci95=spread, episodes=len(values), components=components
    )
