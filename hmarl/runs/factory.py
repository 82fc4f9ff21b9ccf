"""The pieces of a run, from its experiment's settings and its domain, read once where the run is built: its
world (`make_env`), its executor (`make_executor`), and what a saved learner was trained under (`stamp`).
Learners come from `hmarl.learners.make_learner`, gesture restrictions from `hmarl.runs.restrictions`."""

from __future__ import annotations

from typing import Any

from hmarl.domain.baselines import Restriction
from hmarl.domain.loader import load_domain
from hmarl.domain.spec import Domain
from hmarl.envs.base import PrimitiveEnv
from hmarl.envs.bound import BoundEnv
from hmarl.envs.dialogue import DialogueEnv
from hmarl.envs.simulated import SimulatedEnv
from hmarl.errors import ConfigError
from hmarl.executor import Executor, Policy
from hmarl.runs.config import ExperimentConfig
from hmarl.runs.restrictions import make_restriction
from hmarl.seeding import RunSeeds
from hmarl.sim.config import load_sim_config


def make_env(config: ExperimentConfig, *, seed: int, domain: Domain | None = None) -> PrimitiveEnv:
    """The domain's bound gymnasium environment, or its dialogue environment with the configured user
    simulator, its user drawn from the `user` stream of the run seeded `seed` (`hmarl.seeding`). The domain
    file (unless `domain` is given, as read) and the simulator file are each read once, here."""
    domain = load_domain(config.env.domain) if domain is None else domain
    if domain.environment is not None:
        return BoundEnv(domain)
    if config.env.sim is None:
        raise ConfigError(
            config.file, "env.sim", "missing: a domain without a bound environment needs a simulator"
        )
    sim = load_sim_config(config.env.sim, domain=domain, settings=config.env.sim_settings, given=config.file)
    return SimulatedEnv(
        domain,
        sim,
        users=config.env.users,
        reading=config.env.reading,
        user_seed=RunSeeds(seed).sequence("user"),
    )


def world_restriction(config: ExperimentConfig, env: PrimitiveEnv) -> Restriction | None:
    """The experiment's gesture restriction over `env` (whose simulated users the oracle and the
    population-fixed gestures ask)."""
    return make_restriction(config, env.domain, env if isinstance(env, DialogueEnv) else None)


def make_executor(
    config: ExperimentConfig, policy: Policy, env: PrimitiveEnv, restriction: Restriction | None = None
) -> Executor:
    """The executor of an experiment over `env`: its step cap and its gesture restriction (`restriction`, made
    over `env` where none is given)."""
    return Executor(
        env,
        policy,
        gamma=config.agent.learner.gamma,
        max_steps=config.env.max_steps,
        restriction=world_restriction(config, env) if restriction is None else restriction,
    )


def stamp(config: ExperimentConfig, domain: Domain) -> dict[str, Any]:
    """What a saved learner must have been trained under to be used with `config`: its domain, its kind, and
    which gestures it was allowed (a joint table is no verbal-only one)."""
    agent = config.agent
    return {
        "domain": domain.name,
        "kind": agent.kind,
        "nonverbal": agent.nonverbal,
        "handcoded": None if agent.handcoded is None else agent.handcoded.name,
    }
