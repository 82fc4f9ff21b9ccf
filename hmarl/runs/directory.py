"""A training run's directory: what is in it, how it grows, and how it is never lost or overwritten.

    DIR/
      config.yaml     the resolved configuration (every setting, defaults included; paths relative to DIR):
                      `hmarl train DIR/config.yaml` runs it again
      run.json        the same configuration, the seed, the episodes planned, the hmarl version
      episodes.csv    one row per episode, appended as training goes and flushed at every checkpoint
      checkpoints/    episode-00001000.ckpt, ...: the last `train.keep_checkpoints`
                      (`hmarl.runs.checkpoints`)
      events.out.tfevents.*   TensorBoard's (`tensorboard --logdir DIR`)
      qtables.json or weights.pt   the learner, written when training ends

`hmarl train CONFIG --seeds 0-9` writes a group directory: `train_plan.json` (the configuration, the seeds and
the episodes) and one ordinary run directory per seed, `{experiment}__{kind}__{seed}`.

An existing run directory is never written over: `prepare` refuses it unless told to resume or to replace it.
"""

from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hmarl.errors import ConfigError
from hmarl.executor import EpisodeStats
from hmarl.files import write_json_atomic, write_text_atomic
from hmarl.learners.factory import LEARNER_FILES
from hmarl.runs.config import ExperimentConfig, parse_saved
from hmarl.version import __version__

RUN_INFO = "run.json"
GROUP = "train_plan.json"
"""What a directory of K seeds trained in one process holds beside their run directories: their plan
(`hmarl.runs.training.SEEDS_PLAN`)."""
RUN_FILES = ("config.yaml", RUN_INFO, GROUP, "episodes.csv", "checkpoints", *LEARNER_FILES)
"""What a run directory holds (with TensorBoard's event files)."""


def run_label(config: ExperimentConfig) -> str:
    """What names a configuration's runs: `{experiment}__{kind}`."""
    return f"{config.name}__{config.agent.kind}"


def seed_run(root: Path, label: str, seed: int) -> Path:
    """The run directory of one seed of the runs labelled `label` under `root`: `{label}__{seed}`. Every group
    of seeds (`train --seeds`, compare, reproduce, study) names its runs so."""
    return root / f"{label}__{seed}"


def default_directory(experiment: str, kind: str, seed: int, *, root: Path = Path("runs")) -> Path:
    """runs/{experiment}__{kind}__{seed}__{time}: a run's default directory (`stamped`)."""
    return stamped(seed_run(root, f"{experiment}__{kind}", seed).name, root=root)


def stamped(label: str, *, root: Path = Path("runs")) -> Path:
    """runs/{label}__{time}, made now and unique: a second one started in the same second gets -2. Every
    command's default output directory."""
    base = root / f"{label}__{time.strftime('%Y%m%d-%H%M%S')}"
    candidate, number = base, 1
    while True:
        try:
            candidate.mkdir(parents=True, exist_ok=False)
            return candidate
        except FileExistsError:
            number += 1
            candidate = base.with_name(f"{base.name}-{number}")


def holds_learner(directory: Path) -> bool:
    """Whether a run's learner was saved: the run was trained to its end."""
    return any((directory / name).is_file() for name in LEARNER_FILES)


def holds_a_run(directory: Path) -> bool:
    return directory.is_dir() and any((directory / name).exists() for name in RUN_FILES)


