"""`make_env`: the primitive environment an experiment's `env` settings describe."""

from __future__ import annotations

from typing import TYPE_CHECKING

from hmarl.domain.loader import load_domain
from hmarl.envs.bound import BoundEnv
from hmarl.envs.quiz import QuizEnv
from hmarl.errors import ConfigError
from hmarl.executor import PrimitiveEnv
from hmarl.seeding import RunSeeds

if TYPE_CHECKING:
    from hmarl.config import ExperimentConfig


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
    return QuizEnv(
        domain=config.env.domain,
        sim=config.env.sim,
        users=config.env.users,
        reading=config.env.reading,
        user_seed=RunSeeds(seed).sequence("user"),
    )
