"""Ray as the engine: an experiment's jobs as Ray tasks, on a laptop or a cluster.

Each job (one configuration, a group of its seeds, their run directories) is one Ray task of one CPU, trained
by `hmarl.runs.training.train_runs` as they stand: a first attempt starts its runs, and an attempt that Ray
retries after a worker or a node was lost continues each run from its last checkpoint with the exact resume,
so the runs end byte for byte as they would have uninterrupted.

Storage (docs/cluster.md):
- `shared`: every node sees the driver's output directory at the same path (NFS, a cluster's shared home, or
  one machine); tasks write their runs there directly.
- `driver`: nodes share no disk. A task trains in a scratch directory of its node and, after each checkpoint
  and at its end, sends the files that changed to the hub, an actor pinned to the driver's node, which writes
  them under the driver's output directory (each file to a temporary name, then renamed). A retried attempt,
  on whichever node, first fetches its runs' files from the hub, so checkpoints live where every node can read
  them. The runs' files name their configuration's paths relative to where they belong on the driver, as any
  run's.
- `auto` (the default): `shared` if the task sees a token the driver wrote into the output directory, else
  `driver`.

The hub also carries the one progress display (tasks report their episodes; a retried attempt's count restarts
from its checkpoint) and Ctrl-C (tasks end the episode under way, checkpoint and return). Nothing here is
imported unless `--ray` is given.
"""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from hmarl.errors import ConfigError, Stopped
from hmarl.runs import checkpoints

if TYPE_CHECKING:
    from hmarl.experiments.plan import Job

Storage = Literal["auto", "shared", "driver"]
STORAGES: tuple[Storage, ...] = ("auto", "shared", "driver")
INSTALL = "pip install 'hmarl[ray]' (in a clone: pip install -e '.[ray]')"
_TOKEN = ".hmarl-ray-token"
_REPORT_SECONDS = 1.0
_LOCK_WAIT = 120.0
"""How long a retried attempt waits for its lost predecessor's process to let go of a run (on a shared disk).
"""


@dataclass(frozen=True)
class RayEngine:
    """Run the jobs as Ray tasks: `address` of a running cluster (None: start a local Ray)."""

    address: str | None = None
    storage: Storage = "auto"
    retries: int = 5
    """Attempts Ray makes again after a task's worker or node died."""
    scratch: str | None = None
    """Where a `driver`-storage task keeps its runs on its node (default: the node's temporary directory)."""


def import_ray() -> Any:
    """Ray, or one line naming the extra to install."""
    try:
        import ray
    except ImportError:
        raise ConfigError("command line", "--ray", f"needs Ray, which is not installed: {INSTALL}") from None
    return ray


def run(jobs: Sequence[Job], engine: RayEngine, progress: Any, out: Path) -> list[list[bool]]:
    """Run the jobs as Ray tasks; per job, whether each of its runs was stopped (Ctrl-C) before its end.
    Raises as the process pool does: `Stopped`, or the task's error."""
    ray = import_ray()
    if engine.storage not in STORAGES:
        raise ConfigError(
            "command line", "--ray-storage", f"expected one of {STORAGES}, got {engine.storage!r}"
        )
    started_here = not ray.is_initialized()
    if started_here:
        if engine.address is None:  # a Ray of our own: its workers at this process's priority, as the pool's
            os.environ.setdefault("RAY_worker_niceness", "0")
        try:
            ray.init(
                address=engine.address,
                include_dashboard=False,
                log_to_driver=False,
                logging_level="warning",
                configure_logging=False,
            )
        except (ConnectionError, ValueError, RuntimeError) as error:
            raise ConfigError(
                "command line", "--ray", f"cannot reach Ray at {engine.address!r} ({error})"
            ) from None
    token = uuid.uuid4().hex
    out.mkdir(parents=True, exist_ok=True)
    (out / _TOKEN).write_text(token, encoding="utf-8")
    try:
        return _run(ray, list(jobs), engine, progress, out, token)
    finally:
        (out / _TOKEN).unlink(missing_ok=True)
        if started_here:
            ray.shutdown()