def prepare(
    directory: Path, *, replace: bool, option: str = "--out", existing: str | None = None, wait: float = 0.0
) -> RunLock:
    """Make `directory` ready for a new run before anything is trained, and hold it: refuse a file, a run
    directory that another process holds, an existing run (unless `replace`, which removes that run's files
    and nothing else) and a place that cannot be written. `existing` says what to do about an existing run
    (default: resume it or replace it); `wait` is how long another holder may take to let go. The caller
    releases the lock when the run is written (or leaves it to the exit)."""
    where = str(directory)
    if directory.exists() and not directory.is_dir():
        raise ConfigError(where, option, "is a file, not a directory")
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(where, option, f"cannot be written ({error.strerror or error})") from None
    lock = RunLock.acquire(directory, option=option, wait=wait)
    try:
        if holds_a_run(directory):
            if not replace:
                raise ConfigError(
                    where,
                    option,
                    "already holds a run: "
                    + (existing or "continue it with --resume, or replace it with --force"),
                )
            clear_run(directory)
        remove_stale_temporaries(directory)
        try:
            probe = directory / f".write-test-{os.getpid()}"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as error:
            raise ConfigError(where, option, f"cannot be written ({error.strerror or error})") from None
    except BaseException:
        lock.release()
        raise
    return lock


def clear_run(directory: Path) -> None:
    """Remove a run's files from its directory, and nothing else; call only while holding the run's lock."""
    for name in RUN_FILES:
        path = directory / name
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()
    for events in directory.glob("events.out.tfevents.*"):
        events.unlink()


def remove_stale_temporaries(directory: Path) -> None:
    """Delete the temporary files (`.NAME.*.tmp`, see `hmarl.files`) that a process killed while writing left
    in a run directory or its checkpoints; call only while holding the run's lock."""
    for folder in (directory, directory / "checkpoints"):
        for stale in folder.glob(".*.tmp"):
            stale.unlink(missing_ok=True)


class RunLock:
    """A run directory held by one process: an exclusive `flock` on `DIR/.lock`, which names the holder.

    The kernel releases the lock when the process ends, however it ends (a SIGKILL, a crash), so a stale lock
    never blocks a resume; the file itself stays (deleting it would let two processes lock two different
    files).
    """

    FILE = ".lock"

    def __init__(self, directory: Path, descriptor: int) -> None:
        self.directory = directory
        self._descriptor: int | None = descriptor

    @classmethod
    def acquire(cls, directory: Path, *, option: str, wait: float = 0.0) -> RunLock:
        """Hold `directory` (which exists), or raise a `ConfigError` naming the process that holds it; `wait`
        seconds for a holder to end first (a retried task whose lost attempt's process is still dying)."""
        deadline = time.monotonic() + wait
        while True:
            try:
                return cls._acquire(directory, option)
            except ConfigError:
                if time.monotonic() >= deadline:
                    raise
                time.sleep(0.1)

    @classmethod
    def _acquire(cls, directory: Path, option: str) -> RunLock:
        path = directory / cls.FILE
        try:
            descriptor = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as error:
            raise ConfigError(
                str(directory), option, f"cannot be written ({error.strerror or error})"
            ) from None
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(descriptor, 4096, 0).decode("utf-8", "replace").strip() or "another process"
            os.close(descriptor)
            raise ConfigError(
                str(directory), option, f"is in use by {holder}: wait for it to end, or stop it first"
            ) from None
        command = " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv and sys.argv[0] else "python"
        os.ftruncate(descriptor, 0)
        os.pwrite(descriptor, f"process {os.getpid()} ({command})\n".encode(), 0)
        return cls(directory, descriptor)

    def release(self) -> None:
        if self._descriptor is not None:
            os.ftruncate(self._descriptor, 0)
            os.close(self._descriptor)  # closing the last descriptor of the file releases the flock
            self._descriptor = None

    def __enter__(self) -> RunLock:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def write_config(directory: Path, plain: dict[str, Any]) -> None:
    """The resolved configuration as YAML (the experiment file's own layout)."""
    write_text_atomic(directory / "config.yaml", yaml.safe_dump(plain, sort_keys=False))


def write_run_info(directory: Path, plain: dict[str, Any], *, seed: int, episodes: int, **extra: Any) -> None:
    """`run.json`: the resolved configuration `plain`, the seed, the episodes planned, the hmarl version, and
    what else a run records (`learnt_online` for a run learnt in `hmarl play`)."""
    info = {"config": plain, "seed": seed, "episodes": episodes, "hmarl": __version__, **extra}
    write_json_atomic(directory / RUN_INFO, info)


