"""Training one learner on one domain: the loop behind `hmarl train`, with checkpoints and exact resume.

The pieces are built by the factories beside what they make (`make_env`, `make_learner`, `make_executor`).
`train` runs a new run into a run directory
(`hmarl.runs.directory`): episodes.csv grows as it goes, TensorBoard points (`hmarl.runs.monitor`), a checkpoint
every `train.checkpoint_every` (`hmarl.runs.checkpoints`), the learner's files at the end. `resume` continues a run
from its last checkpoint exactly as if it had never stopped: the rows the stopped run wrote after that checkpoint
are dropped and made again, the same. Ctrl-C (SIGINT) stops at the end of the episode under way, with a
checkpoint. Nothing here depends on which learner it is.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np

from hmarl.domain.spec import Subtask
from hmarl.envs.base import PrimitiveEnv
from hmarl.errors import ConfigError
from hmarl.executor import EpisodeStats, Executor, Rollout, Step
from hmarl.executor.contract import learn_from
from hmarl.files import write_json_atomic
from hmarl.learners import Learner, UpdateStats, group_learners, make_learner
from hmarl.random_state import generator_from, generator_state
from hmarl.runs import checkpoints
from hmarl.runs.config import ExperimentConfig, parse_saved
from hmarl.runs.directory import (
    GROUP,
    RUN_INFO,
    EpisodeLog,
    RunLock,
    clear_run,
    holds_a_run,
    holds_learner,
    prepare,
    read_episodes,
    remove_stale_temporaries,
    run_label,
    seed_run,
    write_config,
    write_run_info,
)
from hmarl.runs.factory import make_env, make_executor, stamp
from hmarl.runs.monitor import Monitor
from hmarl.seeding import RunSeeds

OnEpisode = Callable[[int, EpisodeStats], None]
"""Called after each episode with the number of episodes done and the episode's statistics."""
OnStart = Callable[[int, int], None]
"""Called once a run's position is known, with the episodes done and the episodes planned."""
OnCheckpoint = Callable[[Path], None]
"""Called with a run's directory after each checkpoint of it is written (and after its last files are)."""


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
    home: Path
    """Where the run's files belong (its configuration's paths are written relative to it): `out`, unless the
    run is trained in a scratch copy that will be returned there (a Ray task on a node without the disk)."""

    rollout: Rollout | None = None
    _steps: Iterator[Step] | None = None
    _measured: list[tuple[str, UpdateStats]] = field(default_factory=list)
    """What the learner measured in the episode under way, by subtask name."""

    def advance(self) -> bool:
        """One more primitive step of the episode under way (the first step of a new one if none is, the run's
        first from its `dialogues` stream), learnt from; whether the episode ended with it."""
        if self._steps is None:
            first = self.done == 0
            self.rollout = self.executor.rollout(
                self.rng, seed=RunSeeds(self.seed).integer("dialogues") if first else None
            )
            self._steps = iter(self.rollout)
        step = next(self._steps)
        self._measured += learn_from(self.learner, step.transitions)
        return step.truncated or not step.change.stack

    def measured(self, updates: Sequence[tuple[Subtask, UpdateStats]]) -> None:
        """What a group's batched updates measured for this run, in the step just taken."""
        self._measured += [(subtask.name, stats) for subtask, stats in updates]

    def finish(self) -> EpisodeStats:
        """Close the episode that ended with the last step, and log it."""
        assert self._steps is not None and self.rollout is not None
        next(self._steps, None)
        stats = dataclasses.replace(self.rollout.stats, measured=tuple(self._measured))
        self.rollout = self._steps = None
        self._measured = []
        self.log.write(self.done, stats)
        self.rewards.append(stats.reward)
        self.done += 1
        self.monitor.episode(self.done, stats, self.learner.epsilon)
        return stats

    def checkpoint(self) -> Path:
        self.log.flush()  # the rows up to this checkpoint are on disk before the checkpoint is
        self.monitor.point(self.done)
        self.monitor.flush()
        payload = {
            "experiment": self.config.as_dict(relative_to=self.home),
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
    made = [] if out.exists() else [out]
    lock = prepare(out, replace=replace)
    try:
        session = _start_or_clear(config, out, episodes, seed)
        return _run([session], on_start, on_episode, should_stop)[0]
    except BaseException:
        lock.release()
        _unmake(made)
        raise
    finally:
        lock.release()


def _start_or_clear(
    config: ExperimentConfig, out: Path, episodes: int, seed: int, home: Path | None = None
) -> _Session:
    """`_start`, or, if it fails (a simulator file that does not load, say), the run's files removed again: a run
    that never began leaves nothing that would refuse the same command next time."""
    try:
        return _start(config, out, episodes, seed, home)
    except BaseException:
        clear_run(out)
        raise


def _unmake(directories: Sequence[Path]) -> None:
    """The directories made for a run that never began, removed again where they hold nothing but their lock
    (inner ones first)."""
    for directory in reversed(directories):
        if directory.is_dir() and [path.name for path in directory.iterdir()] == [".lock"]:
            (directory / ".lock").unlink()
            directory.rmdir()


def _start(
    config: ExperimentConfig, out: Path, episodes: int, seed: int, home: Path | None = None
) -> _Session:
    plain = config.as_dict(relative_to=home or out)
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
        RunSeeds(seed).generator("exploration"), log, monitor, [], home or out,
    )  # fmt: skip