def _run(
    ray: Any, jobs: list[Job], engine: RayEngine, progress: Any, out: Path, token: str
) -> list[list[bool]]:
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    here = ray.get_runtime_context().get_node_id()
    hub = (
        ray.remote(_Hub)
        .options(num_cpus=0, scheduling_strategy=NodeAffinitySchedulingStrategy(here, soft=False))
        .remote(str(out), [_done(job) for job in jobs])
    )
    task = ray.remote(_task).options(num_cpus=1, max_retries=engine.retries, retry_exceptions=False)
    where = {"out": str(out), "token": token, "storage": engine.storage, "scratch": engine.scratch}
    waiting = list(range(len(jobs)))[::-1]
    running: dict[Any, int] = {}
    outcomes: list[list[bool]] = [[] for _ in jobs]
    shown = 0
    try:
        while waiting or running:
            # no more tasks in flight than the cluster has CPUs: Ray lends a task's CPU to the next one while
            # it waits in ray.get, and would run more tasks on a node than it has CPUs
            while waiting and len(running) < _cpus(ray):
                number = waiting.pop()
                running[task.remote(jobs[number], number, hub, where)] = number
            ready, _ = ray.wait(list(running), num_returns=1, timeout=0.5)
            for finished in ready:
                outcomes[running.pop(finished)] = list(ray.get(finished))
            shown = _show(ray, hub, progress, shown)
    except KeyboardInterrupt:
        ray.get(hub.request_stop.remote())
        ray.wait(list(running), num_returns=len(running), timeout=None)
        raise Stopped(out) from None
    except ray.exceptions.RayTaskError as error:
        cause = getattr(error, "cause", None)
        raise (cause if isinstance(cause, Exception) else error) from None
    _show(ray, hub, progress, shown)
    if any(not outcome for outcome in outcomes):  # pragma: no cover - every job ran
        raise RuntimeError("a Ray task returned nothing")
    return outcomes


def _cpus(ray: Any) -> int:
    """The CPUs of the cluster's live nodes (a lost node's no longer count; a node that joins does)."""
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def _show(ray: Any, hub: Any, progress: Any, shown: int) -> int:
    """Advance the display to the hub's count (which a retried attempt may set back: shown again once
    passed)."""
    total = int(ray.get(hub.total.remote()))
    if progress is not None and total > shown:
        progress(total - shown)
    return max(shown, total)


def _done(job: Job) -> int:
    """Episodes a job's runs have done by their checkpoints on the driver (a resumed study's progress)."""
    return sum(checkpoints.latest_episode(Path(run)) or 0 for run in job.runs if Path(run).is_dir())


class _Hub:
    """On the driver's node: the study's progress, its stop request, and (driver storage) its runs' files."""

    def __init__(self, out: str, done: Sequence[int]) -> None:
        self.out = Path(out)
        self.counted = list(done)
        self.sum = 0
        self.stop = False

    def begin(self, job: int, done: int) -> bool:
        """An attempt at `job` starts with its runs at `done` episodes (a retry: back to their
        checkpoints)."""
        self.sum += done - self.counted[job]
        self.counted[job] = done
        return self.stop

    def report(self, job: int, episodes: int) -> bool:
        self.counted[job] += episodes
        self.sum += episodes
        return self.stop

    def total(self) -> int:
        return self.sum

    def request_stop(self) -> None:
        self.stop = True

    def files(self, run: str) -> dict[str, bytes]:
        """The files of the driver's copy of `run` (a path relative to the output directory)."""
        root = self.out / run
        if not root.is_dir():
            return {}
        return {
            str(path.relative_to(root)): path.read_bytes()
            for path in sorted(root.rglob("*"))
            if path.is_file() and _kept(path)
        }

    def store(self, run: str, changed: dict[str, bytes], present: list[str]) -> None:
        """Write a task's changed files of `run` (every file to a temporary name, then renamed; the rows
        before the checkpoint that covers them), then remove the files the task no longer has (pruned
        checkpoints)."""
        from hmarl.files import write_bytes_atomic

        root = self.out / run
        for name in sorted(changed, key=lambda name: name.startswith("checkpoints/")):
            write_bytes_atomic(root / name, changed[name])
        keep = set(present)
        for path in sorted(root.rglob("*")) if root.is_dir() else []:
            if path.is_file() and _kept(path) and str(path.relative_to(root)) not in keep:
                path.unlink()


def _kept(path: Path) -> bool:
    """A run's own files: not its lock, not a temporary file of a write under way."""
    return path.name != ".lock" and not path.name.endswith(".tmp")


