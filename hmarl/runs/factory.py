"""The pieces of a run, from its experiment's settings: its world (`make_env`), its executor (`make_executor`),
and what a saved learner was trained under (`stamp`). Learners come from `hmarl.learners.make_learner`."""

from __future__ import annotations

from typing import Any

from hmarl.domain.baselines import make_restriction
from hmarl.domain.loader import load_domain
from hmarl.envs.base import PrimitiveEnv
from hmarl.envs.bound import BoundEnv
from hmarl.envs.simulated import SimulatedEnv
from hmarl.errors import ConfigError
from hmarl.executor import Executor, Policy
from hmarl.runs.config import ExperimentConfig
from hmarl.seeding import RunSeeds


def make_env(config: ExperimentConfig, *, seed: int) -> PrimitiveEnv:
    """The domain's bound gymnasium environment, or its dialogue environment with the configured user simulator,
    its user drawn from the `user` stream of the run seeded `seed` (`hmarl.seeding`)."""
    domain = load_domain(config.env.domain)
    if domain.environment is not None:
        return BoundEnv(domain)
    if config.env.sim is None:
        raise ConfigError(
            config.file, "env.sim", "missing: a domain without a bound environment needs a simulator"
        )
    return SimulatedEnv(
        domain=config.env.domain,
        sim=config.env.sim,
        users=config.env.users,
        reading=config.env.reading,
        user_seed=RunSeeds(seed).sequence("user"),
        sim_settings=config.env.sim_settings,
        sim_given=config.file,
    )


def make_executor(config: ExperimentConfig, policy: Policy, env: PrimitiveEnv) -> Executor:
    """The executor of an experiment: its step cap and its baseline's gesture restriction."""
    return Executor(
        env,
        policy,
        gamma=config.agent.learner.gamma,
        max_steps=config.env.max_steps,
        restriction=make_restriction(config, env),
    )


def stamp(config: ExperimentConfig) -> dict[str, Any]:
    """What a saved learner must have been trained under to be used with `config`: its domain, its kind, and
    which gestures it was allowed (a joint table is no verbal-only one)."""
    agent = config.agent
    return {
        "domain": load_domain(config.env.domain).name,
        "kind": agent.kind,
        "nonverbal": agent.nonverbal,
        "handcoded": None if agent.handcoded is None else agent.handcoded.name,
    }
