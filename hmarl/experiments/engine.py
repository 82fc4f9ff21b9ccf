"""The engines that run a plan's jobs: in this process, over a process pool, or as Ray tasks.

A job (`hmarl.experiments.plan.Job`) is K seeds of one configuration, trained together by
`hmarl.runs.training.continue_together` (in lock-step, a neural learner's updates batched), each seed exactly as it
would alone, each run directory continued where it stands: a new one started, a killed one resumed from its
checkpoint, a finished one kept. So a plan is resumed by running it again. The engine is this process (one
worker), a process pool on this machine, or Ray (`hmarl.experiments.cluster`: the same jobs as tasks on a
cluster, retried from their checkpoints when a node is lost). Ctrl-C stops every running job at the end of its
episode, with a checkpoint (each run can then be resumed), starts no other, and raises `Stopped`.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from hmarl.errors import Stopped
from hmarl.executor import EpisodeStats
from hmarl.experiments.cluster import RayEngine
from hmarl.experiments.plan import Job
from hmarl.runs.training import continue_together

Advance = Callable[[int], None]
"""Called in the parent process with a number of episodes just finished by some worker."""
_REPORT_EVERY = 20


_queue: Any = None
_stop: Any = None
_here: Advance | None = None
"""With one worker, the jobs run in this process: progress is reported to it directly."""


def _worker_start(queue: Any, stop: Any, parent: int) -> None:
    """In each worker: Ctrl-C is the parent's to handle; the parent's `stop` event ends a run gracefully; and
    the worker dies with its parent (a SIGKILLed study leaves no worker training on, holding its runs)."""
    global _queue, _stop
    _queue, _stop = queue, stop
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with(parent)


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


def _report(done: int, stats: EpisodeStats) -> None:
    if done % _REPORT_EVERY:
        return
    if _queue is not None:
        _queue.put(_REPORT_EVERY)
    elif _here is not None:
        _here(_REPORT_EVERY)


def _continue(job: Job) -> list[bool]:
    """Per run, whether it was stopped before its end."""
    if _stop is not None and _stop.is_set():  # queued before the stop: never started
        return [True for _ in job.seeds]
    asked = None if _stop is None else _stop.is_set
    return continue_together(
        job.config, seeds=job.seeds, runs=[Path(out) for out in job.runs], episodes=job.episodes,
        on_episode=_report, should_stop=asked,
    )  # fmt: skip


def run(
    jobs: Sequence[Job],
    workers: int,
    progress: Advance | None,
    out: Path,
    ray: RayEngine | None = None,
) -> None:
    """Run the jobs, each run directory continued where it stands (`hmarl.runs.training.continue_together`: a new
    one started, a killed one resumed from its checkpoint, a finished one kept), over `workers` processes or as
    Ray tasks (`ray`); Ctrl-C stops them at the end of their episodes, raising `Stopped`."""
    if ray is not None:
        from hmarl.experiments.cluster import run as run_on_ray  # imports Ray: only when it is asked for

        stopped = run_on_ray(jobs, ray, progress, out)
    else:
        stopped = _run_all(list(jobs), workers, progress, out)
    if any(flag for flags in stopped for flag in flags):
        raise Stopped(out)


def _run_all(jobs: list[Job], workers: int, progress: Advance | None, out: Path) -> list[list[bool]]:
    global _here
    if workers == 1:
        outcomes = []
        _here = progress
        try:
            for job in jobs:
                outcome = _continue(job)
                outcomes.append(outcome)
                if any(outcome):
                    raise Stopped(out)
        finally:
            _here = None
        return outcomes
    context = multiprocessing.get_context()
    queue = context.Queue() if progress is not None else None
    stop = context.Event()
    reader = None
    if queue is not None and progress is not None:
        reader = threading.Thread(target=_drain, args=(queue, progress), daemon=True)
        reader.start()
    pool = ProcessPoolExecutor(
        max_workers=workers, initializer=_worker_start, initargs=(queue, stop, os.getpid())
    )
    try:
        futures = [pool.submit(_continue, job) for job in jobs]
        outcomes = [future.result() for future in futures]
    except KeyboardInterrupt:
        stop.set()  # every running worker ends its episode, writes a checkpoint and returns
        pool.shutdown(wait=True, cancel_futures=True)
        raise Stopped(out) from None
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        if queue is not None:
            queue.put(None)
            if reader is not None:
                reader.join(timeout=1)
    return outcomes


def _drain(queue: Any, progress: Advance) -> None:
    while True:
        item = queue.get()
        if item is None:
            return
        progress(item)
