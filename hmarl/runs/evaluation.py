"""Evaluating a trained policy: greedily, without learning, from a run directory or a checkpoint file.

A run directory gives its configuration (run.json) and its learner (the learner's file, or its latest
checkpoint if training was stopped before the end); the learner must have been trained under that
configuration (domain, kind, gestures allowed), else it is an error, not a number. A checkpoint file carries
its own configuration.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from hmarl.domain.baselines import Restriction
from hmarl.domain.loader import load_domain
from hmarl.domain.spec import Domain
from hmarl.envs.base import PrimitiveEnv
from hmarl.envs.bound import BoundEnv
from hmarl.errors import ConfigError
from hmarl.executor import Executor
from hmarl.learners import Learner, make_learner
from hmarl.runs import checkpoints
from hmarl.runs.config import ExperimentConfig, parse_saved
from hmarl.runs.directory import holds_learner, read_run_info
from hmarl.runs.factory import make_env, make_executor, stamp, world_restriction
from hmarl.runs.restrictions import NEEDS_A_WORLD, make_restriction
from hmarl.seeding import RunSeeds
from hmarl.stats import ci95

EPISODES = 1000
"""Evaluation dialogues where a run has no start states to go through and none are asked for."""
DEFAULT_SEED = 1_000_003
"""Evaluation dialogues' seed: apart from any training seed, so that a policy meets dialogues it did not learn
on."""


@dataclass(frozen=True)
class Evaluation:
    mean_reward: float
    ci95: float | None
    """Half-width of the 95 % interval of the mean (`hmarl.stats.ci95`); None for a single episode."""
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


class TrainedRun:
    """A trained run as read (`load_run`): its experiment, seed, domain and learner, and the restriction of
    its gestures, made when first asked for. The oracle's and the population-fixed gestures ask a world's
    simulated users (`hmarl.runs.restrictions`): for those alone a world is built, once, and it is the run's
    `env()`."""

    def __init__(self, config: ExperimentConfig, seed: int, domain: Domain, learner: Learner) -> None:
        self.config = config
        self.seed = seed
        self.domain = domain
        self.learner = learner
        self._world: PrimitiveEnv | None = None

    @cached_property
    def restriction(self) -> Restriction | None:
        if self.config.agent.nonverbal not in NEEDS_A_WORLD:
            return make_restriction(self.config, self.domain)
        self._world = make_env(self.config, seed=self.seed, domain=self.domain)
        return world_restriction(self.config, self._world)

    def env(self) -> PrimitiveEnv:
        """The world of the run's restriction where it asks one, else a new one; its user is the run's."""
        if self.restriction is not None and self._world is not None:
            return self._world
        return make_env(self.config, seed=self.seed, domain=self.domain)

    def executor(self, env: PrimitiveEnv) -> Executor:
        """The run's greedy policy over `env` (one of `env()`'s), under its gestures' restriction."""
        return make_executor(self.config, self.learner, env, self.restriction)


def load_run(path: Path) -> TrainedRun:
    """A run directory, or a checkpoint file, as trained: its domain read once, its learner loaded, its
    gestures' restriction made (`TrainedRun`)."""
    if path.is_file() and path.suffix in (".yaml", ".yml"):
        raise ConfigError(
            str(path),
            "RUN",
            f"is an experiment file, not a run: train it first (hmarl train {path} --out DIR), then give DIR "
            "or one of its checkpoints",
        )
    if path.is_file():
        return _from_checkpoint(path)
    config, seed = read_run_info(path)
    domain = load_domain(config.env.domain)
    learner = make_learner(domain, config, seed=seed)
    try:
        learner.load(path, stamp=stamp(config, domain))
    except ValueError as error:
        latest = checkpoints.latest(path)
        if latest is None or holds_learner(path):
            raise ConfigError(str(path), f"agent ({config.agent.kind})", str(error)) from None
        return _from_checkpoint(latest, domain)
    return TrainedRun(config, seed, domain, learner)


def _from_checkpoint(path: Path, domain: Domain | None = None) -> TrainedRun:
    payload = checkpoints.read(path)
    config = parse_saved(payload["experiment"], file=str(path), base=path.parent.parent)
    seed = int(payload["seed"])
    domain = load_domain(config.env.domain) if domain is None else domain
    learner = make_learner(domain, config, seed=seed)
    try:
        learner.load_state_dict(payload["learner"])
    except ValueError as error:
        raise ConfigError(str(path), "learner", str(error)) from None
    return TrainedRun(config, seed, domain, learner)


def evaluate(path: Path, *, episodes: int | None = None, seed: int = DEFAULT_SEED) -> Evaluation:
    """The greedy policy's mean reward with its 95 % interval, and each reward component's mean.

    On a bound domain with known start states (Taxi), every start state once unless `episodes` is given;
    otherwise `episodes` (default `EPISODES`) episodes from `seed`, with the run's own user.
    """
    if episodes is not None and episodes < 1:
        raise ConfigError(
            "command line", "--episodes", f"expected a whole number of at least 1, got {episodes}"
        )
    trained = load_run(path)
    env = trained.env()
    executor = trained.executor(env)
    streams = RunSeeds(seed)  # the evaluation's own dialogues and ties; the user is the run's
    rng = streams.generator("exploration")
    if isinstance(env, BoundEnv) and episodes is None:
        played = [executor.run_episode(rng, explore=False, learn=False, start=s) for s in env.start_states]
    else:
        count = EPISODES if episodes is None else episodes
        played = [
            executor.run_episode(
                rng, explore=False, learn=False, seed=streams.integer("dialogues") if n == 0 else None
            )
            for n in range(count)
        ]
    values = np.array([episode.reward for episode in played])
    names = getattr(env, "reward_components", ())
    components = {
        name: float(np.mean([episode.components.get(name, 0.0) for episode in played])) for name in names
    }
    return Evaluation(
        mean_reward=float(values.mean()), ci95=ci95(values), episodes=len(values), components=components
    )
