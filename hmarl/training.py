"""Training and evaluating one learner on one domain: the linear loop behind `hmarl train` and `evaluate`.

`make_*` build the pieces from an `ExperimentConfig`; `train` runs the episodes and writes, atomically, the run's
`run.json` (the resolved configuration and seed), `episodes.csv` (one row per episode: reward, length, each
reward component) and the learner's own files (`qtables.json` for the tabular learner, `weights.pt` for the
neural one); `evaluate` runs the greedy policy of a saved run. Nothing here depends on which learner it is.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hmarl.baselines import GestureRestriction, handcoded, verbal_only
from hmarl.config import ExperimentConfig, parse_experiment
from hmarl.domain.loader import load_domain
from hmarl.domain.spec import Domain
from hmarl.envs.bound import BoundEnv
from hmarl.envs.quiz import QuizEnv
from hmarl.errors import ConfigError
from hmarl.executor import EpisodeStats, Executor, PrimitiveEnv
from hmarl.files import write_json_atomic, write_text_atomic
from hmarl.learners import Learner, make_learner

COLUMNS = (
    "episode",
    "reward",
    "length",
    "correct_answer",
    "terminal",
    "repeated_state",
    "imitation",
    "truncated",
)


def make_env(config: ExperimentConfig, *, user_seed: int | None) -> PrimitiveEnv:
    domain = load_domain(config.env.domain)
    if domain.environment is not None:
        return BoundEnv(domain, max_steps=config.env.max_steps)
    if config.env.sim is None:
        raise ConfigError(
            config.file, "env.sim", "missing: a domain without a bound environment needs a simulator"
        )
    return QuizEnv(
        domain=config.env.domain,
        sim=config.env.sim,
        users=config.env.users,
        user_seed=user_seed,
        max_steps=config.env.max_steps,
    )


def make_restriction(config: ExperimentConfig, domain: Domain) -> GestureRestriction | None:
    if config.agent.nonverbal == "verbal_only":
        return verbal_only(domain)
    if config.agent.nonverbal == "handcoded":
        assert config.agent.handcoded is not None
        return handcoded(domain, config.agent.handcoded)
    return None


def make_executor(config: ExperimentConfig, learner: Learner, env: PrimitiveEnv) -> Executor:
    return Executor(
        env, learner, max_steps=config.env.max_steps, restriction=make_restriction(config, env.domain)
    )


@dataclass(frozen=True)
class TrainResult:
    out: Path
    rewards: np.ndarray
    learner: Learner

    def mean_last(self, count: int = 1000) -> float:
        return float(np.mean(self.rewards[-count:]))


def train(
    config: ExperimentConfig, *, out: Path, episodes: int | None = None, seed: int | None = None
) -> TrainResult:
    """Train from scratch; the same configuration and seed give the same run, bit for bit."""
    episodes = config.train.episodes if episodes is None else episodes
    seed = config.train.seed if seed is None else seed
    env = make_env(config, user_seed=seed)
    learner = make_learner(env.domain, config, seed=seed)
    executor = make_executor(config, learner, env)
    rng = np.random.default_rng([seed, 0])
    rows: list[EpisodeStats] = []
    for episode in range(episodes):
        rows.append(executor.run_episode(rng, seed=seed if episode == 0 else None))
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "run.json", {"config": config.as_dict(), "seed": seed, "episodes": episodes})
    write_text_atomic(out / "episodes.csv", episodes_csv(rows))
    learner.save(out)
    return TrainResult(out=out, rewards=np.array([r.reward for r in rows]), learner=learner)


def episodes_csv(rows: list[EpisodeStats]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    for number, row in enumerate(rows):
        parts = row.components
        writer.writerow(
            [number, repr(row.reward), row.steps]
            + [repr(parts.get(name, 0.0)) for name in COLUMNS[3:7]]
            + [int(row.truncated)]
        )
    return buffer.getvalue()


@dataclass(frozen=True)
class Evaluation:
    mean_reward: float
    ci95: float
    episodes: int

    def as_json(self) -> dict[str, Any]:
        return {"mean_reward": self.mean_reward, "ci95": self.ci95, "episodes": self.episodes}


def load_run(run: Path) -> tuple[ExperimentConfig, int, Learner]:
    """The configuration, seed and learner of a run directory written by `train`."""
    file = str(run / "run.json")
    try:
        saved = json.loads((run / "run.json").read_text())
        config = parse_experiment(saved["config"], file=file, base=run)
        seed = saved["seed"]
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, TypeError, KeyError) as error:
        raise ConfigError(file, "<file>", f"not a training run ({error})") from None
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(file, "seed", f"expected a whole number of at least 0, got {seed!r}")
    domain = load_domain(config.env.domain)
    learner = make_learner(domain, config, seed=seed)
    try:
        learner.load(run)
    except ValueError as error:
        raise ConfigError(str(run), config.agent.kind, str(error)) from None
    return config, seed, learner


def evaluate(run: Path, *, episodes: int | None = None, seed: int = 1_000_003) -> Evaluation:
    """The greedy policy's mean reward, with the 95 % confidence interval of the mean (normal approximation).

    On a bound domain with known start states (Taxi), every start state once unless `episodes` is given;
    otherwise `episodes` (default 1000) episodes from `seed`, with the run's own user.
    """
    config, train_seed, learner = load_run(run)
    env = make_env(config, user_seed=train_seed)
    executor = make_executor(config, learner, env)
    rng = np.random.default_rng([seed, 1])
    if isinstance(env, BoundEnv) and episodes is None:
        rewards = [
            executor.run_episode(rng, explore=False, learn=False, start=s).reward for s in env.start_states
        ]
    else:
        count = 1000 if episodes is None else episodes
        rewards = [
            executor.run_episode(rng, explore=False, learn=False, seed=seed if n == 0 else None).reward
            for n in range(count)
        ]
    values = np.array(rewards)
    spread = 1.96 * float(values.std(ddof=1)) / math.sqrt(len(values)) if len(values) > 1 else float("nan")
    return Evaluation(mean_reward=float(values.mean()), ci95=spread, episodes=len(values))