def read_run_info(directory: Path) -> tuple[ExperimentConfig, int]:
    """The configuration and seed in a run directory's `run.json`, or a `ConfigError` naming what is wrong."""
    file = str(directory / RUN_INFO)
    if (directory / GROUP).is_file() and not (directory / RUN_INFO).is_file():
        members = sorted(p.name for p in directory.iterdir() if (p / RUN_INFO).is_file())
        example = f": give one of its runs, e.g. {directory / members[0]}" if members else ""
        raise ConfigError(str(directory), "RUN", f"is a group of seeds' runs{example}")
    try:
        saved = json.loads((directory / RUN_INFO).read_text(encoding="utf-8"))
        config = parse_saved(saved["config"], file=file, base=directory)
        seed = saved["seed"]
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, TypeError, KeyError) as error:
        raise ConfigError(file, "<file>", f"not a training run ({error})") from None
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(file, "seed", f"expected a whole number of at least 0, got {seed!r}")
    return config, seed


class EpisodeLog:
    """`episodes.csv`, appended row by row: episode, reward, length, each reward component the domain defines,
    the steps each was paid on, and whether the step cap cut the episode."""

    def __init__(self, path: Path, components: Sequence[str]) -> None:
        self.path = path
        self.components = tuple(components)
        self.columns = ("episode", "reward", "length", *self.components, *map(count_column, self.components))
        self.columns = (*self.columns, "truncated")
        self._stream: io.TextIOWrapper | None = None

    def open(self, *, rows: int) -> None:
        """Open for appending after the first `rows` rows, dropping anything written after them (the rows of
        a run killed after its last checkpoint, which resuming makes again) or starting the file anew."""
        if rows == 0:
            self._stream = self.path.open("w", encoding="utf-8", newline="")
            csv.writer(self._stream, lineterminator="\n").writerow(self.columns)
            self.flush()
            return
        with self.path.open("rb+") as stream:
            header = stream.readline().decode("utf-8", "replace")
            if header.rstrip("\n").split(",") != list(self.columns):
                raise ConfigError(
                    str(self.path), "<header>", f"has columns {header.strip()!r}, not this run's"
                )
            for number in range(rows):
                if not stream.readline().endswith(b"\n"):
                    raise ConfigError(
                        str(self.path),
                        f"row {number + 1}",
                        "missing: the file has fewer rows than the checkpoint",
                    )
            stream.truncate(stream.tell())
        self._stream = self.path.open("a", encoding="utf-8", newline="")

    def write(self, episode: int, stats: EpisodeStats) -> None:
        assert self._stream is not None, "open the log first"
        parts = stats.components
        row = [episode, repr(stats.reward), stats.steps]
        row += [repr(parts.get(name, 0.0)) for name in self.components]
        row += [stats.counts.get(name, 0) for name in self.components]
        csv.writer(self._stream, lineterminator="\n").writerow([*row, int(stats.truncated)])

    def flush(self) -> None:
        if self._stream is not None:
            self._stream.flush()
            os.fsync(self._stream.fileno())

    def close(self) -> None:
        if self._stream is not None:
            self.flush()
            self._stream.close()
            self._stream = None


def count_column(component: str) -> str:
    """The column counting the steps a component was paid on: correct_answer -> correct_answers."""
    return f"{component}s"


def read_episodes(run: Path) -> dict[str, np.ndarray]:
    """A run's `episodes.csv`, as one array per column: the one reader of what a run wrote (resuming, and
    every experiment's results)."""
    with (run / "episodes.csv").open(encoding="utf-8", newline="") as stream:
        reader = csv.reader(stream)
        header = next(reader)
        rows = [[float(value) for value in row] for row in reader]
    table = np.array(rows, dtype=np.float64).reshape(len(rows), len(header))
    return {key: table[:, column] for column, key in enumerate(header)}
