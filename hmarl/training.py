"""Training one learner on one domain: the loop behind `hmarl train`, with checkpoints and exact resume.

The pieces are built by the factories beside what they make (`make_env`, `make_learner`, `make_executor`).
`train` runs a new run into a run directory
(`hmarl.runs`): episodes.csv grows as it goes, TensorBoard points (`hmarl.monitor`), a checkpoint
every `train.checkpoint_every` (`hmarl.checkpoints`), the learner's files at the end. `resume` continues a run
from its last checkpoint exactly as if it had never stopped: the rows the stopped run wrote after that checkpoint
are dropped and made again, the same. Ctrl-C (SIGINT) stops at the end of the episode under way, with a
checkpoint. Nothing here depends on which learner it is.
"""

from __future__ import annotations

import dataclasses
import signal
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np

from hmarl import checkpoints
from hmarl.config import ExperimentConfig, parse_experiment
from hmarl.envs import make_env
from hmarl.errors import ConfigError
from hmarl.executor import EpisodeStats, Executor, PrimitiveEnv, make_executor
from hmarl.learners import Learner, make_learner, stamp
from hmarl.monitor import Monitor
from hmarl.random_state import generator_from, generator_state
from hmarl.runs import (
    RUN_INFO,
    EpisodeLog,
    RunLock,
    prepare,
    read_rewards,
    remove_stale_temporaries,
    write_config,
    write_run_info,
)
from hmarl.seeding import RunSeeds

OnEpisode = Callable[[int, EpisodeStats], None]
"""Called after each episode with the number of episodes done and the episode's statistics."""
OnStart = Callable[[int, int], None]
"""Called once a run's position is known, with the episodes done and the episodes planned."""


@dataclass(frozen=True)
class TrainResult:
    out: Path
    rewards: np.ndarray
    """Every episode's reward, from the first (a resumed run's earlier ones included)."""
    learner: Learner
    stopped: bool = False
    """Whether a stop request (Ctrl-C) ended the run before its last episode."""

    @property
    def episodes(self) -> int:
        return len(self.rewards)

    def mean_last(self, count: int = 1000) -> float:
        return float(np.mean(self.rewards[-count:]))


class _StopRequest:
    """Turns SIGINT into a request to stop after the episode under way (where signals can be caught: the main
    thread); a second SIGINT interrupts at once."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None
        self._installed = threading.current_thread() is threading.main_thread()

    def __enter__(self) -> _StopRequest:
        if self._installed:
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc: object) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous)


@dataclass
class _Session:
    """A run's live pieces between two episodes."""

    config: ExperimentConfig
    out: Path
    seed: int
    episodes: int
    done: int
    env: PrimitiveEnv
    learner: Learner
    executor: Executor
    rng: np.random.Generator
    log: EpisodeLog
    monitor: Monitor
    rewards: list[float]

    def checkpoint(self) -> Path:
        self.log.flush()  # the rows up to this checkpoint are on disk before the checkpoint is
        self.monitor.point(self.done)
        self.monitor.flush()
        payload = {
            "experiment": self.config.as_dict(relative_to=self.out),
            "seed": self.seed,
            "episode": self.done,
            "episodes": self.episodes,
            "learner_kind": self.learner.kind,
            "learner": self.learner.state_dict(),
            "executor_rng": generator_state(self.rng),
            "env": self.env.state_dict(),  # type: ignore[attr-defined]
        }
        torch_format = self.learner.state_format == "torch"
        return checkpoints.write(
            self.out, payload, torch_format=torch_format, keep=self.config.train.keep_checkpoints
        )


