"""Training learners on a domain: the one door (`train_runs`) behind `hmarl train`, `compare`, `reproduce`,
`study` and their engines, with checkpoints and exact resume.

`train_runs` trains runs of one configuration, each into its own run directory (`hmarl.runs.directory`), in
lock-step when there are several (a primitive step of each in turn; a neural learner's updates of them
batched, `hmarl.learners.group_learners`), each exactly as it would alone. Each run starts in one of three
ways:

    new            a new run (a directory that holds one is refused, unless `replace`)
    resume         from its last checkpoint, exactly as if it had never stopped (refused without one): the
                   rows the stopped run wrote after that checkpoint are dropped and made again, the same
    as_it_stands   a finished run (its last checkpoint at the episodes planned, its learner saved) kept, a run
                   with a checkpoint resumed, any other (new, or killed before its first checkpoint) new: how
                   every plan of runs is continued (a group of seeds, a comparison, a study)

As runs go, episodes.csv grows, TensorBoard points are written (`hmarl.runs.monitor`), a checkpoint every
`train.checkpoint_every` (`hmarl.runs.checkpoints`), the learner's files at the end. Ctrl-C (SIGINT) stops at
the end of the episode under way, with a checkpoint. `train` (one new run) and `train_seeds` / `resume_seeds`
(a group of seeds in one directory, its plan a `PlanFile`) are thin names over the door. Nothing here depends
on which learner it is.
"""

from __future__ import annotations

import contextlib
import dataclasses
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import FrameType
from typing import Any, Literal, NamedTuple

import numpy as np

from hmarl.domain.spec import Subtask
from hmarl.errors import ConfigError
from hmarl.executor import EpisodeStats, Rollout, Step
from hmarl.executor.contract import learn_from
from hmarl.learners import Learner, UpdateStats, group_learners, make_learner
from hmarl.random_state import generator_from, generator_state
from hmarl.reader import Settings, setting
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
from hmarl.runs.plan_file import PlanFile
from hmarl.seeding import RunSeeds
from hmarl.stats import WINDOW

Start = Literal["new", "resume", "as_it_stands"]
OnEpisode = Callable[[int, EpisodeStats], None]
"""Called after each episode with the number of episodes done and the episode's statistics."""
OnStart = Callable[[int, int], None]
"""Called once a run's position is known, with the episodes done and the episodes planned."""
OnCheckpoint = Callable[[Path], None]
"""Called with a run's directory after each checkpoint of it is written (and after its last files are)."""


@dataclass(frozen=True)
class Hooks:
    """What the caller of `train_runs` is told as the runs go, and asked."""

    on_start: OnStart | None = None
    on_episode: OnEpisode | None = None
    should_stop: Callable[[], bool] | None = None
    """Asked after each episode: stop the runs as Ctrl-C does."""
    on_checkpoint: OnCheckpoint | None = None


class Run(NamedTuple):
    """One run of `train_runs`: its directory, its seed (None to resume: the checkpoint's), and where its
    files belong (its configuration's paths are written relative to it) when `out` is a scratch copy that will
    be returned there (a Ray task on a node without the disk)."""

    out: Path
    seed: int | None = None
    home: Path | None = None


@dataclass(frozen=True)
class TrainResult:
    """What one run of `train_runs` came to. A finished run kept as it stood (`as_it_stands`) is read back
    from its directory when its learner or rewards are asked for."""

    out: Path
    stopped: bool = False
    """Whether a stop request (Ctrl-C) ended the run before its last episode."""
    trained: Learner | None = field(default=None, repr=False)
    given: np.ndarray | None = field(default=None, repr=False)

    @cached_property
    def learner(self) -> Learner:
        if self.trained is not None:
            return self.trained
        from hmarl.runs.evaluation import load_run  # a kept run's: its learner's file

        return load_run(self.out).learner

    @cached_property
    def rewards(self) -> np.ndarray:
        """Every episode's reward, from the first (a resumed run's earlier ones included)."""
        return read_episodes(self.out)["reward"] if self.given is None else self.given

    @property
    def episodes(self) -> int:
        return len(self.rewards)

    def mean_last(self, count: int = WINDOW) -> float:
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