class _Reporter:
    """A task's episodes, sent to the hub at most once a second, without waiting: the hub's answer (whether to
    stop) is read at the next report, so a stop request is heard within about two seconds."""

    def __init__(self, ray: Any, hub: Any, job: int, done: int) -> None:
        self.ray, self.hub, self.job = ray, hub, job
        self.pending = 0
        self.stop = False
        self.last = time.monotonic()
        self.answer = hub.begin.remote(job, done)

    def episode(self, done: int, stats: Any) -> None:
        self.pending += 1
        if time.monotonic() - self.last >= _REPORT_SECONDS:
            self._read()
            self.answer = self.hub.report.remote(self.job, self.pending)
            self.pending, self.last = 0, time.monotonic()

    def _read(self) -> None:
        if self.ray.wait([self.answer], timeout=0)[0]:
            self.stop = self.stop or bool(self.ray.get(self.answer))

    def asked(self) -> bool:
        return self.stop

    def close(self) -> None:
        """The last episodes reported, and received."""
        self.answer = self.hub.report.remote(self.job, self.pending)
        self.pending = 0
        self.stop = self.stop or bool(self.ray.get(self.answer))


class _Mirror:
    """A `driver`-storage task's runs: scratch copies on this node, sent back to the hub after each
    checkpoint."""

    def __init__(self, ray: Any, hub: Any, out: Path, homes: Sequence[Path], scratch: Path) -> None:
        self.ray, self.hub = ray, hub
        self.names = {home: str(home.relative_to(out)) for home in homes}
        self.scratch = scratch
        self.local = {home: scratch / self.names[home] for home in homes}
        self.seen: dict[Path, dict[str, tuple[int, int]]] = {}
        self.sent: list[Any] = []
        for home, local in self.local.items():
            for name, data in ray.get(hub.files.remote(self.names[home])).items():
                path = local / name
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(data)
            self.seen[local] = self._stamps(local)
        self.homes = {local: home for home, local in self.local.items()}

    @staticmethod
    def _stamps(local: Path) -> dict[str, tuple[int, int]]:
        if not local.is_dir():
            return {}
        return {
            str(path.relative_to(local)): (path.stat().st_size, path.stat().st_mtime_ns)
            for path in local.rglob("*")
            if path.is_file() and _kept(path)
        }

    def sync(self, local: Path) -> None:
        now = self._stamps(local)
        before = self.seen.get(local, {})
        changed = {
            name: (local / name).read_bytes() for name, stamp in now.items() if before.get(name) != stamp
        }
        self.sent.append(self.hub.store.remote(self.names[self.homes[local]], changed, sorted(now)))
        self.seen[local] = now

    def close(self) -> None:
        """Every file sent is written on the driver (the hub writes them in the order sent); the scratch
        gone."""
        try:
            for sent in self.sent:
                self.ray.get(sent)
        finally:
            shutil.rmtree(self.scratch, ignore_errors=True)


def _task(job: Job, number: int, hub: Any, where: dict[str, Any]) -> list[bool]:
    """One attempt at one job, on whichever node Ray chose."""
    import ray

    from hmarl.runs.training import Hooks, Run, train_runs

    out, homes = Path(where["out"]), [Path(run) for run in job.runs]
    token = out / _TOKEN
    sees = token.is_file() and token.read_text(encoding="utf-8") == where["token"]
    storage = where["storage"]
    if storage == "auto":
        storage = "shared" if sees else "driver"
    elif storage == "shared" and not sees:
        raise ConfigError(
            "command line",
            "--ray-storage",
            f"shared, but node {socket.gethostname()} does not see {out}: give driver (or auto)",
        )
    mirror = None
    if storage == "driver":
        root = Path(where["scratch"] or tempfile.gettempdir())
        mirror = _Mirror(ray, hub, out, homes, Path(tempfile.mkdtemp(prefix="hmarl-ray-", dir=root)))
        runs_here = [mirror.local[home] for home in homes]
    else:
        runs_here = homes
    try:
        done = sum(checkpoints.latest_episode(run) or 0 for run in runs_here if run.is_dir())
        reporter = _Reporter(ray, hub, number, done)
        hooks = Hooks(
            on_episode=reporter.episode,
            should_stop=reporter.asked,
            on_checkpoint=None if mirror is None else mirror.sync,
        )
        runs = [Run(here, seed, home) for here, seed, home in zip(runs_here, job.seeds, homes, strict=True)]
        trained = train_runs(
            job.config, runs, start="as_it_stands", episodes=job.episodes, hooks=hooks, lock_wait=_LOCK_WAIT
        )
        reporter.close()
        return [result.stopped for result in trained]
    finally:
        if mirror is not None:
            mirror.close()