def train(
    config: ExperimentConfig,
    *,
    out: Path,
    episodes: int | None = None,
    seed: int | None = None,
    replace: bool = False,
    on_start: OnStart | None = None,
    on_episode: OnEpisode | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> TrainResult:
    """A new run into `out` (refused if it holds one, unless `replace`); the same configuration and seed give
    the same run, bit for bit. `should_stop`, asked after each episode, stops the run as Ctrl-C does."""
    episodes = config.train.episodes if episodes is None else episodes
    seed = config.train.seed if seed is None else seed
    try:  # checked as the file's train group is
        dataclasses.replace(config.train, episodes=episodes, seed=seed)
    except ValueError as error:
        raise ConfigError(config.file, "train", str(error)) from None
    lock = prepare(out, replace=replace)
    try:
        return _run(_start(config, out, episodes, seed), on_start, on_episode, should_stop)
    finally:
        lock.release()


def _start(config: ExperimentConfig, out: Path, episodes: int, seed: int) -> _Session:
    plain = config.as_dict(relative_to=out)
    plain["train"] = {**plain["train"], "episodes": episodes, "seed": seed}
    write_config(out, plain)
    write_run_info(out, plain, seed=seed, episodes=episodes)
    env = make_env(config, seed=seed)
    learner = make_learner(env.domain, config, seed=seed)
    log = EpisodeLog(out / "episodes.csv", getattr(env, "reward_components", ()))
    log.open(rows=0)
    monitor = Monitor(out, log_every=config.train.log_every, episodes=episodes)
    monitor.text("config", _settings_table(plain))
    return _Session(
        config, out, seed, episodes, 0, env, learner, make_executor(config, learner, env),
        RunSeeds(seed).generator("exploration"), log, monitor, [],
    )  # fmt: skip


def resume(
    out: Path,
    *,
    episodes: int | None = None,
    on_start: OnStart | None = None,
    on_episode: OnEpisode | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> TrainResult:
    """Continue the run in `out` from its last checkpoint, to its planned episodes or to `episodes`; refused
    while another process holds the run."""
    if not out.is_dir():
        raise ConfigError(str(out), "--resume", "is not a run directory (no such directory)")
    with RunLock.acquire(out, option="--resume"):
        remove_stale_temporaries(out)
        return _run(_continue(out, episodes), on_start, on_episode, should_stop)


def _continue(out: Path, episodes: int | None) -> _Session:
    found = checkpoints.latest(out)
    if found is None:
        where = str(out)
        if not (out / RUN_INFO).is_file():
            raise ConfigError(where, "--resume", "is not a run directory (no run.json)")
        raise ConfigError(where, "--resume", "has no checkpoint to resume from")
    payload = checkpoints.read(found)
    config = parse_experiment(payload["experiment"], file=str(found), base=out)
    seed, done = int(payload["seed"]), int(payload["episode"])
    total = int(payload["episodes"]) if episodes is None else episodes
    if total < done:
        raise ConfigError(
            str(found), "episodes", f"the run has done {done} episodes already, more than {total}"
        )
    if payload["learner_kind"] != config.agent.kind:
        raise ConfigError(
            str(found), "learner_kind", f"{payload['learner_kind']!r}, but the run's is {config.agent.kind!r}"
        )
    env = make_env(config, seed=seed)
    learner = make_learner(env.domain, config, seed=seed)
    try:
        learner.load_state_dict(payload["learner"])
        env.load_state_dict(payload["env"])  # type: ignore[attr-defined]
        rng = generator_from(payload["executor_rng"])
    except (ValueError, KeyError, TypeError) as error:
        raise ConfigError(str(found), "learner", f"does not fit the run's configuration ({error})") from None
    log = EpisodeLog(out / "episodes.csv", getattr(env, "reward_components", ()))
    log.open(rows=done)
    rewards = read_rewards(out / "episodes.csv")
    monitor = Monitor(out, log_every=config.train.log_every, episodes=total, purge_from=done)
    if total != int(payload["episodes"]):
        plain = {**payload["experiment"], "train": {**payload["experiment"]["train"], "episodes": total}}
        write_run_info(out, plain, seed=seed, episodes=total)
    executor = make_executor(config, learner, env)
    return _Session(config, out, seed, total, done, env, learner, executor, rng, log, monitor, rewards)


def _run(
    session: _Session,
    on_start: OnStart | None,
    on_episode: OnEpisode | None,
    should_stop: Callable[[], bool] | None,
) -> TrainResult:
    if on_start is not None:
        on_start(session.done, session.episodes)
    every = session.config.train.checkpoint_every
    executor, log, monitor = session.executor, session.log, session.monitor
    stopped = False
    try:
        with _StopRequest() as stop:
            while session.done < session.episodes:
                first = session.done == 0
                stats = executor.run_episode(
                    session.rng, seed=RunSeeds(session.seed).integer("dialogues") if first else None
                )
                log.write(session.done, stats)
                session.rewards.append(stats.reward)
                session.done += 1
                monitor.episode(session.done, stats, session.learner.epsilon)
                if on_episode is not None:
                    on_episode(session.done, stats)
                asked = stop.requested or (should_stop is not None and should_stop())
                if asked and session.done < session.episodes:
                    stopped = True
                    break
                if every and session.done % every == 0 and session.done < session.episodes:
                    session.checkpoint()
        session.checkpoint()
        if not stopped:
            session.learner.save(session.out, stamp=stamp(session.config))
    finally:
        log.close()
        monitor.close()
    return TrainResult(
        out=session.out, rewards=np.array(session.rewards), learner=session.learner, stopped=stopped
    )


def _settings_table(plain: dict[str, Any]) -> str:
    """The configuration as a markdown table of dotted keys, for TensorBoard's text tab."""
    rows: list[tuple[str, Any]] = []

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, dict):
            for key, inner in value.items():
                walk(f"{prefix}.{key}" if prefix else key, inner)
        else:
            rows.append((prefix, value))

    walk("", plain)
    return "|setting|value|\n|-|-|\n" + "\n".join(f"|{key}|{value}|" for key, value in rows)