class _Session:
    """A run's live pieces between two episodes, new or from the checkpoint `saved` (its file and payload) at
    `done` episodes: the rows of episodes.csv past it are dropped, TensorBoard's points past it hidden. `home`
    is where the run's files belong (its configuration's paths are written relative to it): `out`, unless the
    run is trained in a scratch copy that will be returned there (a Ray task on a node without the disk)."""

    def __init__(
        self,
        config: ExperimentConfig,
        out: Path,
        seed: int,
        episodes: int,
        done: int,
        home: Path | None,
        saved: tuple[Path, dict[str, Any]] | None = None,
    ) -> None:
        self.config, self.out, self.seed, self.episodes, self.done = config, out, seed, episodes, done
        self.home = home or out
        self.new = saved is None
        """Whether the run began here (what a failure to start must remove)."""
        self.env = make_env(config, seed=seed)
        self.learner = make_learner(self.env.domain, config, seed=seed)
        self.rng = RunSeeds(seed).generator("exploration")
        if saved is not None:
            try:
                self.learner.load_state_dict(saved[1]["learner"])
                self.env.load_state_dict(saved[1]["env"])  # type: ignore[attr-defined]
                self.rng = generator_from(saved[1]["executor_rng"])
            except (ValueError, KeyError, TypeError) as error:
                raise ConfigError(
                    str(saved[0]), "learner", f"does not fit the run's configuration ({error})"
                ) from None
        self.log = EpisodeLog(out / "episodes.csv", getattr(self.env, "reward_components", ()))
        self.log.open(rows=done)
        self.rewards: list[float] = [] if saved is None else list(read_episodes(out)["reward"])
        purge = None if saved is None else done
        self.monitor = Monitor(out, log_every=config.train.log_every, episodes=episodes, purge_from=purge)
        self.executor = make_executor(config, self.learner, self.env)
        self.rollout: Rollout | None = None
        self._steps: Iterator[Step] | None = None
        self._measured: list[tuple[str, UpdateStats]] = []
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

    def close(self) -> None:
        self.log.close()
        self.monitor.close()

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


def train_runs(
    config: ExperimentConfig | None,
    runs: Sequence[Run],
    *,
    start: Start = "new",
    episodes: int | None = None,
    replace: bool = False,
    hooks: Hooks = Hooks(),
    last_intact: bool = False,
    lock_wait: float = 0.0,
) -> list[TrainResult]:
    """Train `runs` of `config` in this process, in lock-step, each starting as `start` says (module
    docstring), to `episodes` (default: the configuration's, or a resumed run's own plan); per run, its
    result. Every run directory is held while it trains: one held by another process is refused, or waited for
    `lock_wait` seconds. A resumed run continues its own configuration, from its checkpoint (`config` may then
    be None); `last_intact` continues from the latest checkpoint that reads whole where the last does not. New
    runs that fail to start leave nothing behind that would refuse the same call again."""
    if start != "resume":
        if config is None:
            raise ValueError(f"start={start!r} trains a configuration: give one")
        _check_seeds(config, [run.seed for run in runs], episodes)
    made = [run.out for run in runs if not run.out.exists()]
    sessions: list[_Session | None] = []
    with contextlib.ExitStack() as held:
        try:
            for run in runs:
                sessions.append(_open(held, config, run, start, episodes, replace, last_intact, lock_wait))
            running = [session for session in sessions if session is not None]
            trained = iter(_run(running, hooks) if running else [])
        except BaseException:
            if len(sessions) < len(runs):  # a run failed to start: those that did are undone
                for session in filter(None, sessions):
                    session.close()
                    if session.new:
                        clear_run(session.out)
            held.close()
            _unmake(made)
            raise
        return [
            TrainResult(run.out) if s is None else next(trained)
            for run, s in zip(runs, sessions, strict=True)
        ]


