"""The engines that run a plan's jobs: in this process, over worker processes, or as Ray tasks.

A job (`hmarl.experiments.plan.Job`) is K seeds of one configuration, trained together through the one door
(`hmarl.runs.training.train_runs`, each run as it stands: a new one started, a killed one resumed from its
checkpoint, a finished one kept; in lock-step, a neural learner's updates batched), each seed exactly as it
would alone. So a plan is resumed by running it again. The engine is this process (one worker), worker
processes on this machine, or Ray (`hmarl.experiments.cluster`: the same jobs as tasks on a cluster, retried
from their checkpoints when a node is lost). Ctrl-C stops every running job at the end of its episode, with a
checkpoint (each run can then be resumed), starts no other, and raises `Stopped`.

Each worker process is given what it shares with this one when it starts (the queue of jobs, the queue of
their outcomes, the queue of progress, the stop event), and holds them only in its own loop (`_work`).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import queue
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from hmarl.errors import Stopped
from hmarl.executor import EpisodeStats
from hmarl.experiments.cluster import RayEngine
from hmarl.experiments.plan import Job
from hmarl.runs.training import Hooks, OnEpisode, Run, train_runs

Advance = Callable[[int], None]
"""Called in the parent process with a number of episodes just finished by some worker."""
REPORT_EVERY = 20
"""A run's episodes between two reports of progress."""
_POLL_SECONDS = 1.0


def reporter(advance: Advance | None) -> OnEpisode | None:
    """A run's `on_episode` that tells `advance` of every `REPORT_EVERY` episodes it finishes."""
    if advance is None:
        return None

    def episode(done: int, stats: EpisodeStats) -> None:
        if done % REPORT_EVERY == 0:
            advance(REPORT_EVERY)

    return episode


def continue_job(
    job: Job, on_episode: OnEpisode | None, should_stop: Callable[[], bool] | None
) -> list[bool]:
    """Train a job's runs as they stand; per run, whether it was stopped before its end."""
    runs = [Run(Path(out), seed) for out, seed in zip(job.runs, job.seeds, strict=True)]
    hooks = Hooks(on_episode=on_episode, should_stop=should_stop)
    done = train_runs(job.config, runs, start="as_it_stands", episodes=job.episodes, hooks=hooks)
    return [result.stopped for result in done]


def run(
    jobs: Sequence[Job],
    workers: int,
    progress: Advance | None,
    out: Path,
    ray: RayEngine | None = None,
) -> None:
    """Run the jobs, each run directory continued where it stands, over `workers` processes or as Ray tasks
    (`ray`); Ctrl-C stops them at the end of their episodes, raising `Stopped`."""
    if ray is not None:
        from hmarl.experiments.cluster import run as run_on_ray  # imports Ray: only when it is asked for

        stopped = run_on_ray(jobs, ray, progress, out)
    elif workers == 1:
        stopped = []
        for job in jobs:
            stopped.append(continue_job(job, reporter(progress), None))
            if any(stopped[-1]):
                break
    else:
        stopped = _run_in_workers(list(jobs), workers, progress, out)
    if any(flag for flags in stopped for flag in flags):
        raise Stopped(out)


def _run_in_workers(jobs: list[Job], workers: int, progress: Advance | None, out: Path) -> list[list[bool]]:
    """The jobs over worker processes, in the order queued; a job's error is raised here once every running
    job has stopped at the end of its episode, with a checkpoint."""
    context = multiprocessing.get_context()
    waiting, outcomes, reports, stop = context.Queue(), context.Queue(), context.Queue(), context.Event()
    for number, job in enumerate(jobs):
        waiting.put((number, job))
    processes = [
        context.Process(
            target=_work,
            args=(waiting, outcomes, reports if progress is not None else None, stop, os.getpid()),
            daemon=True,
        )
        for _ in range(min(workers, len(jobs)))
    ]
    for _ in processes:
        waiting.put(None)
    drain = None
    if progress is not None:
        drain = threading.Thread(target=_drain, args=(reports, progress), daemon=True)
        drain.start()
    for process in processes:
        process.start()
    done: dict[int, list[bool]] = {}
    failure: BaseException | None = None
    try:
        while len(done) < len(jobs):
            try:
                number, ok, value = outcomes.get(timeout=_POLL_SECONDS)
            except queue.Empty:
                if not any(process.is_alive() for process in processes):
                    raise RuntimeError("the worker processes ended before their jobs did") from None
                continue
            done[number] = value if ok else []
            if not ok and failure is None:
                failure = value
                stop.set()
    except KeyboardInterrupt:
        stop.set()  # every running worker ends its episode, writes a checkpoint and returns
        for process in processes:
            process.join()
        raise Stopped(out) from None
    finally:
        for process in processes:
            process.join()
        if drain is not None:
            reports.put(None)
            drain.join(timeout=1)
    if failure is not None:
        raise failure
    return [done[number] for number in range(len(jobs))]


def _work(waiting: Any, outcomes: Any, reports: Any, stop: Any, parent: int) -> None:
    """A worker process: Ctrl-C is the parent's to handle, and it dies with its parent (a SIGKILLed study
    leaves no worker training on, holding its runs). It takes jobs until none is left; once the parent asks it
    to stop, a running job ends at the end of its episode and a job not yet begun is reported stopped."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with(parent)
    advance = None if reports is None else reports.put
    while (taken := waiting.get()) is not None:
        number, job = taken
        if stop.is_set():
            outcomes.put((number, True, [True for _ in job.seeds]))
            continue
        try:
            outcomes.put((number, True, continue_job(job, reporter(advance), stop.is_set)))
        except BaseException as error:  # sent to the parent, which raises it
            outcomes.put((number, False, error))


def _die_with(parent: int) -> None:
    """Ask Linux to SIGKILL this process when its parent ends (elsewhere, nothing is asked)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent ended before the request was made
        os._exit(1)


def _drain(reports: Any, progress: Advance) -> None:
    while True:
        item = reports.get()
        if item is None:
            return
        progress(item)