def resume(
    out: Path,
    *,
    episodes: int | None = None,
    last_intact: bool = False,
    on_start: OnStart | None = None,
    on_episode: OnEpisode | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> TrainResult:
    """Continue the run in `out` from its last checkpoint, to its planned episodes or to `episodes`; refused
    while another process holds the run. A last checkpoint that does not read is refused, naming the latest one
    that does, from which `last_intact` continues."""
    if not out.is_dir():
        raise ConfigError(str(out), "--resume", "is not a run directory (no such directory)")
    with RunLock.acquire(out, option="--resume"):
        remove_stale_temporaries(out)
        return _run([_continue(out, episodes, last_intact=last_intact)], on_start, on_episode, should_stop)[0]


def train_seeds(
    config: ExperimentConfig,
    *,
    seeds: Sequence[int],
    out: Path,
    episodes: int | None = None,
    replace: bool = False,
    on_start: OnStart | None = None,
    on_episode: OnEpisode | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> list[TrainResult]:
    """K seeds of one configuration in one process, in lock-step, each into an ordinary run directory
    `seed_run(out, run_label(config), seed)` that `resume`, `evaluate`, `play` and `simulate --policy` read as any run; `out`
    holds `group.json`, and `resume_seeds(out)` continues them all (see `train_together`)."""
    _check_seeds(config, seeds, episodes)
    runs = [seed_run(out, run_label(config), seed) for seed in seeds]
    made = [path for path in (out, *runs) if not path.exists()]
    with prepare(
        out, replace=replace, existing="continue it with --resume, or replace it with --force"
    ) as lock:
        write_json_atomic(out / GROUP, {"seeds": list(seeds), "runs": [run.name for run in runs]})
        try:
            return train_together(
                config, seeds=seeds, runs=runs, episodes=episodes, replace=replace, on_start=on_start,
                on_episode=on_episode, should_stop=should_stop,
            )  # fmt: skip
        except BaseException:
            if not any(holds_a_run(run) for run in runs):  # no seed began: the group neither
                clear_run(out)
                lock.release()
                _unmake(made)
            raise


def _check_seeds(config: ExperimentConfig, seeds: Sequence[int], episodes: int | None) -> None:
    if not seeds or len(set(seeds)) != len(seeds):
        raise ConfigError("command line", "--seeds", f"expected distinct seeds, got {list(seeds)}")
    for seed in seeds:
        try:
            dataclasses.replace(
                config.train, episodes=config.train.episodes if episodes is None else episodes, seed=seed
            )
        except ValueError as error:
            raise ConfigError(config.file, "train", str(error)) from None


def train_together(
    config: ExperimentConfig,
    *,
    seeds: Sequence[int],
    runs: Sequence[Path],
    episodes: int | None = None,
    replace: bool = False,
    existing: str | None = None,
    on_start: OnStart | None = None,
    on_episode: OnEpisode | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> list[TrainResult]:
    """K seeds of one configuration trained in this process in lock-step, a primitive step of each in turn,
    seed k into the new run directory `runs[k]` (refused if it holds a run, unless `replace`; `existing` says
    what to do then). Every seed learns exactly as it would alone (its own user, streams, learner and
    checkpoints); a neural learner's updates of the K seeds are batched (`hmarl.learners.group_learners`)."""
    _check_seeds(config, seeds, episodes)
    episodes = config.train.episodes if episodes is None else episodes
    with contextlib.ExitStack() as held:
        for run in runs:
            held.enter_context(prepare(run, replace=replace, existing=existing))
        sessions = []
        try:
            for run, seed in zip(runs, seeds, strict=True):
                sessions.append(_start_or_clear(config, run, episodes, seed))
        except BaseException:
            for session in sessions:
                session.log.close()
                session.monitor.close()
                clear_run(session.out)
            raise
        return _run(sessions, on_start, on_episode, should_stop)


def continue_together(
    config: ExperimentConfig,
    *,
    seeds: Sequence[int],
    runs: Sequence[Path],
    episodes: int,
    on_episode: OnEpisode | None = None,
    should_stop: Callable[[], bool] | None = None,
    on_checkpoint: OnCheckpoint | None = None,
    homes: Sequence[Path] | None = None,
    lock_wait: float = 0.0,
) -> list[bool]:
    """`train_together`, each run directory taken where it stands (a study resumed after a kill): a finished
    run (its last checkpoint at `episodes`, its learner saved) is left untouched, a run with a checkpoint
    continues from it, and any other (new, or killed before its first checkpoint) starts afresh. The runs not
    finished go on in lock-step as before, so every run ends as it would have uninterrupted. Per run, whether
    it was stopped before its end. `homes` (default: `runs`) are where the runs' files belong when `runs` are
    scratch copies; `lock_wait` is how long to wait for a run held by another process to be released."""
    _check_seeds(config, seeds, episodes)
    sessions: list[_Session | None] = []
    homes = runs if homes is None else homes
    with contextlib.ExitStack() as held:
        for run, seed, home in zip(runs, seeds, homes, strict=True):
            done = checkpoints.latest_episode(run) if run.is_dir() else None
            if done is not None and done >= episodes and holds_learner(run):
                sessions.append(None)
                continue
            if done is not None:
                held.enter_context(RunLock.acquire(run, option="--resume", wait=lock_wait))
                remove_stale_temporaries(run)
                sessions.append(_continue(run, episodes, home))
            else:
                held.enter_context(prepare(run, replace=True, wait=lock_wait))
                sessions.append(_start(config, run, episodes, seed, home))
        running = [s for s in sessions if s is not None]
        results = iter(_run(running, None, on_episode, should_stop, on_checkpoint) if running else [])
        return [False if s is None else next(results).stopped for s in sessions]


def resume_seeds(
    out: Path,
    *,
    episodes: int | None = None,
    on_start: OnStart | None = None,
    on_episode: OnEpisode | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> list[TrainResult]:
    """Continue every seed of the group directory `out` from its own last checkpoint, in lock-step again."""
    with contextlib.ExitStack() as held:
        held.enter_context(RunLock.acquire(out, option="--resume"))
        runs = [out / name for name in read_group(out)]
        for run in runs:
            held.enter_context(RunLock.acquire(run, option="--resume"))
            remove_stale_temporaries(run)
        return _run([_continue(run, episodes) for run in runs], on_start, on_episode, should_stop)


def read_group(out: Path) -> list[str]:
    """The run directories' names listed in a group directory's `group.json`."""
    file = out / GROUP
    try:
        names = json.loads(file.read_text(encoding="utf-8"))["runs"]
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, TypeError, KeyError) as error:
        raise ConfigError(str(file), "<file>", f"not a group of seeds ({error})") from None
    if not isinstance(names, list) or not all(isinstance(n, str) and n and "/" not in n for n in names):
        raise ConfigError(str(file), "runs", f"expected the names of its run directories, got {names!r}")
    return names


def is_group(out: Path) -> bool:
    return (out / GROUP).is_file()


def _continue(
    out: Path, episodes: int | None, home: Path | None = None, *, last_intact: bool = False
) -> _Session:
    found = checkpoints.latest(out)
    if found is None:
        where = str(out)
        if not (out / RUN_INFO).is_file():
            raise ConfigError(where, "--resume", "is not a run directory (no run.json)")
        raise ConfigError(where, "--resume", "has no checkpoint to resume from")
    found, payload = _readable(out, found, last_intact=last_intact)
    config = parse_saved(payload["experiment"], file=str(found), base=home or out)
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
    rewards = list(read_episodes(out)["reward"])
    monitor = Monitor(out, log_every=config.train.log_every, episodes=total, purge_from=done)
    if total != int(payload["episodes"]):
        plain = {**payload["experiment"], "train": {**payload["experiment"]["train"], "episodes": total}}
        write_run_info(out, plain, seed=seed, episodes=total)
    executor = make_executor(config, learner, env)
    return _Session(
        config, out, seed, total, done, env, learner, executor, rng, log, monitor, rewards, home or out
    )


def _readable(out: Path, latest: Path, *, last_intact: bool) -> tuple[Path, dict[str, Any]]:
    """The latest checkpoint and its payload; if it does not read, the latest earlier one that does, taken with
    `last_intact` and named in the error without it."""
    try:
        return latest, checkpoints.read(latest)
    except ConfigError as error:
        for earlier in reversed(checkpoints.listed(out)):
            if earlier == latest:
                continue
            try:
                payload = checkpoints.read(earlier)
            except ConfigError:
                continue
            if last_intact:
                return earlier, payload
            raise ConfigError(
                error.file, error.key, f"{error.message}; the checkpoint of episode {payload['episode']} ({earlier}) "
                f"is intact: hmarl train --resume {out} --last-intact continues from it",
            ) from None  # fmt: skip
        raise ConfigError(
            error.file, error.key, f"{error.message}; no earlier checkpoint is intact"
        ) from None


def _run(
    sessions: Sequence[_Session],
    on_start: OnStart | None,
    on_episode: OnEpisode | None,
    should_stop: Callable[[], bool] | None,
    on_checkpoint: OnCheckpoint | None = None,
) -> list[TrainResult]:
    """Train the sessions in lock-step, a primitive step of each in turn (one session: a plain run), each
    starting its next episode as soon as one ends. Learners that update in batches (`group_learners`) make the
    updates every session's step owes once all have stepped. A stop request lets each session end the episode
    under way, then checkpoints every session."""
    if on_start is not None:
        for session in sessions:
            on_start(session.done, session.episodes)
    group = group_learners([s.learner for s in sessions]) if len(sessions) > 1 else None
    stopping = False
    try:
        with _StopRequest() as stop:
            running = [s for s in sessions if s.done < s.episodes]
            while running:
                ended = [session.advance() for session in running]
                if group is not None:
                    updates = group.update()
                    for session in running:
                        session.measured(updates[sessions.index(session)])
                stopping = stopping or stop.requested or (should_stop is not None and should_stop())
                for session, end in zip(list(running), ended, strict=True):
                    if not end:
                        continue
                    stats = session.finish()
                    if on_episode is not None:
                        on_episode(session.done, stats)
                    every = session.config.train.checkpoint_every
                    finished = session.done >= session.episodes
                    if every and session.done % every == 0 and not finished:
                        session.checkpoint()
                        if on_checkpoint is not None:
                            on_checkpoint(session.out)
                    if finished or stopping:
                        running.remove(session)
        stopped = stopping and any(s.done < s.episodes for s in sessions)
        for session in sessions:
            session.checkpoint()
            if not stopped:
                session.learner.save(session.out, stamp=stamp(session.config))
    finally:
        for session in sessions:
            session.log.close()
            session.monitor.close()
    if on_checkpoint is not None:  # the runs' last files, closed
        for session in sessions:
            on_checkpoint(session.out)
    return [
        TrainResult(out=s.out, rewards=np.array(s.rewards), learner=s.learner, stopped=stopped)
        for s in sessions
    ]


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