def _open(
    held: contextlib.ExitStack,
    config: ExperimentConfig | None,
    run: Run,
    start: Start,
    episodes: int | None,
    replace: bool,
    last_intact: bool,
    lock_wait: float,
) -> _Session | None:
    """One run's session, its directory held (None: a finished run kept as it stood)."""
    if start == "as_it_stands":
        assert config is not None
        planned = config.train.episodes if episodes is None else episodes
        done = checkpoints.latest_episode(run.out) if run.out.is_dir() else None
        if done is not None and done >= planned and holds_learner(run.out):
            return None
        start = "new" if done is None else "resume"
        replace = True
    if start == "resume":
        if not run.out.is_dir():
            raise ConfigError(str(run.out), "--resume", "is not a run directory (no such directory)")
        held.enter_context(RunLock.acquire(run.out, option="--resume", wait=lock_wait))
        remove_stale_temporaries(run.out)
        return _continue(run.out, episodes, run.home, last_intact=last_intact)
    assert config is not None and run.seed is not None
    held.enter_context(prepare(run.out, replace=replace, wait=lock_wait))
    try:
        return _start(
            config, run.out, config.train.episodes if episodes is None else episodes, run.seed, run.home
        )
    except BaseException:  # a simulator file that does not load, say: the run never began
        clear_run(run.out)
        raise


def train(
    config: ExperimentConfig,
    *,
    out: Path,
    episodes: int | None = None,
    seed: int | None = None,
    replace: bool = False,
    hooks: Hooks = Hooks(),
) -> TrainResult:
    """A new run into `out` (`train_runs`, refused if it holds one unless `replace`); the same configuration
    and seed give the same run, bit for bit."""
    chosen = config.train.seed if seed is None else seed
    return train_runs(config, [Run(out, chosen)], episodes=episodes, replace=replace, hooks=hooks)[0]


@dataclass(frozen=True)
class SeedsPlan(Settings):
    """What a group of seeds was asked to train (`SEEDS_PLAN`), so that `--resume` continues it as planned."""

    experiment: dict[str, Any] = field(default_factory=dict)
    """The resolved configuration, its paths relative to the group's directory."""
    seeds: tuple[int, ...] = setting((0,), low=0)
    episodes: int = setting(1, low=1)


SEEDS_PLAN = PlanFile(GROUP, "a group of seeds", SeedsPlan, ())
"""A group directory's plan; its run directories are `{experiment}__{kind}__{seed}` beside it."""


def train_seeds(
    config: ExperimentConfig,
    *,
    seeds: Sequence[int],
    out: Path,
    episodes: int | None = None,
    replace: bool = False,
    hooks: Hooks = Hooks(),
) -> list[TrainResult]:
    """K seeds of one configuration in one process (`train_runs`), each into an ordinary run directory
    `seed_run(out, run_label(config), seed)` that `evaluate`, `play` and `simulate --policy` read as any run;
    `out` holds their plan (`SEEDS_PLAN`), and `resume_seeds(out)` continues them all."""
    _check_seeds(config, seeds, episodes)
    made = [] if out.exists() else [out]
    planned = config.train.episodes if episodes is None else episodes
    with prepare(
        out, replace=replace, existing="continue it with --resume, or replace it with --force"
    ) as lock:
        plain = config.as_dict(relative_to=out)
        SEEDS_PLAN.write(out, SeedsPlan(plain, tuple(seeds), planned))
        runs = [Run(seed_run(out, run_label(config), seed), seed) for seed in seeds]
        try:
            return train_runs(config, runs, episodes=planned, replace=replace, hooks=hooks)
        except BaseException:
            if not any(holds_a_run(run.out) for run in runs):  # no seed began: the group neither
                clear_run(out)
                lock.release()
                _unmake(made)
            raise


def resume_seeds(out: Path, *, episodes: int | None = None, hooks: Hooks = Hooks()) -> list[TrainResult]:
    """Continue the group of seeds in `out` as planned (`as_it_stands`: every seed from its own last
    checkpoint, to `episodes` if given)."""
    with RunLock.acquire(out, option="--resume"):
        plan = SEEDS_PLAN.read(out)
        config = parse_saved(plan.experiment, file=str(out / SEEDS_PLAN.name), base=out)
        runs = [Run(seed_run(out, run_label(config), seed), seed) for seed in plan.seeds]
        return train_runs(config, runs, start="as_it_stands", episodes=episodes or plan.episodes, hooks=hooks)


def is_group(out: Path) -> bool:
    """Whether `out` is a group of seeds' directory (it holds their plan)."""
    return (out / SEEDS_PLAN.name).is_file()


def _check_seeds(config: ExperimentConfig, seeds: Sequence[int | None], episodes: int | None) -> None:
    if not seeds or len(set(seeds)) != len(seeds):
        raise ConfigError("command line", "--seeds", f"expected distinct seeds, got {list(seeds)}")
    for seed in seeds:
        try:  # checked as the file's train group is
            dataclasses.replace(
                config.train,
                episodes=config.train.episodes if episodes is None else episodes,
                seed=config.train.seed if seed is None else seed,
            )
        except ValueError as error:
            raise ConfigError(config.file, "train", str(error)) from None


def _unmake(directories: Sequence[Path]) -> None:
    """The directories made for runs that never began, removed again where they hold nothing but their lock
    (inner ones first)."""
    for directory in reversed(directories):
        if directory.is_dir() and [path.name for path in directory.iterdir()] == [".lock"]:
            (directory / ".lock").unlink()
            directory.rmdir()


def _start(config: ExperimentConfig, out: Path, episodes: int, seed: int, home: Path | None) -> _Session:
    plain = config.as_dict(relative_to=home or out)
    plain["train"] = {**plain["train"], "episodes": episodes, "seed": seed}
    write_config(out, plain)
    write_run_info(out, plain, seed=seed, episodes=episodes)
    session = _Session(config, out, seed, episodes, 0, home)
    session.monitor.text("config", _settings_table(plain))
    return session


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
    session = _Session(config, out, seed, total, done, home, (found, payload))
    if total != int(payload["episodes"]):
        plain = {**payload["experiment"], "train": {**payload["experiment"]["train"], "episodes": total}}
        write_run_info(out, plain, seed=seed, episodes=total)
    return session


def _readable(out: Path, latest: Path, *, last_intact: bool) -> tuple[Path, dict[str, Any]]:
    """The latest checkpoint and its payload; if it does not read, the latest earlier one that does, taken
    with `last_intact` and named in the error without it."""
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
                error.file,
                error.key,
                f"{error.message}; the checkpoint of episode {payload['episode']} ({earlier}) is intact: "
                f"hmarl train --resume {out} --last-intact continues from it",
            ) from None
        raise ConfigError(
            error.file, error.key, f"{error.message}; no earlier checkpoint is intact"
        ) from None


def _run(sessions: Sequence[_Session], hooks: Hooks) -> list[TrainResult]:
    """Train the sessions in lock-step, a primitive step of each in turn (one session: a plain run), each
    starting its next episode as soon as one ends. Learners that update in batches (`group_learners`) make the
    updates every session's step owes once all have stepped. A stop request lets each session end the episode
    under way, then checkpoints every session."""
    on_episode, on_checkpoint, should_stop = hooks.on_episode, hooks.on_checkpoint, hooks.should_stop
    if hooks.on_start is not None:
        for session in sessions:
            hooks.on_start(session.done, session.episodes)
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
                session.learner.save(session.out, stamp=stamp(session.config, session.env.domain))
    finally:
        for session in sessions:
            session.close()
    if on_checkpoint is not None:  # the runs' last files, closed
        for session in sessions:
            on_checkpoint(session.out)
    return [TrainResult(s.out, stopped, s.learner, np.array(s.rewards)) for s in sessions]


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
